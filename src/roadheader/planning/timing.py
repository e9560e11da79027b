"""Time laws for planned paths: the fastest motion along a path that keeps every actuator within its rate and
acceleration limits, rest to rest.

A path is a sequence of actuator strokes ``q(s)`` (mm) through samples at path parameter ``s`` (the face-view arc
length of O3, scaled to [0, 1]), joined by a cubic spline.  Time-optimal path parameterization by
reachability analysis (TOPP-RA, Pham & Pham 2018, the ``toppra`` package) finds the largest path rate
``s_dot(s)`` with ``|q'(s) s_dot| <= rate`` and ``|q''(s) s_dot^2 + q'(s) s_ddot| <= accel`` per actuator, on
a grid of s with ``s_ddot`` constant between grid points.  The actuators thus pass through the path's samples
without stopping; they stop only at the ends of a path (where the planner splits one at a sharp corner).
"""

from __future__ import annotations

import logging

import numpy as np
from scipy.interpolate import CubicSpline

from ..errors import InputError
from ..motion.profiles import PathMove

#: The limits handed to TOPP-RA are these fractions of the true ones: it meets them on its grid; between grid
#: points a rate or acceleration may pass them (0.3 % measured on an arch's roof), and the law is then slowed
#: until a fine sampling of it keeps within the true limits.
LIMIT_MARGIN = 0.999
#: Samples per grid interval at which the law is checked against the true limits.
CHECKS_PER_KNOT = 16
#: The checked law keeps this fraction below the limits.
SLACK = 1e-3
#: The fewest grid points (rest to rest needs an accelerating and a decelerating interval at least).
MIN_GRID = 8
#: The most grid points of one path's parameterization.
MAX_GRID = 4000


def path_moves(q: dict[str, np.ndarray], s: np.ndarray, limits: dict[str, tuple[float, float]],
               t_start: float = 0.0) -> tuple[dict[str, PathMove], float]:
    """One :class:`~roadheader.motion.profiles.PathMove` per actuator of ``q`` (name -> ``(n,)`` strokes at the
    increasing path samples ``s``, any unit: it is scaled to [0, 1]), starting at ``t_start`` (s), and the
    move's duration (s).
    ``limits`` maps each name to its (rate mm/s, accel mm/s^2)."""
    import toppra
    import toppra.algorithm
    import toppra.constraint

    logging.getLogger("toppra").setLevel(logging.WARNING)
    names = list(q)
    Q = np.stack([np.asarray(q[k], dtype=float) for k in names], axis=-1)
    s = np.asarray(s, dtype=float)
    s = (s - s[0]) / (s[-1] - s[0])             # TOPP-RA is well conditioned on a path parameter in [0, 1]
    path = toppra.SplineInterpolator(s, Q)
    rate = LIMIT_MARGIN * np.array([limits[k][0] for k in names])
    accel = LIMIT_MARGIN * np.array([limits[k][1] for k in names])
    grid = s if MIN_GRID <= s.size <= MAX_GRID else np.linspace(0.0, 1.0, min(max(s.size, MIN_GRID), MAX_GRID))
    problem = toppra.algorithm.TOPPRA(
        [toppra.constraint.JointVelocityConstraint(np.stack([-rate, rate], axis=-1)),
         toppra.constraint.JointAccelerationConstraint(np.stack([-accel, accel], axis=-1))],
        path, gridpoints=grid)
    _, s_dot, _, _ = problem.compute_parameterization(0.0, 0.0, return_data=True)
    if s_dot is None or not np.all(np.isfinite(s_dot)):
        raise InputError("no motion within the actuator limits follows the planned path (TOPP-RA found none)")
    s_dot = np.maximum(s_dot, 0.0)
    mean = (s_dot[1:] + s_dot[:-1]) / 2
    t = np.concatenate([[0.0], np.cumsum(np.diff(grid) / mean)])
    spline: CubicSpline = path.cspl
    # TOPP-RA meets the limits on its grid; between grid points the path's curvature can take a rate or an
    # acceleration a little past them.  Slowing the whole law by k divides rates by k and accelerations by
    # k^2, so the worst ratio over a fine sampling says how much slower it must be.
    dense = np.linspace(0.0, t[-1], CHECKS_PER_KNOT * t.size)
    worst = 0.0
    for i, k in enumerate(names):
        _, v, a = PathMove(t, grid, s_dot, spline.x, spline.c[:, :, i]).evaluate(dense)
        worst = max(worst, np.abs(v).max() / limits[k][0], np.sqrt(np.abs(a).max() / limits[k][1]))
    if worst > 1.0 - SLACK:                     # SLACK covers the peaks between the check's samples
        k = worst / (1.0 - SLACK)
        t, s_dot = t * k, s_dot / k
    moves = {k: PathMove(t, grid, s_dot, spline.x, spline.c[:, :, i], t_start) for i, k in enumerate(names)}
    return moves, float(t[-1])
