"""Cutting-path planning: the S-shaped sweep that cuts a design section, as actuator setpoints.

The planner works in the face view (:mod:`~roadheader.workspace`):

1. the region where the head centre O3 may go is the design outline shrunk by
   ``margin`` and eroded by the head's outline (its convex hull at zero slew:
   the widest it gets), intersected with where O3 can reach with the sleeve at
   ``l_S`` -- the erosion is exact for convex sections (rectangle, arch,
   trapezoid) and conservative otherwise;
2. horizontal passes cross that region at heights ``step`` apart or less, from
   the floor up (or the roof down), alternating direction (boustrophedon);
3. each pass end is a waypoint, turned into actuator strokes in closed form
   (:func:`~roadheader.ik.face_inverse`): on a pass only the slew moves (height
   depends on theta2 and l_S alone), between passes only the lift cylinder;
4. each move is the fastest rest-to-rest move that keeps every moving actuator
   within its rate and acceleration limits, all actuators on one trapezoidal
   time law (:func:`sync_move`), so the path between waypoints is the straight
   line in actuator space.

The plan's time is the sum of its moves (getting to the first waypoint is not
counted); its cut is the area the head outline sweeps along the simulated
path, compared with the design outline by :class:`~roadheader.workspace.Coverage`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from ..errors import InputError, SizeError
from ..kinematics.inverse import face_inverse
from ..model.machine import Machine
from ..motion.profiles import ConstantRate, MoveSequence, Trapezoid
from ..motion.scenario import Scenario
from ..motion.simulation import actuator_states
from .plan_options import PlanOptions
from .section import Section
from .workspace import (
    Coverage, envelope, face_view, head_centre, head_centre_reach, outlines, require_limits, swept,
)
#: Candidate positions per pass in the scan for the pass ends (then as many / 8 around each end).
PASS_SCAN = 801
#: A head outline may touch the (shrunk) design outline within this, mm: round-off, not over-cut.
FIT_TOLERANCE = 1e-6
#: The most head outlines one swept cut is made of.
MAX_OUTLINES = 200_000
#: Shape fractions t_accel / T tried by sync_move.
_FRACTIONS = np.linspace(0.005, 0.5, 200)


@dataclass(frozen=True)
class Move:
    """One synchronized move: duration ``T`` (s), and which actuator and limit ("rate" or "accel") bound it."""

    T: float
    fraction: float
    actuator: str
    limit: str


def sync_move(strokes: dict[str, float], limits: dict[str, tuple[float, float]]) -> Move:
    """The fastest rest-to-rest move of all ``strokes`` (mm) on one symmetric trapezoidal time law.

    With accelerating and decelerating phases a fraction f of the time T each, an actuator with stroke
    d needs ``T >= |d| / ((1 - f) rate)`` and ``T >= sqrt(|d| / (f (1 - f) accel))``; T is the smallest
    over f of the largest of these.
    """
    names = [k for k, d in strokes.items() if d != 0]
    if not names:
        return Move(0.0, 0.5, "none", "none")
    d = np.array([abs(strokes[k]) for k in names])[:, None]
    v = np.array([limits[k][0] for k in names])[:, None]
    a = np.array([limits[k][1] for k in names])[:, None]
    f = _FRACTIONS[None, :]
    by_rate, by_accel = d / ((1 - f) * v), np.sqrt(d / (f * (1 - f) * a))
    need = np.maximum(by_rate, by_accel)                              # (n_actuators, n_fractions)
    j = int(np.argmin(need.max(axis=0)))
    i = int(np.argmax(need[:, j]))
    return Move(float(need[i, j]), float(_FRACTIONS[j]), names[i], "rate" if by_rate[i, j] >= by_accel[i, j] else "accel")


@dataclass(frozen=True)
class Plan:
    """A planned sweep.  ``waypoints`` ``(n, 2)`` face-view (u, v) mm of O3; ``H``, ``l_Y`` ``(n,)`` mm at them;
    ``moves`` between consecutive waypoints; ``scenario`` the setpoints as a runnable scenario; ``allowed``
    the region O3 was kept in; ``section`` the placed design outline; ``floor`` (mm)."""

    waypoints: np.ndarray
    H: np.ndarray
    l_Y: np.ndarray
    l_S: float
    moves: tuple[Move, ...]
    scenario: Scenario
    allowed: object
    section: object
    floor: float
    options: PlanOptions
    heading: float = 0.0

    @property
    def duration(self) -> float:
        return float(sum(m.T for m in self.moves))

    def binding(self) -> dict[str, float]:
        """Seconds of the plan bounded by each ``actuator limit`` (e.g. ``"H rate"``)."""
        out: dict[str, float] = {}
        for m in self.moves:
            key = f"{m.actuator} {m.limit}"
            out[key] = out.get(key, 0.0) + m.T
        return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def plan_section(machine: Machine, section: Section, options: PlanOptions | None = None) -> Plan:
    """Plan the sweep of ``section`` (see the module docstring); :class:`InputError` if nothing fits."""
    if not isinstance(machine, Machine) or not isinstance(section, Section):
        raise InputError("plan_section needs a Machine and a Section", key="machine")
    options = options or section.options
    slew, lift, sleeve = require_limits(machine, "planning")
    l_S = options.l_S if options.l_S is not None else (sleeve[0] + sleeve[1]) / 2
    if not sleeve[0] <= l_S <= sleeve[1]:
        raise InputError(f"{section.source}: plan.l_S = {l_S:g} mm is outside limits.l_S = [{sleeve[0]:g}, {sleeve[1]:g}]")
    h = section.heading
    # Default floor: the lowest point the head reaches with the sleeve where the plan holds it.
    floor = section.floor if section.floor is not None else envelope(machine, heading=h, l_S=l_S).bounds[1]
    placed = section.placed(floor)
    mid = np.array([(lift[0] + lift[1]) / 2])
    o3 = face_view(head_centre(machine, [0.0], mid, [l_S]), h)[0]
    head = shapely.convex_hull(outlines(machine, [0.0], mid, [l_S], heading=h)[0])
    shape = shapely.affinity.translate(head, -o3[0], -o3[1])
    inner = placed.buffer(-options.margin) if options.margin > 0 else placed
    allowed = inner
    for k in shapely.get_coordinates(shape):
        allowed = allowed.intersection(shapely.affinity.translate(inner, -k[0], -k[1]))
    allowed = allowed.intersection(head_centre_reach(machine, heading=h, l_S=l_S))
    if allowed.is_empty:
        raise InputError(f"{section.source}: the head does not fit inside the section (margin {options.margin:g} mm) "
                         f"anywhere it can reach; the head outline is {_size(shape)} mm")
    step = options.step if options.step is not None else 0.8 * (shape.bounds[3] - shape.bounds[1])
    lo, hi = allowed.bounds[1], allowed.bounds[3]
    n_pass = int(np.ceil((hi - lo) / step)) + 1 if hi > lo else 1
    levels = np.linspace(lo + 1e-6, hi - 1e-6, n_pass) if n_pass > 1 else np.array([(lo + hi) / 2])
    if options.start == "roof":
        levels = levels[::-1]
    tolerant = inner.buffer(FIT_TOLERANCE)
    points = []
    for v in levels:
        ends = _pass_ends(machine, tolerant, allowed, v, l_S, h, slew, lift)
        if ends is None:
            continue
        ends = ends if len(points) // 2 % 2 == 0 else ends[::-1]
        points += [(ends[0], v), (ends[1], v)]
    if not points:
        raise InputError(f"{section.source}: no pass fits inside the section with margin {options.margin:g} mm")
    waypoints = np.array(points)
    theta1, theta2, l_Y = face_inverse(machine, waypoints[:, 0], waypoints[:, 1], l_S, heading=h)
    H = theta1 * machine.geometry.pinion_radius
    limits = {"H": (options.H.rate, options.H.accel), "l_Y": (options.l_Y.rate, options.l_Y.accel)}
    moves, t = [], 0.0
    tracks = {"H": [], "l_Y": []}
    for i in range(len(waypoints) - 1):
        strokes = {"H": H[i + 1] - H[i], "l_Y": l_Y[i + 1] - l_Y[i]}
        move = sync_move(strokes, limits)
        moves.append(move)
        if move.T > 0:
            f = move.fraction
            for k, start in (("H", H[i]), ("l_Y", l_Y[i])):
                accel = strokes[k] / (f * (1 - f) * move.T**2)
                tracks[k].append(Trapezoid(start, accel, f * move.T, (1 - 2 * f) * move.T, f * move.T, t))
        t += move.T
    profiles = {k: MoveSequence(tuple(v)) if v else ConstantRate(start=float(first))
                for (k, v), first in zip(tracks.items(), (H[0], l_Y[0]))}
    scenario = Scenario(f"plan {section.name}", max(t, options.dt), options.dt,
                        {**profiles, "l_S": ConstantRate(start=l_S), "theta3": ConstantRate(rate=options.omega3)},
                        source=f"plan of {section.source}")
    return Plan(waypoints, H, l_Y, l_S, tuple(moves), scenario, allowed, placed, floor, options, h)


def _fits(machine: Machine, region, u, v, l_S, heading, slew, lift) -> np.ndarray:
    """Which face positions (u, v) of O3 (arrays) have the whole head outline inside ``region`` and every
    stroke within its limits."""
    theta1, theta2, l_Y = face_inverse(machine, u, v, l_S, heading=heading)
    H = theta1 * machine.geometry.pinion_radius
    ok = np.isfinite(H) & (H >= slew[0]) & (H <= slew[1]) & (l_Y >= lift[0]) & (l_Y <= lift[1])
    if ok.any():
        shapes = outlines(machine, H[ok], l_Y[ok], np.full(ok.sum(), l_S), heading=heading)
        ok[np.flatnonzero(ok)] = shapely.covers(region, shapes)
    return ok


def _pass_ends(machine: Machine, region, allowed, v, l_S, heading, slew, lift):
    """The extreme lateral positions of O3 on the pass at height ``v`` (mm) where the head still fits:
    a coarse scan over the allowed region's width, then a fine one around each end."""
    lo, hi = allowed.bounds[0] - 500.0, allowed.bounds[2] + 500.0
    u = np.linspace(lo, hi, PASS_SCAN)
    ok = _fits(machine, region, u, np.full_like(u, v), l_S, heading, slew, lift)
    if not ok.any():
        return None
    runs = np.split(np.arange(u.size), np.flatnonzero(np.diff(ok.astype(int))) + 1)
    run = max((r for r in runs if ok[r[0]]), key=len)
    ends = []
    for inside, outside in ((run[0], run[0] - 1), (run[-1], run[-1] + 1)):
        if outside < 0 or outside >= u.size:
            ends.append(u[inside])
            continue
        fine = np.linspace(u[inside], u[outside], PASS_SCAN // 8)
        fit = _fits(machine, region, fine, np.full_like(fine, v), l_S, heading, slew, lift)
        ends.append(fine[np.flatnonzero(fit)[-1]] if fit[0] else u[inside])
    return sorted(ends)


def _size(shape) -> str:
    b = shape.bounds
    return f"{b[2] - b[0]:.0f} x {b[3] - b[1]:.0f}"


def swept_cut(machine: Machine, plan: Plan):
    """The face-view area the head sweeps along the plan, from outlines every ``options.sample`` s."""
    s = plan.scenario
    count = s.duration / plan.options.sample
    if count > MAX_OUTLINES:
        raise SizeError(f"plan.sample = {plan.options.sample:g} s over {s.duration:.4g} s makes {count:.3g} head "
                        f"outlines; at most {MAX_OUTLINES} (give a larger sample)", key="sample")
    t = np.append(np.arange(0.0, s.duration, plan.options.sample), s.duration)
    act = actuator_states(s, t)
    return swept(machine, act["H"], act["l_Y"], act["l_S"], heading=plan.heading)


def plan_coverage(machine: Machine, plan: Plan) -> tuple[Coverage, Coverage]:
    """(what the plan cuts, what the full envelope could cut) against the design section."""
    cut = swept_cut(machine, plan)
    env = envelope(machine, heading=plan.heading)
    return Coverage(plan.section, cut, plan.floor), Coverage(plan.section, env, plan.floor)
