"""The automatic cutting cycle: sump ``web`` mm into the face, then the plan's path over the section at that
depth, tracked by the servos, its speed governed by the load and guarded by the clearance.

The path (:class:`Path`) in its own time ``tau`` (s): at the plan's first point, the sleeve from ``approach`` mm
behind the face to ``web`` mm into it at the plan's sleeve rate; then the plan (:func:`~roadheader.planning.plan.
plan_section`, traced ``guard.standoff`` mm inside the line).  The rock's face is placed where the sump's end
puts the head ``web`` mm into it (the machine trammed up to the face: the rock file's ``face.x`` is replaced).
Every controller period the cycle reads the machine (:class:`~roadheader.control.interface.MachineLink`), takes
the speed factor ``s = min(governor, guard)``, advances ``tau`` by ``s period``, and commands the servos towards
the path at ``tau`` with the rate ``s`` times the path's.

:func:`cut_cycle` returns a :class:`Cut`: the drive table (every plant state, as
:func:`~roadheader.dynamics.drive.drive` writes it) with the controller's columns held over each period
(``tau``, ``s``, ``s_governor``, ``s_guard``, ``clearance`` mm, ``ref_H, ref_l_Y, ref_l_S`` mm, ``e_H, e_l_Y,
e_l_S`` = reference - stroke mm, ``tracking_error`` mm: O3 from O3 of the reference) and :attr:`Cut.summary`.

Coverage, and what the plan covers: ``coverage`` is the fraction of the section's cells (the plant's rock grid,
cell centres inside the design line) cut more than :data:`CUT_DEPTH` mm deep (:func:`face_figures`);
``plan_coverage`` the same figure of the rock that the cycle's path cuts into the same placed face followed exactly
on the cycle's own timing (its path time and head angle: :func:`plan_figures`), ``coverage_of_plan`` their
ratio and ``plan_missed`` the share of the path's cut cells that the cycle leaves standing.  The face is planar and
the plan holds the sleeve, so the head's depth into it follows the boom's arc (deeper at the section's middle,
shallower at the floor): the bands that depth cuts, not the plan's ``web`` everywhere, are what the plan can cover.
"""

from __future__ import annotations

import time
from bisect import bisect_right
from dataclasses import dataclass, field, replace

import numpy as np

from .. import checks
from ..cutting.loads import LoadsRun
from ..cutting.rock import Rock
from ..cutting.surface import DEFAULT_RESOLUTION
from ..dynamics.drive import Drive, _results
from ..dynamics.plant import DEFAULT_DT, Plant, head_reach
from ..errors import InputError, PlanError, RoadheaderError
from ..guidance.pose import Pose
from ..kinematics.forward import forward
from ..model.machine import Machine
from ..motion.source import actuator_states
from ..planning.plan import Plan, plan_areas, plan_section
from ..planning.section import Section
from ..planning.workspace import head_centre, outline_circles
from .governor import Governor, GovernorOptions
from .guard import Guard, GuardOptions, SensorModel
from .interface import MachineLink, PlantLink
from .removal import removal_profile
from .servo import AXES, ControlGains, Servo, check_gains, linearise

#: The default web: this fraction of the head's largest tip radius (a transverse head sumps up to about its
#: radius; half of it is a common first web).  Chosen, not measured.
WEB_FRACTION = 0.5
#: Where the sump starts, mm behind the face (the head spins up before it touches).
APPROACH = 20.0
#: The sump's rate, mm/s (the paper's section-8 sleeve rate, PAPER_RATES).
SUMP_RATE = 10.0
#: The plan's sleeve stroke is held this far (mm) inside the sleeve's end when the section does not set it (the
#: planner's default is the full extension: a servo holding it there, its integral pressing into the stiff end
#: stop, made the plant's implicit steps fail).
END_MARGIN = 5.0
#: A cell of the face counts as cut when it is this much deeper than the face, mm (above the kernel's float32
#: resolution of the surface, below any pick's depth of cut).
CUT_DEPTH = 1.0
#: The cycle gives up (with a warning) after this many times the path's own duration plus a minute: a feed the
#: guard or the governor holds stopped for good would otherwise hold the machine for ever.
TIMEOUT_FACTOR = 10.0
#: After the path's end the servos settle this long, s.
SETTLE = 0.5
#: A section is refused when less than this fraction of its area lies within the head's reach from where the
#: machine stands (the plan's region for the head centre widened by the circle round the head's outline, the
#: largest tip radius and axial reach of its tips: a generous estimate, so that only sections clearly beyond the
#: machine are refused: on transverse-72 rect-4.5x3.5 gives 0.99, a 2.6 x 1.7 m rectangle 0.98, a 12 x 9 m one
#: 0.51).  Chosen, not measured.
MIN_REACH = 0.9


@dataclass(frozen=True)
class ControlOptions:
    """The ``[control]`` table: the servo ``gains``, the ``governor``, the ``guard``, the ``sensors``, the
    ``sump_rate`` mm/s."""

    gains: ControlGains = field(default_factory=ControlGains)
    governor: GovernorOptions = field(default_factory=GovernorOptions)
    guard: GuardOptions = field(default_factory=GuardOptions)
    sensors: SensorModel = field(default_factory=SensorModel)
    sump_rate: float = SUMP_RATE

    @classmethod
    def of(cls, data: dict) -> ControlOptions:
        """From a TOML's tables: ``[control]`` (``kp``, ``ki``, ``period``, ``kp_margin``, ``sump_rate``),
        ``[control.governor]``, ``[control.guard]`` and ``[sensors]``; unknown keys are refused."""
        data = dict(data)
        control, sensors = dict(data.pop("control", {})), dict(data.pop("sensors", {}))
        if data:
            raise InputError(f"unknown table(s) {', '.join(sorted(data))}; a control file has [control], "
                             "[control.governor], [control.guard] and [sensors]", key=sorted(data)[0])
        parts = {"governor": GovernorOptions, "guard": GuardOptions}
        made = {}
        for name, kind in parts.items():
            made[name] = _build(kind, control.pop(name, {}), f"control.{name}")
        sump = control.pop("sump_rate", SUMP_RATE)
        made["gains"] = _build(ControlGains, control, "control")
        made["sensors"] = _build(SensorModel, sensors, "sensors")
        return cls(**made, sump_rate=checks.real(sump, "control.sump_rate", unit="mm/s", lo=0.1, hi=1000.0))


def _build(kind, values: dict, table: str):
    names = set(kind.__dataclass_fields__)
    unknown = sorted(set(values) - names)
    if unknown:
        raise InputError(f"[{table}]: unknown key(s) {', '.join(unknown)}; valid: {', '.join(sorted(names))}",
                         key=unknown[0])
    try:
        return kind(**values)
    except TypeError as exc:
        raise InputError(f"[{table}]: {exc}", key=table) from None


class Path:
    """The cycle's setpoints in path time: ``tau`` ``(n,)`` s, ``ref`` and ``rate`` ``(n, 3)`` mm, mm/s (H, l_Y,
    l_S), piecewise linear between the samples; ``sump_end`` the tau where the plan's path begins."""

    def __init__(self, tau: np.ndarray, ref: np.ndarray, rate: np.ndarray, sump_end: float):
        self.tau, self.ref, self.rate, self.sump_end = tau, ref, rate, float(sump_end)
        self.end = float(tau[-1])
        # what at() reads, in the forms fastest to read one sample of (it runs several times per period): the
        # times as floats for bisect, the setpoints and rates side by side (one interpolation)
        self._times, self._both = tau.tolist(), np.concatenate([ref, rate], axis=1)

    @classmethod
    def sump_then(cls, start: np.ndarray, l_S1: float, sump_rate: float, tau: np.ndarray, ref: np.ndarray,
                  rate: np.ndarray, dt: float = 0.05) -> Path:
        """From ``start`` (H, l_Y, l_S mm) the sleeve to ``l_S1`` at ``sump_rate`` mm/s, then the setpoints ``ref``
        ``(n, 3)`` and ``rate`` ``(n, 3)`` at path times ``tau`` ``(n,)`` s (from 0)."""
        T_s = (l_S1 - start[2]) / sump_rate
        ts = np.linspace(0.0, T_s, max(int(np.ceil(T_s / dt)), 1) + 1)
        sump_ref = np.stack([np.full_like(ts, start[0]), np.full_like(ts, start[1]), start[2] + sump_rate * ts], axis=1)
        sump_rate_ = np.tile([0.0, 0.0, sump_rate], (ts.size, 1))
        sump_rate_[-1, 2] = 0.0
        return cls(np.concatenate([ts, T_s + 1e-9 + tau]), np.concatenate([sump_ref, ref]),
                   np.concatenate([sump_rate_, rate]), T_s)

    @classmethod
    def of_plan(cls, plan: Plan, l_S0: float, sump_rate: float) -> Path:
        """The sump at the plan's first point from ``l_S0`` to the plan's sleeve stroke, then the plan."""
        stops = plan.stops()
        tp = plan.run_times(plan.scenario.time_grid())
        act = actuator_states(plan.scenario, tp)
        ref = np.stack([act["H"], act["l_Y"], np.full_like(tp, plan.l_S)], axis=1)
        rate = np.stack([act["H_dot"], act["l_Y_dot"], np.zeros_like(tp)], axis=1)
        return cls.sump_then(np.array([stops["H"][0], stops["l_Y"][0], l_S0]), plan.l_S, sump_rate, tp, ref, rate,
                             plan.options.dt)

    @classmethod
    def traverse(cls, start: np.ndarray, web: float, H1: float, rate: float, sump_rate: float) -> Path:
        """A sump of ``web`` + :data:`APPROACH` mm from ``start`` (H, l_Y, l_S mm), then a slew to ``H1`` at ``rate``
        mm/s (a short cycle: what the tests run)."""
        T = abs(H1 - start[0]) / rate
        tau = np.array([0.0, T])
        S1 = start[2] + web + APPROACH
        ref = np.array([[start[0], start[1], S1], [H1, start[1], S1]])
        v = np.array([[np.sign(H1 - start[0]) * rate, 0.0, 0.0]] * 2)
        return cls.sump_then(np.asarray(start, dtype=float), S1, sump_rate, tau, ref, v)

    def at(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """The setpoints ``(3,)`` mm and their rates ``(3,)`` mm/s (per s of path time) at ``tau``."""
        times = self._times
        i = min(max(bisect_right(times, tau) - 1, 0), len(times) - 2)
        f = min(max((tau - times[i]) / (times[i + 1] - times[i]), 0.0), 1.0)
        both = (1 - f) * self._both[i] + f * self._both[i + 1]
        return both[:3], both[3:]


@dataclass
class Cut:
    """A cycle's results (module docstring): ``drive`` the plant's :class:`~roadheader.dynamics.drive.Drive` with
    the controller's columns in its table, ``summary`` figures by name, ``plan`` the kinematic plan, ``path``,
    ``rock`` as placed, ``warnings``."""

    drive: Drive
    summary: dict[str, float]
    plan: Plan | None
    path: Path
    rock: Rock
    warnings: list[str] = field(default_factory=list)
    #: The controller's values per period (``t``, ``tau``, ``s``, ..., as the table's columns of the same names).
    log: dict[str, np.ndarray] | None = None
    #: Over the wire (:func:`~roadheader.control.wire.wire_cycle`): the twin's readings with the controller's
    #: columns, in place of the drive table.
    readings: object = None

    @property
    def table(self):
        """The drive table (in process), or the readings (over the wire)."""
        return self.drive.table if self.drive is not None else self.readings


def head_front(machine: Machine, H: float, l_Y: float, l_S: float) -> float:
    """The largest x (mm) the picks' tips reach over a turn of the head at the strokes (machine frame)."""
    theta3 = np.linspace(0.0, 2 * np.pi, 73)
    res = forward(machine, {"H": np.full_like(theta3, H), "l_Y": np.full_like(theta3, l_Y),
                            "l_S": np.full_like(theta3, l_S), "theta3": theta3})
    return float(res.picks.position[..., 0].max())


def default_web(machine: Machine) -> float:
    """:data:`WEB_FRACTION` of the head's largest tip radius, mm."""
    return float(WEB_FRACTION * outline_circles(machine)[:, 0].max())


@dataclass(frozen=True)
class Placement:
    """Where a cycle runs (:func:`place`): the kinematic ``plan``, the ``rock`` with its face placed, the cycle's
    ``path`` and the section's ``pose``."""

    plan: Plan
    rock: Rock
    path: Path
    pose: Pose

    @property
    def start(self) -> dict[str, float]:
        """The machine's strokes at the path's start (mm, by :data:`~roadheader.control.servo.AXES`)."""
        return dict(zip(AXES, (float(v) for v in self.path.ref[0])))


def place(machine: Machine, rock: Rock, section: Section, *, web: float | None = None,
          control: ControlOptions | None = None, plan: Plan | None = None, min_reach: float = MIN_REACH) -> Placement:
    """Plan ``section`` (unless a ``plan`` for ``machine`` is given) and place ``rock``'s face so that the sump at the
    plan's first point ends ``web`` mm in it (module docstring); a section of which less than ``min_reach`` is in
    the head's reach (:data:`MIN_REACH`) is a :class:`~roadheader.errors.PlanError`."""
    control = control or ControlOptions()
    if not isinstance(rock, Rock) or not isinstance(section, Section):
        raise InputError("cut_cycle needs a Rock and a Section", key="rock")
    web = default_web(machine) if web is None else checks.real(web, "web", unit="mm", lo=0.0, lo_open=True,
                                                               hi=2000.0)
    if plan is None:
        options = replace(section.options, standoff=control.guard.standoff, web=web)
        if options.l_S is None and machine.limits.l_S is not None:
            options = replace(options, l_S=machine.limits.l_S[1] - END_MARGIN)
        plan = plan_section(machine, section, options)
    elif plan.fit.machine.name != machine.name:
        raise InputError(f"the plan is for machine {plan.fit.machine.name!r}, not {machine.name!r}", key="plan")
    radius = float(np.hypot(*outline_circles(machine).T).max())
    reach = plan.region.buffer(radius).intersection(plan.section).area / plan.section.area
    if reach < min_reach:
        raise PlanError(f"{section.source}: only {reach:.0%} of the section is in the head's reach from where the "
                        f"machine stands (the head centre's region widened by the {radius:.0f} mm round the head); "
                        f"give a section the machine can cut (at least {min_reach:.0%} in reach)", key="section")
    stops = plan.stops()
    H0, Y0, S1 = float(stops["H"][0]), float(stops["l_Y"][0]), plan.l_S
    S0 = S1 - web - APPROACH
    lo = machine.limits.l_S[0]
    if S0 < lo:
        raise InputError(f"web {web:g} mm: the sump would start at l_S = {S0:g} mm, behind the sleeve's end {lo:g} mm "
                         f"(the plan holds l_S = {S1:g} mm); give a web of at most {S1 - lo - APPROACH:g} mm",
                         key="web")
    placed = replace(rock, face_x=head_front(machine, H0, Y0, S1 - web))
    path = Path.of_plan(plan, S0, control.sump_rate)
    return Placement(plan, placed, path, Pose.of_section(plan.floor, section.centre, plan.heading))


def cut_cycle(machine: Machine, rock: Rock, section: Section, *, web: float | None = None,
              control: ControlOptions | None = None, plan: Plan | None = None,
              link: MachineLink | None = None, dt: float = DEFAULT_DT) -> Cut:
    """Run the automatic cycle (module docstring) of ``section`` in ``rock`` with ``web`` mm (default
    :func:`default_web`) on ``machine``, in process (a :class:`PlantLink`) unless a ``link`` is given (a machine
    whose rock is placed as :attr:`Cut.rock` says; its records are not the cycle's then)."""
    control = control or ControlOptions()
    at = place(machine, rock, section, web=web, control=control, plan=plan)
    plan = at.plan
    out = run_cycle(machine, at.rock, at.path, section, at.pose, control, link, dt)
    out.plan = plan
    if out.drive is not None:
        out.summary.update(face_figures(out.drive.surface, plan.section))
        out.summary.update(plan_figures(machine, out, plan.section))
        # the plan's own face-view figure (what `roadheader plan` reports): the bands of its web swept along the
        # path, as if the head were web deep everywhere; on a planar face at a fixed sleeve it is not (the boom's
        # arc takes it from about -25 to 550 mm deep over rect-4.5x3.5 at a 300 mm web, docs/guides/control.md)
        out.summary["plan_coverage_outline"] = (plan_areas(machine, plan).cut.intersection(plan.section).area /
                                                plan.section.area)
    return out


def path_surface(machine: Machine, path: Path, rock: Rock, t: np.ndarray, tau: np.ndarray, theta3: np.ndarray, *,
                 resolution: float = DEFAULT_RESOLUTION, extent=None):
    """The rock surface (:class:`~roadheader.cutting.surface.RockSurface`, cells of ``resolution`` mm on the
    plant's lattice, over ``extent`` as :class:`~roadheader.cutting.loads.LoadsRun` takes it) that ``path`` cuts
    into ``rock`` (placed) followed exactly on a cycle's timing: at each machine time of ``t`` ``(n,)`` s
    (increasing) the strokes the path sets at ``tau`` ``(n,)`` s of path time (linear between its samples), the head
    at ``theta3`` ``(n,)`` rad, cut by the cutting kernel as the plant cuts the cycle's.  Given the plant's own
    states' times the two cuts are sampled alike (the kernel sweeps the picks' footprints between the states; at 5
    ms a traverse's cut cells fall 0.3 % short of a fine sampling's, at the plant's 2 ms step 0.1 %)."""
    states = {"t": t, **{k: np.interp(tau, path.tau, path.ref[:, i]) for i, k in enumerate(AXES)}, "theta3": theta3}
    run = LoadsRun(machine, states, rock, resolution=resolution, extent=extent)
    for _ in run:
        pass
    return run.surface


def plan_figures(machine: Machine, cut: Cut, section) -> dict[str, float]:
    """What the kinematic plan covers, against what the cycle ``cut`` (in process: its drive table, log and rock's
    surface) cut of ``section`` (placed, face view: z, y mm), cell by cell on the plant's grid: the cycle's path
    (the sump, then the plan) followed exactly on the cycle's own timing (:func:`path_surface`: at each of the
    plant's states the path at the cycle's ``tau`` then, the head at its ``theta3``, on the plant's grid
    :func:`~roadheader.dynamics.plant.head_reach`), so that the two cuts differ by the tracking alone (not by the
    head's turns per mm of a slower, governed feed).  ``plan_coverage`` the fraction of the section that path cuts
    (as :func:`face_figures`: cells cut more than :data:`CUT_DEPTH` mm deep, at their centres); ``coverage_of_plan``
    the cells the cycle cuts in the section / the cells the path cuts there (the cycle's coverage /
    plan_coverage); ``plan_missed`` the cells the path cuts in the section that the cycle leaves standing / the
    cells the path cuts there (the one-sided loss: the ratio nets the cycle's extra cut off against it);
    ``plan_overcut`` mm the path's own over-cut (``overcut_max`` of its surface)."""
    tab = cut.drive.table
    t = tab["t"].to_numpy()
    plant = cut.drive.surface
    # the path time at each state: the controller's tau at each period's reading, linear between (the servo is
    # commanded the setpoint there and its rate times s, so the setpoint moves on linearly within the period)
    surface = path_surface(machine, cut.path, cut.rock, t, np.interp(t, cut.log["t"], cut.log["tau"]),
                           tab["theta3"].to_numpy(), resolution=plant.h,
                           extent=head_reach(machine, cut.drive.model.limits))
    cells = _cells(surface, section)
    kinematic = face_figures(surface, section, cells=cells)
    path_cut, inside = cells[0] & cells[1], cells[1]
    planned = np.count_nonzero(path_cut)
    cycle_cut = (np.asarray(plant.x) > plant.face_x + CUT_DEPTH) & inside    # the same grid: the same cells inside
    shares = np.array([np.count_nonzero(cycle_cut), np.count_nonzero(path_cut & ~cycle_cut)]) / planned if planned \
        else np.full(2, np.nan)
    return {"plan_coverage": kinematic["coverage"], "coverage_of_plan": float(shares[0]),
            "plan_missed": float(shares[1]), "plan_overcut": kinematic["overcut_max"]}


def _cells(surface, section, depth: float = CUT_DEPTH):
    """The cells of ``surface`` ``(ny, nz)`` cut more than ``depth`` mm deep, those whose centres lie inside
    ``section`` (placed, face view: z, y mm), both ``(ny, nz)`` bool, and the centres' z and y ``(ny, nz)`` mm."""
    import shapely

    ny, nz = surface.x.shape
    Z, Y = np.meshgrid(surface.z0 + surface.h * np.arange(nz), surface.y0 + surface.h * np.arange(ny))
    return np.asarray(surface.x) > surface.face_x + depth, shapely.contains_xy(section, Z, Y), Z, Y


def face_figures(surface, section, depth: float = CUT_DEPTH, cells=None) -> dict[str, float]:
    """The cut face against the design section (placed, face view: z, y mm): ``overcut_max`` mm, the farthest cell
    cut more than ``depth`` mm deep from the section (0: none outside), ``undercut_area`` m^2 of the section not
    cut, ``coverage`` the fraction of its area cut (cells of ``surface.h`` mm, at their centres; ``cells`` what
    :func:`_cells` gives of them, if known)."""
    import shapely

    cut, inside, Z, Y = _cells(surface, section, depth) if cells is None else cells
    cell = surface.h ** 2
    outside = cut & ~inside
    over = float(shapely.distance(section.exterior, shapely.points(Z[outside], Y[outside])).max()) if \
        outside.any() else 0.0
    area_in = float(inside.sum()) * cell
    covered = float((cut & inside).sum()) * cell
    return {"overcut_max": over, "undercut_area": (area_in - covered) / 1e6,
            "coverage": covered / area_in if area_in > 0 else float("nan")}


def run_cycle(machine: Machine, rock: Rock, path: Path, section: Section, pose: Pose,
              control: ControlOptions | None = None, link: MachineLink | None = None,
              dt: float = DEFAULT_DT, timeout: float | None = None) -> Cut:
    """Follow ``path`` in ``rock`` (placed: its face where the path expects it), governed and guarded against
    ``section`` at ``pose``; in process (a :class:`~roadheader.dynamics.plant.Plant` stepped by ``dt`` s) unless a
    ``link`` is given; given up after ``timeout`` s of machine time (default :data:`TIMEOUT_FACTOR`)."""
    control = control or ControlOptions()
    start = dict(zip(AXES, (float(v) for v in path.ref[0])))
    plant = None
    if link is None:
        plant = Plant(machine, rock, start=start, dt=dt)
        link = PlantLink(plant)
    gains = control.gains
    model = plant.model if plant is not None else Plant(machine, None, start=start).model
    x0 = model.start(**start)
    lins = linearise(model, x0)          # once: the gains' check and the servo's pressure feedback both use it
    check_gains(gains, model, x0, int(round(control.sensors.delay / gains.period)), lins)
    servo = Servo.of(gains, model, x0, lins)
    removal = (removal_profile(machine, path.tau, path.ref, rock.face_x, (path.sump_end,))
               if control.governor.lookahead > 0 else None)
    governor = Governor(machine, control.governor, gains.period, servo.areas, removal)
    guard = Guard(machine, section, pose, control.guard, control.sensors, gains.period)
    limit = TIMEOUT_FACTOR * path.end + 60.0 if timeout is None else checks.real(timeout, "timeout", unit="s",
                                                                                  lo=0.0, lo_open=True, hi=1e6)
    log = _cycle(link, path, servo, governor, guard, gains.period, limit)
    out = Cut(None, {}, None, path, rock, log=log)
    if log["failed"] is not None:
        out.warnings.append(f"the cycle stopped: {log['failed']}")
    else:
        link.finish()
    if plant is not None:
        log.pop("failed")
        out.drive = _results(plant, log.pop("elapsed"))
        _annotate(out, machine, log)
        if plant.stalled is not None:
            out.warnings.append(f"the head stalled at t = {plant.stalled:g} s despite the governor: give a lower "
                                "control.governor.power or gain")
    return out


def _cycle(link: MachineLink, path: Path, servo: Servo, governor: Governor, guard: Guard, period: float,
           limit: float) -> dict[str, np.ndarray]:
    """The control loop, given up at machine time ``limit`` s; the controller's values per period."""
    rows = []
    tau, t_end, failed = 0.0, None, None
    started = time.perf_counter()
    while True:
        reading = link.read()
        y = np.array([reading.values[k] for k in AXES])
        force = servo.forces(reading.values)
        ref, rate = path.at(tau)              # once per period: the guard's setpoint and the servo's
        s_gov = governor.update(reading, force, tau)
        s_guard = guard.limit(reading, path, tau, ref)
        s = min(s_gov, s_guard)
        u = servo.command(guard.clamp(ref, servo.integral, servo.gains.ki), s * rate, y, force)
        rows.append((reading.t, tau, s, s_gov, s_guard, guard.c, *ref))
        if tau >= path.end:
            t_end = reading.t if t_end is None else t_end
            if reading.t >= t_end + SETTLE:
                break
        elif reading.t > limit:
            failed = (f"the path was at {tau:.4g} of its {path.end:.4g} s after {reading.t:.4g} s of machine time (the "
                      f"feed held at s = {s:.3g}: governor {s_gov:.3g}, guard {s_guard:.3g}); given up")
            break
        try:
            if not link.command(u, period):
                failed = link.message          # None for a stalled head (said below), else the lost link's
                break
        except RoadheaderError as exc:         # the plant failed (a step that does not converge): stop there
            failed = str(exc)
            break
        before, tau = tau, min(tau + s * period, path.end)
        if before < path.sump_end <= tau:
            governor.restart()
    log = dict(zip(("t", "tau", "s", "s_governor", "s_guard", "clearance", "ref_H", "ref_l_Y", "ref_l_S"),
                   np.array(rows).T))
    log["elapsed"] = time.perf_counter() - started
    log["t_end"], log["failed"] = t_end, failed
    return log


def trailing_mean(t: np.ndarray, x: np.ndarray, window: float) -> np.ndarray:
    """The mean of ``x`` ``(n,)`` over the last ``window`` s before each time of ``t`` ``(n,)`` s (increasing; the
    samples held from each time to the next, as the plant's commands are; over what there is before ``t[0] +
    window``), ``(n,)``."""
    area = np.concatenate(([0.0], np.cumsum(x[:-1] * np.diff(t))))
    back = np.maximum(t - window, t[0])
    span = t - back
    mean = (area - np.interp(back, t, area)) / np.where(span > 0, span, 1.0)
    return np.where(span > 0, mean, x)


def controller_columns(tab, machine: Machine, log: dict) -> None:
    """The controller's columns (module docstring) into ``tab`` (a DataFrame with ``t``, ``H``, ``l_Y``, ``l_S``):
    the log's values held from each period's reading on, the errors and the head centre's tracking error (mm)."""
    t = tab["t"].to_numpy()
    i = np.clip(np.searchsorted(log["t"], t, side="right") - 1, 0, log["t"].size - 1)
    for k in ("tau", "s", "s_governor", "s_guard", "clearance", "ref_H", "ref_l_Y", "ref_l_S"):
        tab[k] = log[k][i]
    for k in AXES:
        tab[f"e_{k}"] = tab[f"ref_{k}"] - tab[k]
    o3 = head_centre(machine, tab["H"].to_numpy(), tab["l_Y"].to_numpy(), tab["l_S"].to_numpy())
    o3_ref = head_centre(machine, tab["ref_H"].to_numpy(), tab["ref_l_Y"].to_numpy(), tab["ref_l_S"].to_numpy())
    tab["tracking_error"] = np.linalg.norm(o3 - o3_ref, axis=1)


def controller_figures(tab, path: Path, log: dict) -> dict[str, float]:
    """The figures of a cycle that its controller's side sees (``tab`` with the sensors and
    :func:`controller_columns`; in process or over the wire): ``cycle_time`` s from the first period to the path's
    end, ``plan_time`` s, ``web`` mm, ``p_Y_peak`` MPa, ``tracking_error_max`` mm (on the plan's path, after the
    sump), ``tracking_error_sump_max`` mm (in the sump), ``clearance_min`` mm (estimated), ``speed_mean`` (the mean
    speed factor)."""
    t0 = float(log["t"][0])
    t = tab["t"].to_numpy() - t0
    tau = tab["tau"].to_numpy()
    # both in path time: the governed sump takes longer in machine time than the path's sump_end
    on_path = (tau >= path.sump_end) & (tau < path.end)
    in_sump = tau < path.sump_end
    error = tab["tracking_error"].to_numpy()
    t_end = log["t_end"] - t0 if log["t_end"] is not None else float(t[-1])
    return {"cycle_time": float(t_end), "plan_time": float(path.end),
            "web": float(path.ref[-1, 2] - path.ref[0, 2] - APPROACH),
            "p_Y_peak": float(max(tab["p_a_Y"].max(), tab["p_b_Y"].max())),
            "tracking_error_max": float(error[on_path].max(initial=0.0)),
            "tracking_error_sump_max": float(error[in_sump].max(initial=0.0)),
            "clearance_min": float(np.min(log["clearance"][np.isfinite(log["clearance"])], initial=np.inf)),
            "speed_mean": float(np.mean(log["s"]))}


def _annotate(out: Cut, machine: Machine, log: dict) -> None:
    """The controller's columns into the drive table, and the summary."""
    tab = out.drive.table
    controller_columns(tab, machine, log)
    t = tab["t"].to_numpy()
    dt = np.diff(t, prepend=t[0])
    P = tab["P_motor"].to_numpy()
    turn = machine.actuators.drives.turn_time
    # while cutting: a pick has cut within the last turn of the head (the head is in the rock; the instants between
    # the lacing's pulses, when no pick touches, are cutting time too)
    cutting = trailing_mean(t, (tab["n_cutting"].to_numpy() > 0).astype(float), turn) > 0
    P_turn = trailing_mean(t, P, turn)
    # the power figures from the first pick in rock on: the motor's start (its breakdown torque accelerating the
    # head, ~2.3 x the rating for about a second on transverse-72) is no cutting load
    first = int(np.argmax(cutting)) if cutting.any() else t.size
    P_after, dt_after, P_turn_after = P[first:], dt[first:], P_turn[first:]
    installed = float(machine.actuators.drives.power_at_head)
    volume = float(tab["dV"].sum()) * 1e-9
    t_cut = float(dt[cutting].sum())
    energy = float(np.dot(tab["P_cut"].to_numpy(), dt)) / 1e3          # MJ
    s = out.drive.summary
    out.summary = {
        **controller_figures(tab, out.path, log),
        "volume": volume, "specific_energy": energy / volume if volume > 0 else float("nan"),
        "icr_achieved": 3600 * volume / t_cut if t_cut > 0 else float("nan"),
        "power_installed": installed,
        "power_mean_cutting": float(np.dot(P[cutting], dt[cutting]) / t_cut) if t_cut > 0 else 0.0,
        "power_peak": float(P_after.max(initial=0.0)),
        "time_over_power": float(dt_after[P_turn_after > installed].sum()),
        "time_over_power_instant": float(dt_after[P_after > installed].sum()),
        "time_cutting": t_cut,
        "run_time": s["run_time_s"], "real_time_factor": s["real_time_factor"],
        "stalled_at": s["stalled_at_s"] if s["stalled_at_s"] is not None else float("nan"),
    }
