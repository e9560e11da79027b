"""Workspace: where the head can be from one standing position, and what it can cut of a design section.

Views (mm): the **face view** projects onto the plane normal to the tunnel axis,
``(u, v) = (z_t, y_t)`` with ``p_t = Ry(heading) p`` (u lateral, + right; v up);
the **side view** onto the tunnel's vertical plane, ``(x_t, y_t)``.

The head's outline at a pose is the convex hull of the circles its pick tips
trace over a turn of theta3 (in closed form: :func:`tip_points`), per head: the
picks with ``r1_z >= 0`` (the right head) and those with ``r1_z < 0`` (the
mirrored left head) each give one convex outline, and the pose's outline is
their union.
The envelope over the actuator strokes in ``[limits]`` is the union, over a
grid of poses, of the hulls of each pair of neighbouring poses -- the area
swept between them -- so the grid's spacing leaves no scallops between
samples.  All polygon work is shapely's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from .. import checks
from ..errors import InputError
from ..kinematics.chain import head_points
from ..kinematics.loop import theta2_closed_form
from ..model.machine import Machine
from ..model.picks import Picks
from ..model.values import cached
from .plan_options import PlanOptions
from .section import Section

#: Default grid over the strokes: slew, lift, sleeve samples; and head-angle samples per turn.
GRID = (25, 25, 2)
#: Head-angle samples per turn; the sampled circles are widened to circumscribe the true ones.
THETA3_SAMPLES = 48


def require_limits(machine: Machine, what: str) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
    """(H, l_Y, l_S) stroke intervals from ``[limits]``; :class:`InputError` naming what is missing."""
    lim = machine.limits
    slew = lim.slew_rack(machine.geometry.pinion_radius)
    missing = [k for k, v in (("H (or theta1)", slew), ("l_Y", lim.l_Y), ("l_S", lim.l_S)) if v is None]
    if missing:
        raise InputError(f"{machine.source}: {what} needs the actuator strokes: add [limits] with "
                         f"{', '.join(missing)} = [min, max]")
    return slew, lim.l_Y, lim.l_S


def stroke_grid(machine: Machine, grid: tuple[int, int, int], l_S: float | None = None):
    """(H, l_Y, l_S) mm on a ``grid`` over the strokes in ``[limits]``, each ``grid``-shaped (``l_S`` fixes the
    sleeve instead)."""
    slew, lift, sleeve = require_limits(machine, "the workspace")
    S = np.array([l_S]) if l_S is not None else np.linspace(*sleeve, grid[2])
    return np.meshgrid(np.linspace(*slew, grid[0]), np.linspace(*lift, grid[1]), S, indexing="ij")


def face_view(p: np.ndarray, heading: float = 0.0) -> np.ndarray:
    """(u, v) = (z, y) of points ``p`` (..., 3) in the tunnel frame ``Ry(heading) p``; shape (..., 2)."""
    c, s = np.cos(heading), np.sin(heading)
    return np.stack([-s * p[..., 0] + c * p[..., 2], p[..., 1]], axis=-1)


def side_view(p: np.ndarray, heading: float = 0.0) -> np.ndarray:
    """(x, y) of points ``p`` (..., 3) in the tunnel frame; shape (..., 2)."""
    c, s = np.cos(heading), np.sin(heading)
    return np.stack([c * p[..., 0] + s * p[..., 2], p[..., 1]], axis=-1)


def tip_circles(machine: Machine) -> Machine:
    """The machine with one pick per distinct circle its picks trace (same radius and axial position), at angle 0.

    Picks on different helical lines at one axial position trace one circle, so the outline needs only these.
    """
    return cached(machine, "tip_circles", _tip_circles)


def _tip_circles(machine: Machine) -> Machine:
    key = np.round(np.stack([np.hypot(machine.r1[:, 0], machine.r1[:, 1]), machine.r1[:, 2]], axis=-1), 9)
    circles = np.unique(key, axis=0)
    return _with_circles(machine, circles[:, 0], circles[:, 1])


def _with_circles(machine: Machine, r: np.ndarray, z: np.ndarray) -> Machine:
    """``machine`` with one pick per tip circle, of radius ``r`` ``(n,)`` mm at axial position ``z`` ``(n,)`` mm,
    at angle 0 (no head: the picks are the circles)."""
    r1 = np.stack([r, np.zeros(len(r)), z], axis=-1)
    return machine.replace(picks=Picks.explicit(tuple(map(str, range(len(r1)))), r1), head=None)


def cut_band(radius, web):
    """The height (mm) of the band a tip circle of ``radius`` mm cuts ``web`` mm deep into a face (the chord at that
    depth): ``2 sqrt(2 r w - w^2)`` below the radius, the diameter ``2 r`` beyond it, none at ``w <= 0``.  Arrays
    broadcast."""
    r, w = np.asarray(radius, dtype=float), np.asarray(web, dtype=float)
    d = np.clip(w, 0.0, r)
    return 2 * np.sqrt(d * (2 * r - d))


def web_circles(machine: Machine, web: float | None) -> Machine:
    """The machine whose tip circles (:func:`tip_circles`) stand for what its head cuts ``web`` mm deep, measured
    from its largest tip radius (None: the whole head): each circle of radius r at axial position z cuts
    ``w - (r_max - r)`` deep, so its face view is the band of :func:`cut_band` there; a circle that does not
    reach the rock is left out.  In the face view (along the boom) a tip circle is a segment of its diameter, so the
    machine with radii of half those bands sweeps, in that view, the rock the head takes off at that web."""
    circles = tip_circles(machine)
    if web is None:
        return circles
    return cached(circles, f"web_circles {float(web)!r}", lambda c: _web_circles(c, float(web)))


def _web_circles(circles: Machine, web: float) -> Machine:
    r, z = circles.r1[:, 0], circles.r1[:, 2]
    depth = web - (r.max() - r)
    keep = depth > 0
    if not keep.any():
        raise InputError(f"web = {web:g} mm reaches no pick of the head", key="web")
    return _with_circles(circles, cut_band(r[keep], depth[keep]) / 2, z[keep])


def outline_circles(machine: Machine) -> np.ndarray:
    """The tip circles that can make the head outline: ``(n, 2)`` (r_tip, z) mm (radius and axial position),
    per head the vertices of the upper convex hull of its circles' (z, r_tip) points.

    A circle's support in any view direction is linear in (z, r_tip) with a coefficient of r_tip >= 0
    (:mod:`~roadheader.planning.fit`), so its largest value over the circles is at one of these.
    """
    return cached(machine, "outline_circles", _outline_circles)


def _outline_circles(machine: Machine) -> np.ndarray:
    r1 = tip_circles(machine).r1
    keep = []
    for side in head_sides(r1[:, 2]):
        pts = sorted(zip(r1[side, 2], r1[side, 0]))
        hull: list[tuple[float, float]] = []
        for p in pts:                                   # monotone chain, upper part
            while len(hull) >= 2 and ((hull[-1][0] - hull[-2][0]) * (p[1] - hull[-2][1])
                                      - (hull[-1][1] - hull[-2][1]) * (p[0] - hull[-2][0])) >= 0:
                hull.pop()
            hull.append(p)
        keep += [(r_tip, z) for z, r_tip in hull]
    return np.array(keep)


def tip_points(machine: Machine, H, l_Y, l_S, samples: int = THETA3_SAMPLES) -> np.ndarray:
    """Points around each outline circle (:func:`outline_circles`) at each pose: ``(n_poses, samples,
    n_circles, 3)`` mm, inertial frame.

    A tip at ``r1`` sweeps, over a turn of theta3, the circle ``R1 R2 R3 r1`` about O3 (MODEL.md "Pose"); R2 R3 =
    Rz(theta2 + theta3) only turns it in its own plane, so the circle of radius r_tip is ``O3 + Ry(theta1)
    (r_tip cos phi, r_tip sin phi, z)`` whatever the lift and sleeve.  The points lie on circles enlarged by 1 / cos(pi / samples),
    so their polygon circumscribes the true circle.
    """
    circles = outline_circles(machine)
    H, l_Y, l_S = (np.asarray(a, dtype=float).ravel() for a in (H, l_Y, l_S))
    phi = np.linspace(0, 2 * np.pi, samples, endpoint=False)[:, None]
    r_tip = circles[:, 0] / np.cos(np.pi / samples)
    local = np.stack(np.broadcast_arrays(r_tip * np.cos(phi), r_tip * np.sin(phi), circles[:, 1]), axis=-1)
    # Ry(theta1) local, written out (rows (c, 0, s), (0, 1, 0), (-s, 0, c)): the same sums as the matrix
    # product's, without its products by 0 and 1, in a third of einsum's time
    theta1 = H / machine.geometry.pinion_radius
    c, s = np.cos(theta1)[:, None, None], np.sin(theta1)[:, None, None]
    x, y, z = local[..., 0], local[..., 1], local[..., 2]
    turned = np.stack([c * x + s * z, np.broadcast_to(y, c.shape[:1] + y.shape), c * z - s * x], axis=-1)
    return head_centre(machine, H, l_Y, l_S)[:, None, None, :] + turned


def convex_hulls(points: np.ndarray) -> np.ndarray:
    """Convex hulls of point sets ``(n, m, 2)``: an array of n shapely geometries."""
    # A line string through the points is built from the coordinate array at once (a multipoint would
    # create a geometry per point); its hull is the points' hull.
    return shapely.convex_hull(shapely.linestrings(np.ascontiguousarray(points)))


def head_sides(z: np.ndarray) -> list[np.ndarray]:
    """Masks of the circles of each head from their axial positions ``z``: right (z >= 0), then left."""
    right = z >= 0
    return [mask for mask in (right, ~right) if mask.any()]


def side_hull_vertices(machine: Machine, H, l_Y, l_S, view=face_view, heading: float = 0.0,
                       samples: int = THETA3_SAMPLES) -> list[np.ndarray]:
    """Per head (right, then left if mirrored): the vertices of its convex outline at each pose,
    ``(n_poses, M, 2)`` in ``view`` (padded by repeating the last vertex); ``samples`` points per circle."""
    pts = view(tip_points(machine, H, l_Y, l_S, samples), heading)      # (n_poses, K, n_circles, 2)
    return [_vertices(convex_hulls(pts[:, :, side].reshape(len(pts), -1, 2)))
            for side in head_sides(outline_circles(machine)[:, 1])]


def outlines(machine: Machine, H, l_Y, l_S, view=face_view, heading: float = 0.0,
             samples: int = THETA3_SAMPLES) -> np.ndarray:
    """The head outline (a shapely geometry: the union of the heads' convex outlines) at each pose, ``(n_poses,)``."""
    parts = [convex_hulls(v) for v in side_hull_vertices(machine, H, l_Y, l_S, view, heading, samples)]
    return parts[0] if len(parts) == 1 else shapely.union(parts[0], parts[1])


def swept(machine: Machine, H, l_Y, l_S, view=face_view, heading: float = 0.0, samples: int = THETA3_SAMPLES):
    """The area the head sweeps moving through the poses in order (hulls of consecutive outlines, per head)."""
    pieces = []
    for v in side_hull_vertices(machine, H, l_Y, l_S, view, heading, samples):
        pieces.append(convex_hulls(np.concatenate([v[:-1], v[1:]], axis=-2)) if len(v) > 1 else convex_hulls(v))
    return shapely.union_all(np.concatenate(pieces))


def envelope(machine: Machine, view=face_view, heading: float = 0.0, grid: tuple[int, int, int] = GRID,
             l_S: float | None = None):
    """The area the head sweeps over the strokes in ``[limits]`` (a shapely geometry, mm^2 in ``view``).

    ``grid``: samples of (H, l_Y, l_S) over their limits; ``l_S`` fixes the sleeve instead.
    """
    HH, YY, SS = stroke_grid(machine, grid, l_S)
    pieces = []
    for pose in side_hull_vertices(machine, HH, YY, SS, view, heading):
        pose = pose.reshape(*HH.shape, *pose.shape[1:])
        for axis in (0, 1):                                          # hulls of neighbours along slew, lift
            a = np.take(pose, range(pose.shape[axis] - 1), axis=axis)
            b = np.take(pose, range(1, pose.shape[axis]), axis=axis)
            pair = np.concatenate([a, b], axis=-2)
            pieces.append(convex_hulls(pair.reshape(-1, *pair.shape[-2:])))
    return shapely.union_all(np.concatenate(pieces))


def _vertices(hulls: np.ndarray) -> np.ndarray:
    """The vertices of n polygons as ``(n, M, 2)``, short ones padded by repeating their last vertex."""
    coords, index = shapely.get_coordinates(hulls, return_index=True)
    counts = np.bincount(index, minlength=len(hulls))
    M = counts.max()
    pos = np.arange(len(index)) - np.repeat(np.cumsum(counts) - counts, counts)
    out = np.repeat(coords[np.cumsum(counts) - 1][:, None, :], M, axis=1)
    out[index, pos] = coords
    return out


def head_centre_reach(machine: Machine, view=face_view, heading: float = 0.0, grid: tuple[int, int, int] = GRID,
                      l_S: float | None = None):
    """Where O3 can be over the strokes (a shapely geometry in ``view``), from the same grid as :func:`envelope`."""
    HH, YY, SS = stroke_grid(machine, grid, l_S)
    o3 = view(head_centre(machine, HH.ravel(), YY.ravel(), SS.ravel()), heading).reshape(*HH.shape, 2)
    cells = np.stack([o3[:-1, :-1], o3[1:, :-1], o3[1:, 1:], o3[:-1, 1:]], axis=-2)   # quads of the grid
    return shapely.union_all(convex_hulls(cells.reshape(-1, 4, 2)))


def head_centre(machine: Machine, H, l_Y, l_S) -> np.ndarray:
    """O3 (n, 3) mm, inertial frame, at actuator strokes H, l_Y, l_S (mm)."""
    g = machine.geometry
    theta1 = checks.real_array(H, "H") / g.pinion_radius
    return head_points(g, np.zeros(3), theta1=theta1, theta2=theta2_closed_form(g, l_Y),
                       theta3=np.zeros_like(theta1), l_S=checks.real_array(l_S, "l_S"))[0][:, 0]


def plan_sleeve(machine: Machine, options: PlanOptions, source: str = "(in memory)") -> float:
    """The sleeve stroke the plan holds (mm): ``options.l_S``, else the full extension ``limits.l_S[1]``, where
    the boom reaches furthest (on transverse-72 the achievable area is then 0.06-0.09 % larger than at the
    middle stroke, and as large as with the sleeve free: see ``roadheader coverage``)."""
    sleeve = require_limits(machine, "planning")[2]
    l_S = options.l_S if options.l_S is not None else sleeve[1]
    if not sleeve[0] <= l_S <= sleeve[1]:
        raise InputError(f"{source}: plan.l_S = {l_S:g} mm is outside limits.l_S = [{sleeve[0]:g}, {sleeve[1]:g}]")
    return l_S


def section_floor(machine: Machine, section: Section) -> float:
    """Where the section's floor is (y, mm): its ``floor``, else the lowest point the head reaches with the
    sleeve where its plan holds it -- the machine stands on the floor it cuts.  ``coverage`` and ``plan`` both
    place the section so."""
    if section.floor is not None:
        return section.floor
    l_S = plan_sleeve(machine, section.options, section.source)
    return envelope(machine, heading=section.heading, l_S=l_S).bounds[1]


def section_coverage(machine: Machine, section) -> Coverage:
    """The section placed as :func:`section_floor` places it, against the head's envelope (no achievable area:
    :mod:`~roadheader.runs.coverage` adds it)."""
    floor = section_floor(machine, section)
    return Coverage(section.placed(floor), envelope(machine, heading=section.heading), floor)


@dataclass(frozen=True)
class Coverage:
    """A design section against the head's reach, face view (shapely geometries, mm; areas mm^2).

    ``section`` the placed design outline, ``cut`` what the head reaches over its strokes (the envelope),
    ``achievable`` what it can cut without over-cut (:func:`~roadheader.planning.fit.achievable`) at the
    plan's sleeve stroke, ``achievable_free`` with the sleeve free;
    ``covered = section & cut``, ``uncovered = section - cut``, ``beyond = cut - section``: reach beyond the
    line, which a plan never cuts (an over-cut is what a plan's run cuts beyond it).
    """

    section: object
    cut: object
    floor: float
    achievable: object = None
    achievable_free: object = None

    @property
    def covered(self):
        return self.section.intersection(self.cut)

    @property
    def uncovered(self):
        return self.section.difference(self.cut)

    @property
    def beyond(self):
        return self.cut.difference(self.section)

    def summary(self) -> dict[str, float]:
        """Areas in m^2 and the reached fraction of the section."""
        a = self.section.area
        area = lambda g: g.area / 1e6 if g is not None else float("nan")  # noqa: E731
        return {"section_m2": a / 1e6, "achievable_m2": area(self.achievable),
               "achievable_free_sleeve_m2": area(self.achievable_free), "reached_m2": self.covered.area / 1e6,
               "unreached_m2": self.uncovered.area / 1e6,
               "beyond_m2": self.beyond.area / 1e6, "reached_fraction": self.covered.area / a}
