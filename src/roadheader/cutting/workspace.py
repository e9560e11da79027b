"""Workspace: where the head can be from one standing position, and what it can cut of a design section.

Views (mm): the **face view** projects onto the plane normal to the tunnel axis,
``(u, v) = (z_t, y_t)`` with ``p_t = Ry(heading) p`` (u lateral, + right; v up);
the **side view** onto the tunnel's vertical plane, ``(x_t, y_t)``.

The head's outline at a pose is the convex hull of its pick tips' circles
(each tip sampled over a full turn of theta3), per head: the picks with
``r1_z >= 0`` (the right head) and those with ``r1_z < 0`` (the mirrored left
head) each give one convex outline, and the pose's outline is their union.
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
from ..kinematics.forward import forward
from ..kinematics.loop import theta2_closed_form
from ..model.machine import Machine
from ..model.picks import Picks
from ..model.values import cached

#: Default grid over the strokes: slew, lift, sleeve samples; and head-angle samples per turn.
GRID = (25, 25, 2)
#: Head-angle samples per turn; the sampled circles are widened to circumscribe the true ones.
THETA3_SAMPLES = 48


def require_limits(machine: Machine, what: str) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
    """(H, l_Y, l_S) stroke intervals from ``[limits]``; :class:`InputError` naming what is missing."""
    lim, rho = machine.limits, machine.geometry.pinion_radius
    slew = lim.H if lim.H is not None else (
        (lim.theta1[0] * rho, lim.theta1[1] * rho) if lim.theta1 is not None else None)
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


def _tip_circles(machine: Machine, widen: float = 1.0) -> Machine:
    key = np.round(np.stack([np.hypot(machine.r1[:, 0], machine.r1[:, 1]), machine.r1[:, 2]], axis=-1), 9)
    circles = np.unique(key, axis=0)
    r1 = np.stack([circles[:, 0] * widen, np.zeros(len(circles)), circles[:, 1]], axis=-1)
    return machine.replace(picks=Picks.explicit(tuple(map(str, range(len(r1)))), r1), head=None)


def tip_points(machine: Machine, H, l_Y, l_S, samples: int = THETA3_SAMPLES) -> np.ndarray:
    """Points around each pick circle at each pose: ``(n_poses, samples, n_circles, 3)`` mm, inertial frame.

    The points lie on circles enlarged by 1 / cos(pi / samples), so their polygon circumscribes the true circle.
    """
    widened = cached(machine, f"widened_{samples}", lambda m: _tip_circles(m, 1 / np.cos(np.pi / samples)))
    H, l_Y, l_S = (np.asarray(a, dtype=float).ravel() for a in (H, l_Y, l_S))
    theta3 = np.linspace(0, 2 * np.pi, samples, endpoint=False)
    res = forward(widened, {"H": np.repeat(H, samples), "l_Y": np.repeat(l_Y, samples),
                            "l_S": np.repeat(l_S, samples), "theta3": np.tile(theta3, H.size)})
    return res.picks.position.reshape(H.size, samples, widened.n_picks, 3)


def _hulls(points: np.ndarray) -> np.ndarray:
    """Convex hulls of point sets ``(n, m, 2)``: an array of n shapely geometries."""
    # A line string through the points is built from the coordinate array at once (a multipoint would
    # create a geometry per point); its hull is the points' hull.
    return shapely.convex_hull(shapely.linestrings(np.ascontiguousarray(points)))


def _sides(machine: Machine) -> list[np.ndarray]:
    right = tip_circles(machine).r1[:, 2] >= 0
    return [mask for mask in (right, ~right) if mask.any()]


def side_hull_vertices(machine: Machine, H, l_Y, l_S, view=face_view, heading: float = 0.0) -> list[np.ndarray]:
    """Per head (right, then left if mirrored): the vertices of its convex outline at each pose,
    ``(n_poses, M, 2)`` in ``view`` (padded by repeating the last vertex)."""
    pts = view(tip_points(machine, H, l_Y, l_S), heading)               # (n_poses, K, n_circles, 2)
    return [_vertices(_hulls(pts[:, :, side].reshape(len(pts), -1, 2))) for side in _sides(machine)]


def outlines(machine: Machine, H, l_Y, l_S, view=face_view, heading: float = 0.0) -> np.ndarray:
    """The head outline (a shapely geometry: the union of the heads' convex outlines) at each pose, ``(n_poses,)``."""
    parts = [_hulls(v) for v in side_hull_vertices(machine, H, l_Y, l_S, view, heading)]
    return parts[0] if len(parts) == 1 else shapely.union(parts[0], parts[1])


def swept(machine: Machine, H, l_Y, l_S, view=face_view, heading: float = 0.0):
    """The area the head sweeps moving through the poses in order (hulls of consecutive outlines, per head)."""
    pieces = []
    for v in side_hull_vertices(machine, H, l_Y, l_S, view, heading):
        pieces.append(_hulls(np.concatenate([v[:-1], v[1:]], axis=-2)) if len(v) > 1 else _hulls(v))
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
            pieces.append(_hulls(pair.reshape(-1, *pair.shape[-2:])))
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
    return shapely.union_all(_hulls(cells.reshape(-1, 4, 2)))


def head_centre(machine: Machine, H, l_Y, l_S) -> np.ndarray:
    """O3 (n, 3) mm, inertial frame, at actuator strokes H, l_Y, l_S (mm)."""
    g = machine.geometry
    theta1 = checks.real_array(H, "H") / g.pinion_radius
    return head_points(g, np.zeros(3), theta1=theta1, theta2=theta2_closed_form(g, l_Y),
                       theta3=np.zeros_like(theta1), l_S=checks.real_array(l_S, "l_S"))[0][:, 0]


@dataclass(frozen=True)
class Coverage:
    """A design section against what the head covers, face view (shapely geometries, mm; areas mm^2).

    ``covered = section & cut``, ``uncovered = section - cut``, ``overcut = cut - section``.
    """

    section: object
    cut: object
    floor: float

    @property
    def covered(self):
        return self.section.intersection(self.cut)

    @property
    def uncovered(self):
        return self.section.difference(self.cut)

    @property
    def overcut(self):
        return self.cut.difference(self.section)

    def summary(self) -> dict[str, float]:
        """Areas in m^2 and the covered fraction of the section."""
        a = self.section.area
        return {"section_m2": a / 1e6, "covered_m2": self.covered.area / 1e6, "uncovered_m2": self.uncovered.area / 1e6,
                "overcut_m2": self.overcut.area / 1e6, "covered_fraction": self.covered.area / a}


def section_coverage(machine: Machine, section, cut=None, floor: float | None = None) -> Coverage:
    """The section placed in front of the machine, against ``cut`` (default: the full envelope).

    The floor defaults to the section's, else to the lowest point of the envelope.
    """
    env = envelope(machine, heading=section.heading) if cut is None else cut
    if floor is None:
        floor = section.floor if section.floor is not None else env.bounds[1]
    return Coverage(section.placed(floor), env, floor)


