"""Cutting-path planning: a sweep that cuts every part of a design section the head can reach without
crossing the line, as actuator setpoints.

The planner works in the face view (:mod:`~roadheader.planning.workspace`), on the region where O3 may go:
where the head's clearance from the design line (:mod:`~roadheader.planning.fit`: exact, the outline's
support against the section's edges; the strokes within ``[limits]``) is at least ``standoff``, with the
sleeve at ``l_S``.

1. **S-sweep.**  Horizontal passes cross the region at heights ``step`` apart or less (default 0.8 x the band
   the head cuts at the plan's ``web``: its outline's height at full depth, ``2 sqrt(2 r web - web^2)`` at a
   shallow web), from the floor up (or the roof down), alternating direction; on a pass only the slew moves (height depends on theta2 and l_S).
   With the finish on, the lowest and highest passes are left out: the finish traces those edges itself.
2. **Along the line between passes.**  From the end of a pass to the start of the next, O3 follows the
   region's edge, so the head slides along the wall instead of cutting into it.
3. **Contour finish** (``finish``).  Then O3 follows the parts of the region's edge that the sweep has not
   traced -- floor, roof, an arch's crown, the wall between the other pairs of passes -- by the shortest
   walk along the edge that takes them all in (:func:`_finish`).
4. **Blended moves.**  The path is cut only at its sharp corners (a turn of more than ``CORNER`` between
   ``STEP`` mm samples); along each piece the actuators follow the time-optimal law within their rate and
   acceleration limits (:mod:`~roadheader.planning.timing`), passing through the samples without stopping.

The plan is checked on its own simulated run: the clearance at every time step of ``dt`` is at least
``-overcut_tolerance`` (else the path is traced again with 4x the standoff, up to 3 times, then
:class:`PlanError`).  :func:`plan_areas` gives the areas: section, achievable, cut, uncut, over-cut.
:attr:`Plan.plain_duration` is the time a plain S-sweep over all the levels takes, a stop at every pass end
and the moves between passes on the lift alone (the planner before the finish and the blending; it
over-cuts in those moves and leaves scallops along the walls).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.ops import substring

from ..errors import InputError, PlanError, SizeError
from ..model.machine import Machine
from ..motion.profiles import ConstantRate, MoveSequence
from ..motion.scenario import Scenario
from ..motion.source import actuator_states
from .fit import CUT_SAMPLES, Fit, achievable
from .plan_options import PlanOptions
from .section import Section
from .timing import path_moves
from .workspace import cut_band, face_view, head_centre, plan_sleeve, section_floor, swept, web_circles

#: Path samples along the face view, mm: the time law passes through them.
STEP = 10.0
#: A turn between samples above this (rad) is a corner: the actuators stop there.
CORNER = np.radians(3.0)
#: Path samples closer than this are one, mm (the tracing and its bisection leave such near-repeats).
MIN_GAP = 1e-3
#: A sample of the region's edge within this of the path so far counts as traced, mm.
TRACED = 1.0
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
class Leg:
    """One piece of the path, rest to rest: ``kind`` ("pass", "along", "finish"), O3's face-view ``points``
    ``(n, 2)`` mm, the strokes ``H``, ``l_Y`` ``(n,)`` mm there, its start time ``t`` and duration ``T`` (s)."""

    kind: str
    points: np.ndarray
    H: np.ndarray
    l_Y: np.ndarray
    t: float
    T: float


@dataclass(frozen=True)
class Plan:
    """A planned cut: its ``legs`` in order; ``scenario`` the setpoints as a runnable scenario; ``region``
    where O3 was kept (face view); ``fit`` the head against the placed design outline; ``section`` that
    outline; ``floor`` (mm); ``plain_duration`` (s) a plain S-sweep over all the levels; ``standoff`` (mm)
    the clearance the path was traced at.  The sleeve stroke and heading are the fit's."""

    legs: tuple[Leg, ...]
    scenario: Scenario
    region: object
    fit: Fit
    section: object
    floor: float
    options: PlanOptions
    plain_duration: float
    standoff: float

    @property
    def l_S(self) -> float:
        return self.fit.l_S

    @property
    def heading(self) -> float:
        return self.fit.heading

    @property
    def duration(self) -> float:
        return self.legs[-1].t + self.legs[-1].T

    @property
    def passes(self) -> int:
        return sum(leg.kind == "pass" for leg in self.legs)

    @property
    def waypoints(self) -> np.ndarray:
        """``(n, 2)`` face-view O3 where the actuators stop (each leg's start, and the last end), mm."""
        return np.array([leg.points[0] for leg in self.legs] + [self.legs[-1].points[-1]])

    def stops(self) -> dict[str, np.ndarray]:
        """Where and when the actuators stop: ``t`` (s), ``kind`` of the leg that starts there ("end" last),
        face-view ``u``, ``v`` of O3 and the strokes ``H``, ``l_Y``, ``l_S`` (mm), each ``(n,)``."""
        last = self.legs[-1]
        p = self.waypoints
        return {"t": np.array([leg.t for leg in self.legs] + [self.duration]),
                "kind": [leg.kind for leg in self.legs] + ["end"], "u": p[:, 0], "v": p[:, 1],
                "H": np.array([leg.H[0] for leg in self.legs] + [last.H[-1]]),
                "l_Y": np.array([leg.l_Y[0] for leg in self.legs] + [last.l_Y[-1]]),
                "l_S": np.full(len(p), self.l_S)}

    def run_times(self, t: np.ndarray) -> np.ndarray:
        """The times ``t`` (s) with the plan's stops added: the instants a check of the run must not miss."""
        return np.union1d(t, [leg.t for leg in self.legs] + [self.duration])

    def time_by_kind(self) -> dict[str, float]:
        """Seconds spent on passes, moves along the line between them, and the finish."""
        out = {k: 0.0 for k in ("pass", "along", "finish")}
        for leg in self.legs:
            out[leg.kind] += leg.T
        return out


def plan_section(machine: Machine, section: Section, options: PlanOptions | None = None) -> Plan:
    """Plan the cut of ``section`` (see the module docstring); :class:`InputError` if the head fits nowhere."""
    if not isinstance(machine, Machine) or not isinstance(section, Section):
        raise InputError("plan_section needs a Machine and a Section", key="machine")
    options = options or section.options
    l_S = plan_sleeve(machine, options, section.source)
    floor = section_floor(machine, section)
    placed = section.placed(floor)
    inner = placed.buffer(-options.margin) if options.margin > 0 else placed
    if inner.is_empty:
        raise InputError(f"{section.source}: plan.margin = {options.margin:g} mm leaves nothing of the section")
    fit = Fit(machine, inner, l_S, section.heading, options.overcut_tolerance)
    standoff = options.standoff
    for _ in range(3):
        plan = _plan_at(section, options, fit, placed, floor, standoff)
        if _worst_clearance(plan) >= 0:
            return plan
        standoff *= 4
    raise PlanError(f"{section.source}: the planned run's head outline crosses the line by more than "
                    f"plan.overcut_tolerance = {options.overcut_tolerance:g} mm even at a standoff of "
                    f"{standoff / 4:g} mm; give a smaller plan.dt or a larger overcut_tolerance")


def _plan_at(section, options, fit, placed, floor, standoff) -> Plan:
    region = fit.region(standoff)
    if region.is_empty:
        raise InputError(f"{section.source}: the head does not fit inside the section (margin "
                         f"{options.margin:g} mm) anywhere it can reach")
    area = max(shapely.get_parts(region), key=lambda g: g.area)
    ring = shapely.LinearRing(shapely.orient_polygons(area).exterior.coords)
    radius = fit.support_height()
    band = 2 * radius if options.web is None else float(cut_band(radius, options.web))
    step = options.step if options.step is not None else 0.8 * band
    lo, hi = area.bounds[1], area.bounds[3]
    n_pass = int(np.ceil((hi - lo) / step)) + 1 if hi > lo else 1
    levels = np.linspace(lo + 1e-6, hi - 1e-6, n_pass) if n_pass > 1 else np.array([(lo + hi) / 2])
    if options.start == "roof":
        levels = levels[::-1]
    passes = []
    for v in levels:
        cut = area.intersection(shapely.LineString([(area.bounds[0] - 1, v), (area.bounds[2] + 1, v)]))
        lines = [g for g in shapely.get_parts(cut) if g.geom_type == "LineString" and g.length > 0]
        if lines:
            ends = sorted(np.asarray(max(lines, key=lambda g: g.length).coords)[[0, -1]].tolist())
            passes.append(np.array(ends[::-1] if len(passes) % 2 else ends))
    if not passes:
        raise InputError(f"{section.source}: no pass fits inside the section with margin {options.margin:g} mm")
    limits = {"H": (options.H.rate, options.H.accel), "l_Y": (options.l_Y.rate, options.l_Y.accel)}
    plain = _plain_duration(fit, passes, limits)
    if options.finish and len(passes) > 2:
        passes = passes[1:-1]            # the finish traces the region's floor and roof edges itself
    pieces: list[tuple[str, np.ndarray]] = [("pass", passes[0])]
    for p in passes[1:]:
        pieces += [("along", _along(ring, pieces[-1][1][-1], p[0])), ("pass", p)]
    if options.finish:
        finish = _finish(ring, pieces)
        if finish is not None:
            pieces.append(("finish", finish))
    legs, t = [], 0.0
    for kind, points in pieces:
        for part in _split_at_corners(points):
            if legs:
                part[0] = legs[-1][0].points[-1]          # each leg starts where the last one stopped
            H, l_Y = fit.strokes(part[:, 0], part[:, 1])
            if not (np.isfinite(H).all() and np.isfinite(l_Y).all()):
                raise PlanError(f"{section.source}: a planned point is out of reach (the inverse failed)")
            s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(part, axis=0).T))])
            moves, T = path_moves({"H": H, "l_Y": l_Y}, s, limits, t)
            legs.append((Leg(kind, part, H, l_Y, t, T), moves))
            t += T
    profiles = {k: MoveSequence(tuple(m[k] for _, m in legs)) for k in ("H", "l_Y")}
    scenario = Scenario(f"plan {section.name}", max(t, options.dt), options.dt,
                        {**profiles, "l_S": ConstantRate(start=fit.l_S), "theta3": ConstantRate(rate=options.omega3)},
                        source=f"plan of {section.source}")
    return Plan(tuple(leg for leg, _ in legs), scenario, region, fit, placed, floor, options, plain, standoff)


def _along(ring: shapely.LinearRing, a, b) -> np.ndarray:
    """Points along ``ring`` from ``a`` to ``b`` (both on it) the shorter way, ``(n, 2)``."""
    L = ring.length
    da, db = ring.project(shapely.Point(a)), ring.project(shapely.Point(b))
    forward = (db - da) % L
    if forward <= L - forward:
        return _arc(ring, da, forward)
    return _arc(ring, db, L - forward)[::-1]


def _arc(ring: shapely.LinearRing, start: float, length: float) -> np.ndarray:
    """Points of ``ring`` from arc length ``start`` on for ``length`` (wrapping round), ``(n, 2)``."""
    L = ring.length
    end = start + length
    if end <= L:
        return np.asarray(substring(ring, start, end).coords)
    return np.concatenate([np.asarray(substring(ring, start, L).coords),
                           np.asarray(substring(ring, 0.0, end - L).coords)[1:]])


def _finish(ring: shapely.LinearRing, pieces) -> np.ndarray | None:
    """The shortest walk along ``ring`` from the path's end that takes in every part of it the path has not
    traced (``(n, 2)`` points), or None when nothing is left.

    With the open samples at distances ``d`` ahead of the start (sorted, along the ring), a walk leaves out
    one stretch between neighbours ``d_k`` and ``d_k+1`` (or before the first, or after the last): it goes
    ahead to ``d_k`` and back round to ``d_k+1``, or the other way first, at ``2 f + b`` or ``f + 2 b`` with
    ``f = d_k`` and ``b = L - d_k+1``.  The least of these is the shortest walk.
    """
    L = ring.length
    n = max(int(np.ceil(L / STEP)), 8)
    s = np.arange(n) * (L / n)
    path = shapely.MultiLineString([shapely.LineString(p) for _, p in pieces if len(p) > 1])
    open_ = shapely.distance(shapely.line_interpolate_point(ring, s), path) > TRACED
    if not open_.any():
        return None
    here = ring.project(shapely.Point(pieces[-1][1][-1]))
    d = np.concatenate([[0.0], np.sort((s[open_] - here) % L), [L]])
    # An open sample stands for the stretch up to its neighbours: the walk goes one sample spacing past the
    # last ones it takes in (not past the start or into the next open sample).
    ds = L / n
    ahead = np.concatenate([[0.0], np.minimum(d[1:-1] + ds, d[2:])])
    behind = L - np.concatenate([np.maximum(d[1:-1] - ds, d[:-2]), [L]])
    costs = np.concatenate([2 * ahead + behind, ahead + 2 * behind])
    k = int(np.argmin(costs))
    f, b = ahead[k % ahead.size], behind[k % ahead.size]
    first_ahead = k < ahead.size
    if first_ahead:                                   # ahead by f, then back round by f + b
        walk = [_arc(ring, here, f), _arc(ring, (here - b) % L, b + f)[::-1]]
    else:                                             # back by b, then ahead round by b + f
        walk = [_arc(ring, (here - b) % L, b)[::-1], _arc(ring, (here - b) % L, b + f)]
    walk = [w for w in walk if len(w) > 1 and np.hypot(*np.diff(w, axis=0).T).sum() > MIN_GAP]
    return np.concatenate([walk[0]] + [w[1:] for w in walk[1:]]) if walk else None


def _split_at_corners(points: np.ndarray) -> list[np.ndarray]:
    """``points`` resampled at most STEP mm apart and cut where the path turns by more than CORNER."""
    line = shapely.segmentize(shapely.LineString(points), STEP)
    p = np.asarray(line.coords)
    keep = np.concatenate([[True], np.hypot(*np.diff(p, axis=0).T) > MIN_GAP])
    last = p[-1]
    p = p[keep]
    p[-1] = last                                      # the path ends where it was asked to
    if len(p) < 2:
        return []
    d = np.diff(p, axis=0)
    heading = np.arctan2(d[:, 1], d[:, 0])
    turn = np.abs(np.angle(np.exp(1j * np.diff(heading))))
    cuts = np.flatnonzero(turn > CORNER) + 1
    bounds = np.concatenate([[0], cuts, [len(p) - 1]])
    return [p[a:b + 1] for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def _plain_duration(fit: Fit, passes: list[np.ndarray], limits) -> float:
    """Seconds the passes take as a plain S-sweep: each a rest-to-rest move of the slew, and between passes a
    rest-to-rest move of the lift (:func:`sync_move`)."""
    ends = np.concatenate(passes)
    H, l_Y = fit.strokes(ends[:, 0], ends[:, 1])
    return float(sum(sync_move({"H": H[i + 1] - H[i], "l_Y": l_Y[i + 1] - l_Y[i]}, limits).T
                     for i in range(len(ends) - 1)))


def _worst_clearance(plan: Plan) -> float:
    """The smallest clearance of the head (mm, >= -tolerance means no over-cut beyond it) over the plan's run
    at every ``dt`` and at every stop."""
    act = actuator_states(plan.scenario, plan.run_times(plan.scenario.time_grid()))
    o3 = face_view(head_centre(plan.fit.machine, act["H"], act["l_Y"], act["l_S"]), plan.heading)
    return float(np.min(plan.fit.clearance(o3[:, 0], o3[:, 1])) + plan.fit.tolerance)


def swept_cut(machine: Machine, plan: Plan, samples: int = CUT_SAMPLES):
    """The face-view area the head sweeps along the plan, from outlines every ``options.sample`` s and at
    every stop (``samples`` points per tip circle)."""
    s = plan.scenario
    count = s.duration / plan.options.sample
    if count > MAX_OUTLINES:
        raise SizeError(f"plan.sample = {plan.options.sample:g} s over {s.duration:.4g} s makes {count:.3g} head "
                        f"outlines; at most {MAX_OUTLINES} (give a larger sample)", key="sample")
    act = actuator_states(s, plan.run_times(np.arange(0.0, s.duration, plan.options.sample)))
    head = machine if plan.options.web is None else web_circles(machine, plan.options.web)
    return swept(head, act["H"], act["l_Y"], act["l_S"], heading=plan.heading, samples=samples)


@dataclass(frozen=True)
class PlanAreas:
    """What a plan cuts of its section, face view (shapely geometries, mm; areas mm^2): ``section`` the
    placed design outline, ``achievable`` what the head can cut of it at the plan's sleeve stroke without
    over-cut, ``cut`` what the planned run sweeps; ``uncut = achievable - cut``,
    ``overcut = cut - section`` beyond the tolerance; ``remainder = section - achievable`` (out of reach
    without over-cut)."""

    section: object
    achievable: object
    cut: object
    tolerance: float
    duration: float
    plain_duration: float

    @property
    def uncut(self):
        return self.achievable.difference(self.cut)

    @property
    def overcut(self):
        return self.cut.difference(self.section.buffer(self.tolerance) if self.tolerance else self.section)

    @property
    def remainder(self):
        return self.section.difference(self.achievable)

    def remainder_parts(self, min_area: float = 100.0) -> list[tuple[str, float, tuple[float, float, float, float]]]:
        """The pieces of the remainder of at least ``min_area`` mm^2, largest first: (where, area mm^2,
        bounds (u0, v0, u1, v1) mm): "corner" for a small piece at a corner of the design outline (a turn of
        more than 20 deg), else the part of the line it lies along ("floor", "roof", "left wall", "right
        wall"), with the corners it reaches into ("floor and both its corners": a band along the floor that the
        head leaves thickest at the two bottom corners, whose centroid lies mid-floor where little is left)."""
        ring = np.asarray(self.section.exterior.coords)[:-1]
        d0, d1 = ring - np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0) - ring
        turn = np.abs(np.angle(np.exp(1j * (np.arctan2(d1[:, 1], d1[:, 0]) - np.arctan2(d0[:, 1], d0[:, 0])))))
        corners = shapely.buffer(shapely.points(ring[turn > np.radians(20)]), 1.0)
        x0, y0, x1, y1 = self.section.bounds
        out = []
        for g in shapely.get_parts(self.remainder):
            if g.area < min_area:
                continue
            b, (cu, cv) = g.bounds, np.asarray(g.centroid.coords)[0]
            small = max(b[2] - b[0], b[3] - b[1]) < (x1 - x0) / 4
            touched = int(shapely.intersects(g, corners).sum()) if len(corners) else 0
            if small and touched:
                where = "corner"
            else:
                where = ("floor" if cv < y0 + (y1 - y0) / 4 else "roof" if cv > y1 - (y1 - y0) / 4 else
                         "right wall" if cu > (x0 + x1) / 2 else "left wall")
                where += {0: "", 1: " and a corner", 2: " and both its corners"}.get(touched, f" and {touched} corners")
            out.append((where, g.area, tuple(float(v) for v in b)))
        return sorted(out, key=lambda x: -x[1])

    def summary(self) -> dict[str, float]:
        """Areas in m^2, the cut fraction of the achievable area, and the times (s)."""
        a = self.achievable.area
        return {"section_m2": self.section.area / 1e6, "achievable_m2": a / 1e6,
                "cut_m2": self.cut.intersection(self.section).area / 1e6, "uncut_m2": self.uncut.area / 1e6,
                "overcut_m2": self.overcut.area / 1e6, "cut_of_achievable": self.cut.intersection(
                    self.achievable).area / a if a else 0.0,
                "cutting_time_s": self.duration, "plain_sweep_time_s": self.plain_duration}


def plan_areas(machine: Machine, plan: Plan) -> PlanAreas:
    """The areas of :class:`PlanAreas` for ``plan``: its swept cut against what its head could cut."""
    reach = Fit(machine, plan.section, plan.l_S, plan.heading, plan.options.overcut_tolerance)
    return PlanAreas(plan.section, achievable(reach), swept_cut(machine, plan), plan.options.overcut_tolerance,
                     plan.duration, plan.plain_duration)
