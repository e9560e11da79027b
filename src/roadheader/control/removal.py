"""The removal rate along a path: how much rock the head's envelope sweeps out per second of path time, from the
path (the plan) and the face alone -- what the controller of a real machine knows before it cuts (its plan, the
face from its guidance scan), not the rock's cut as the plant models it.

The head's envelope (MODEL.md "Pose"; :func:`~roadheader.planning.workspace.tip_points`): per head (right: tips at
``z >= 0``, left: ``z < 0``) the solid of revolution about the head's axis through its outline circles
(:func:`~roadheader.planning.workspace.outline_circles`, the upper convex hull of its tips' ``(z, r_tip)``), its
radius ``rho(a)`` linear between them: the points ``O3 + Ry(theta1) (u, v, a)`` with ``u^2 + v^2 <= rho(a)^2``.
Swept along ``path`` against a dexel grid of the face (cells of ``cell`` mm in the face plane, inertial z lateral,
y up; rock at ``x >= x_s``, ``x_s = face_x`` before the path), each sample's envelope raises the cells it reaches
and the volume it raises them by is what it removes.  The envelope's front along x through a cell row at height
``v`` is its boundary ``u = +sqrt(rho(a)^2 - v^2)`` (the solid is convex per head), sampled at stations ``a``
0.7 cell apart (and across the end discs), binned to the cells' columns (largest x per cell).

The removal rate ``q`` (mm^3 per s of path time) is then the cut's load per unit speed factor: at the speed factor
``s`` the head removes ``s q`` mm^3/s and the head's cutting power is ``SE s q`` (``SE`` the rock's specific
energy, which the governor estimates from what it measures).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import checks
from ..model.machine import Machine
from ..planning.workspace import head_centre, head_sides, outline_circles

#: The face grid's cell, mm: a cell takes the envelope's largest front over its width, so the removal is over by
#: O(cell) (a standing cap 60 mm deep: 5.4 % at 20 mm, 1.0 % at 5 mm; tests/test_control.py); on the test traverse
#: (a 60 mm sump and a 300 mm slew) 20 mm cells remove 0.7 % more than 5 mm ones.  The forecast takes ratios of
#: removal rates, so a bias common to them cancels.
CELL = 20.0
#: The path's samples, s of path time: at the plan's 37.5 mm/s slew 3.75 mm, well under a cell.
STEP = 0.1
#: Points across each end disc of a head (its front part, u from 0 to rho): a tilted head's end disc is the front
#: over a band of ``rho sin(theta1)`` mm of z (120 mm at 0.2 rad).
CAP_POINTS = 16


def head_profiles(machine: Machine, cell: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per head its stations ``a`` (mm along the head's axis, 0.7 ``cell`` apart at most, from its first
    circle to its last) and their radii ``rho(a)`` (mm, linear between the outline circles)."""
    circles = outline_circles(machine)
    out = []
    for side in head_sides(circles[:, 1]):
        z, r = circles[side, 1], circles[side, 0]
        order = np.argsort(z)
        z, r = z[order], r[order]
        a = np.linspace(z[0], z[-1], max(int(np.ceil((z[-1] - z[0]) / (0.7 * cell))), 1) + 1)
        out.append((a, np.interp(a, z, r)))
    return out


@dataclass(frozen=True)
class RemovalProfile:
    """The removal rate along a path: ``tau`` ``(m + 1,)`` s its samples, ``volume`` ``(m + 1,)`` mm^3 removed by each
    and those before it (the first: what the envelope at the path's start holds beyond the face), ``rate`` ``(m,)``
    mm^3/s (of path time) over each interval; ``breaks`` the path times where one kind of feed ends and another
    begins (the sump's end), which :meth:`peak` does not look across."""

    tau: np.ndarray
    volume: np.ndarray
    rate: np.ndarray
    breaks: tuple[float, ...] = ()

    def _index(self, tau: float) -> int:
        return int(np.clip(np.searchsorted(self.tau, tau, side="right") - 1, 0, self.rate.size - 1))

    def at(self, tau: float) -> float:
        """The removal rate (mm^3 per s of path time) at path time ``tau``."""
        return float(self.rate[self._index(tau)])

    def peak(self, tau0: float, tau1: float) -> float:
        """The largest removal rate over the path times ``[tau0, tau1]``, ``tau1`` held before the next break."""
        tau1 = min([tau1] + [b for b in self.breaks if b > tau0])
        i = self._index(tau0)
        j = max(int(np.searchsorted(self.tau, tau1, side="left")) - 1, i)     # the interval that ends at tau1 too
        return float(self.rate[i:j + 1].max())


def removal_profile(machine: Machine, tau: np.ndarray, ref: np.ndarray, face_x: float, breaks: tuple = (),
                    cell: float = CELL, step: float = STEP) -> RemovalProfile:
    """The :class:`RemovalProfile` (module docstring) of the head following the strokes ``ref`` ``(n, 3)`` (H, l_Y,
    l_S mm; piecewise linear between the path times ``tau`` ``(n,)`` s) into a planar face at ``x = face_x`` mm
    (inertial frame), with the feed's ``breaks`` (path times), resampled every ``step`` s of path time and at every
    ``tau`` (but those within ``step / 1000`` of the sample before)."""
    cell = checks.real(cell, "cell", unit="mm", lo=0.1, hi=1000.0)
    step = checks.real(step, "step", unit="s", lo=1e-4, hi=100.0)
    tau = np.asarray(tau, dtype=float)
    fine = np.union1d(tau, np.arange(tau[0], tau[-1], step))
    fine = fine[np.concatenate(([True], np.diff(fine) > 1e-3 * step))]   # a path's joints (a sample 1e-9 s on)
    strokes = np.stack([np.interp(fine, tau, ref[:, k]) for k in range(3)], axis=1)
    o3 = head_centre(machine, strokes[:, 0], strokes[:, 1], strokes[:, 2])
    theta1 = strokes[:, 0] / machine.geometry.pinion_radius
    heads = head_profiles(machine, cell)
    rho_max = max(float(r.max()) for _, r in heads)
    reach = max(float(np.abs(a).max()) for a, _ in heads) + rho_max
    # the front's points across a row: every station's boundary u = w, and each end disc's front u = f w (f from 0
    # to 1) at the head's first and last stations: column `col` of the stations' w, times `fac`, at `a`
    f = np.linspace(0.0, 1.0, CAP_POINTS)
    rho = np.concatenate([r for _, r in heads])
    first = np.cumsum([0] + [r.size for _, r in heads])
    col = np.concatenate([np.concatenate([np.arange(i, j), np.full(f.size, i), np.full(f.size, j - 1)])
                          for i, j in zip(first[:-1], first[1:])])
    fac = np.concatenate([np.concatenate([np.ones(j - i), f, f]) for i, j in zip(first[:-1], first[1:])])
    a = np.concatenate([a for a, _ in heads])[col]
    # the grid: every cell any sample's envelope can reach, on the lattice of whole cells
    z0 = np.floor((o3[:, 2].min() - reach) / cell) * cell
    y0 = np.floor((o3[:, 1].min() - rho_max) / cell) * cell
    nz = int(np.ceil((o3[:, 2].max() + reach - z0) / cell)) + 1
    ny = int(np.ceil((o3[:, 1].max() + rho_max - y0) / cell)) + 1
    xs = np.full(ny * nz, float(face_x))
    front = np.full(ny * nz, -np.inf)
    volume = np.zeros(fine.size)
    for i in range(fine.size):
        (x3, y3, z3), c, s = o3[i], np.cos(theta1[i]), np.sin(theta1[i])
        rows = np.arange(max(int(np.ceil((y3 - rho_max - y0) / cell)), 0),
                         min(int(np.floor((y3 + rho_max - y0) / cell)), ny - 1) + 1)
        v = y0 + cell * rows - y3                                      # the rows' heights about O3
        w2 = rho ** 2 - v[:, None] ** 2                                # (rows, stations)
        u = np.sqrt(np.maximum(w2, 0.0))[:, col] * fac
        xp = np.where(w2[:, col] > 0, x3 + c * u + s * a, -np.inf)
        k = rows[:, None] * nz + np.clip(np.rint((z3 - z0 - s * u + c * a) / cell), 0, nz - 1).astype(np.int64)
        lo, hi = int(rows[0]) * nz, (int(rows[-1]) + 1) * nz
        front[lo:hi] = -np.inf
        np.maximum.at(front, k.ravel(), xp.ravel())
        gain = front[lo:hi] - xs[lo:hi]
        volume[i] = float(gain[gain > 0].sum()) * cell * cell
        np.maximum(xs[lo:hi], front[lo:hi], out=xs[lo:hi])
    volume = np.cumsum(volume)
    return RemovalProfile(fine, volume, np.diff(volume) / np.diff(fine), tuple(float(b) for b in breaks))
