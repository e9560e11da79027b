"""Inverse kinematics: actuator strokes, rates and accelerations that put a point of the head at a target.

The point is the cutting-head centre O3, or a named pick held at a fixed head
angle theta3; either way it sits at ``c = r2 + R3 r1`` from O7 in the boom frame
(``c = r2`` for O3).  Targets are in the inertial frame (mm, mm/s, mm/s^2);
shapes ``(n_targets, 3)``.

Position, in closed form (no iteration).  With ``w = R1^T p`` the point in the
turntable frame, and ``L = l_J + l_S``:

1. slew: the boom's plane must contain the point, ``w_z = c_z``, i.e.
   ``r_xz sin(theta1 + delta) = c_z`` with ``r_xz = hypot(p_x, p_z)`` (the
   target's distance from the slew axis), ``delta = atan2(p_z, p_x)``.  Two roots;
   the one with the head ahead of the slew axis (``w_x > 0``),
   ``theta1 = asin(c_z / r_xz) - delta``, is taken;
   the other points the boom backwards.
2. sleeve: in the boom plane ``a = (w_x - l_Z, w_y) = R2 (L + c_x, c_y)``, so
   ``(L + c_x)^2 + c_y^2 = |a|^2``; the root ``L = -c_x + sqrt(|a|^2 - c_y^2)``
   (the other puts O7 behind the boom pivot) gives ``l_S = L - l_J``.
3. boom: ``theta2 = atan2(a_y, a_x) - atan2(c_y, L + c_x)``.
4. lift cylinder: ``l_Y = |d + R2 r3|`` (MODEL.md loop).  theta2 must lie on
   the machine's assembly branch; a target that needs the other mode is
   unreachable.

Rates, through the actuator Jacobian ``J = [dp/dH, dp/dl_Y, dp/dl_S]``: its
joint-space columns ``Jj = dp / d(theta1, theta2, l_S)`` are the point's
velocity from the chain (:func:`~roadheader.kinematics.chain.head_points`) at
unit joint rates, scaled by ``d theta1 / dH = 1 / rho`` (rho the slew pinion radius) and
``d theta2 / d l_Y = l_Y / b1``: ``(H_dot, l_Y_dot, l_S_dot) = J^-1 v``.
Accelerations: ``q_ddot = Jj^-1 (a - Jj_dot q_dot)`` in joint space, the
velocity-product terms being the chain's acceleration at zero joint
accelerations, then ``H_ddot = rho alpha1`` and
``l_Y_ddot = (alpha2 b1 + b2 omega2^2 - l_Y_dot^2) / l_Y``.  ``cond`` is the
2-norm condition number of J (dimensionless: every column is mm per mm of
stroke), given for every reachable target; it grows without bound at the loop's
singular ends, and a target whose J is singular is an error of its row.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import checks
from ..errors import InputError, RowError, SingularPoseError, flag_rows, fmt, settle
from ..model.bounds import MAX_ANGLE, MAX_LENGTH, MAX_LINEAR_ACCEL, MAX_LINEAR_RATE
from ..model.machine import Machine
from ..model.rotations import Rz, apply, wrap_angle
from ..model.values import frozen
from .chain import head_points
from .forward import ERRORS
from .loop import cylinder_length, loop_derivatives, theta2_closed_form

#: The IK's theta2 must match the machine's branch root to this (rad), else the other assembly mode is needed.
BRANCH_TOLERANCE = 1e-9
#: Jacobians with a condition number above this are flagged as near-singular.
COND_WARN = 1e6


class UnreachableTargetError(RowError):
    """A target the machine cannot reach: ``actuator`` names what limits it, ``nearest`` (3,) mm is the
    point reached with every actuator clamped to its limits (or None when no such point exists)."""


@dataclass(frozen=True)
class Point:
    """The head point that is driven to the targets: ``r1`` (3,) mm in the head frame at head angle ``theta3``
    (rad); ``r1 = 0`` is O3.  ``name`` for messages."""

    r1: np.ndarray
    theta3: float = 0.0
    name: str = "O3"

    def __post_init__(self):
        if not isinstance(self.name, str):
            raise InputError(f"point.name must be a string, got {type(self.name).__name__}", key="point")
        r1 = checks.vector(self.r1, "point.r1")
        if not (np.abs(r1) <= MAX_LENGTH).all():
            raise InputError(f"point.r1 = {fmt(r1)} mm: give finite components within {MAX_LENGTH:g} mm "
                             "(head frame)", key="point")
        object.__setattr__(self, "r1", frozen(r1))
        object.__setattr__(self, "theta3", checks.real(self.theta3, "point.theta3", unit="rad", lo=-MAX_ANGLE, hi=MAX_ANGLE))

    def offset(self, machine: Machine) -> np.ndarray:
        """``c = r2 + R3 r1``: the point from O7 in the boom frame, mm."""
        return machine.geometry.r2 + apply(Rz(self.theta3), self.r1)


def head_centre() -> Point:
    return Point(np.zeros(3))


def _point(point) -> Point:
    """``point``, or O3 for None; :class:`InputError` for anything but a :class:`Point`."""
    if point is None:
        return head_centre()
    if not isinstance(point, Point):
        raise InputError(f"point must be a Point (head_centre(), pick_point(machine, name) or Point(r1, theta3)), "
                         f"got {type(point).__name__}", key="point")
    return point


def pick_point(machine: Machine, name: str, theta3: float = 0.0) -> Point:
    """The named pick at head angle ``theta3``; :class:`InputError` naming the valid picks if unknown."""
    theta3 = checks.real(theta3, "theta3", unit="rad", lo=-MAX_ANGLE, hi=MAX_ANGLE)
    if name not in machine.pick_names:
        shown = ", ".join(machine.pick_names[:10]) + (" ..." if machine.n_picks > 10 else "")
        raise InputError(f"no pick named {name!r}; the machine's picks are {shown}")
    return Point(machine.r1[machine.pick_names.index(name)], theta3, name)


@dataclass(frozen=True)
class IKResult:
    """Actuator values for n targets, each ``(n_states,)``: ``theta1`` (rad), ``H``, ``l_Y``, ``l_S`` (mm),
    ``theta2`` (rad), their rates and accelerations (zero when no target velocity / acceleration was given),
    and ``cond``, the actuator Jacobian's condition number (NaN only on bad rows)."""

    theta1: np.ndarray
    theta2: np.ndarray
    H: np.ndarray
    l_Y: np.ndarray
    l_S: np.ndarray
    H_dot: np.ndarray
    l_Y_dot: np.ndarray
    l_S_dot: np.ndarray
    H_ddot: np.ndarray
    l_Y_ddot: np.ndarray
    l_S_ddot: np.ndarray
    cond: np.ndarray
    theta3: float
    bad: np.ndarray
    issues: tuple = ()

    def states(self) -> dict[str, np.ndarray]:
        """The actuator states by the names :func:`~roadheader.forward` takes."""
        n = self.H.shape
        return {"H": self.H, "H_dot": self.H_dot, "H_ddot": self.H_ddot, "l_Y": self.l_Y, "l_Y_dot": self.l_Y_dot,
                "l_Y_ddot": self.l_Y_ddot, "l_S": self.l_S, "l_S_dot": self.l_S_dot, "l_S_ddot": self.l_S_ddot,
                "theta3": np.full(n, self.theta3)}


def _joints(machine: Machine, p: np.ndarray, c: np.ndarray):
    """theta1, theta2, l_S (closed form, steps 1-3) and a mask of targets the geometry cannot reach."""
    g = machine.geometry
    px, py, pz = p[:, 0], p[:, 1], p[:, 2]
    r_xz = np.hypot(px, pz)                       # the target's distance from the slew axis
    with np.errstate(invalid="ignore", divide="ignore"):
        slew_ok = r_xz >= abs(c[2])
        beta = np.arcsin(np.clip(c[2] / r_xz, -1, 1))
        theta1 = wrap_angle(beta - np.arctan2(pz, px))
        w_x = np.sqrt(np.maximum(r_xz**2 - c[2] ** 2, 0.0))
        a_x, a_y = w_x - g.l_Z, py
        a2 = a_x**2 + a_y**2
        sleeve_ok = a2 >= c[1] ** 2
        L = -c[0] + np.sqrt(np.maximum(a2 - c[1] ** 2, 0.0))
        theta2 = wrap_angle(np.arctan2(a_y, a_x) - np.arctan2(c[1], L + c[0]))
    return theta1, theta2, L - g.l_J, ~(slew_ok & sleeve_ok)


#: A Jacobian whose condition number exceeds this is singular: its solve would be noise.
COND_SINGULAR = 1e14


def _targets(x, name: str, n: int | None, bound: float) -> np.ndarray | None:
    if x is None and n is not None:
        return None  # optional velocities / accelerations
    a = checks.real_array(x, name, ndim=(1, 2))
    a = a[None, :] if a.ndim == 1 else a
    if a.shape[1] != 3 or (n is not None and a.shape[0] != n):
        raise InputError(f"{name} have shape {a.shape}; give ({n if n is not None else 'n_targets'}, 3) in the "
                         "inertial frame", key=name)
    if a.shape[0] == 0:
        raise InputError(f"{name} are empty; give at least one target", key=name)
    return np.where(np.abs(a) <= bound, a, np.nan) if np.isfinite(bound) else a


def inverse(machine: Machine, targets, velocities=None, accelerations=None, *, point: Point | None = None,
            errors: str = "raise") -> IKResult:
    """Actuator strokes, rates and accelerations that put ``point`` (default O3) at ``targets``.

    ``targets`` ``(n, 3)`` mm, inertial frame; ``velocities`` / ``accelerations`` ``(n, 3)`` mm/s, mm/s^2
    (optional; absent means at rest).  An unreachable target, a NaN, infinite or out-of-bounds value in its
    row, or a singular Jacobian raises :class:`UnreachableTargetError` / :class:`SingularPoseError` (with
    ``errors="nan"`` its row is NaN in every column and recorded in ``bad`` / ``issues``).
    """
    if not isinstance(machine, Machine):
        raise InputError(f"machine must be a Machine, got {type(machine).__name__}", key="machine")
    checks.choice(errors, "errors", ERRORS)
    point = _point(point)
    g, lim = machine.geometry, machine.limits
    given = _targets(targets, "targets", None, np.inf)
    p = np.where(np.abs(given) <= MAX_LENGTH, given, np.nan)
    n = len(p)
    v = _targets(velocities, "velocities", n, MAX_LINEAR_RATE)
    a = _targets(accelerations, "accelerations", n, MAX_LINEAR_ACCEL)
    c = point.offset(machine)
    theta1, theta2, l_S, geometric = _joints(machine, p, c)
    l_Y = cylinder_length(g, theta2)
    issues: list = []
    finite = np.isfinite(p).all(axis=1)
    flag_rows(~finite, lambda i: UnreachableTargetError(
        f"target {fmt(given[i])} mm has a NaN, infinite or out-of-bounds coordinate (|x| <= {MAX_LENGTH:g} mm)",
        index=i, actuator=None, nearest=None), issues)
    for name, arr, bound, unit in (("velocity", v, MAX_LINEAR_RATE, "mm/s"),
                                   ("acceleration", a, MAX_LINEAR_ACCEL, "mm/s^2")):
        if arr is not None:
            flag_rows(~np.isfinite(arr).all(axis=1), lambda i, name=name, bound=bound, unit=unit: UnreachableTargetError(
                f"target {name} has an empty, NaN, infinite or out-of-bounds component (|x| <= {bound:g} {unit})",
                index=i, actuator=None, nearest=None), issues)
    flag_rows(geometric & finite, lambda i: UnreachableTargetError(
        f"target {fmt(p[i])} mm is out of the boom's reach: no slew and sleeve stroke put {point.name} there",
        index=i, actuator="l_S", nearest=None), issues)
    on_branch = _on_branch(g, l_Y, theta2)
    flag_rows(~on_branch & ~geometric & np.isfinite(l_Y), lambda i: UnreachableTargetError(
        f"target {fmt(p[i])} mm needs theta2 = {theta2[i]:.6g} rad, on the other assembly mode of the lift "
        f"cylinder (the machine's branch is set by theta2_guess = {g.theta2_guess:g} rad)",
        index=i, actuator="l_Y", nearest=None), issues)
    H = theta1 * g.pinion_radius
    strokes = {"H": H, "theta1": theta1, "l_Y": l_Y, "l_S": l_S}
    for key, unit in (("l_Y", "mm"), ("l_S", "mm"), ("H", "mm"), ("theta1", "rad")):
        interval = getattr(lim, key)
        if interval is None:
            continue
        x = strokes[key]
        outside = (x < interval[0]) | (x > interval[1])
        flag_rows(outside, lambda i, key=key, x=x, interval=interval, unit=unit: _limit_error(
            machine, point, i, p[i], key, x[i], interval, unit, theta1[i], theta2[i], l_S[i]), issues)
    Jj, Ja, cond = _jacobian(machine, point, theta1, theta2, l_S, l_Y)
    flag_rows(np.isfinite(l_Y) & ~(cond <= COND_SINGULAR), lambda i: SingularPoseError(
        f"target {fmt(p[i])} mm is at a singular pose: the actuator Jacobian's condition number is "
        f"{cond[i]:.3g} (> {COND_SINGULAR:g}), so its rates are undetermined", index=i, ratio=0.0), issues)
    bad = settle(issues, errors, n)
    theta1, theta2, l_S, l_Y, H, cond = (np.where(bad, np.nan, x) for x in (theta1, theta2, l_S, l_Y, H, cond))
    rates = _rates(machine, point, theta1, theta2, l_S, l_Y, Jj, ~bad, v, a)
    return IKResult(theta1, theta2, H, l_Y, l_S, *rates, cond, theta3=point.theta3, bad=bad, issues=tuple(issues))


def _on_branch(g, l_Y, theta2) -> np.ndarray:
    """Which boom angles ``theta2`` (rad) are the machine's branch root for their ``l_Y`` (mm)."""
    return np.abs(wrap_angle(theta2_closed_form(g, l_Y, issues=[]) - theta2)) <= BRANCH_TOLERANCE


def _point_motion(machine: Machine, point: Point, theta1, theta2, l_S, w1, w2, lsd):
    """The point's velocity and velocity-product acceleration ``(n, 3)`` at joint rates (zero accelerations)."""
    _, vel, acc = head_points(machine.geometry, point.r1, theta1=theta1, theta2=theta2, l_S=l_S,
                              theta3=np.full(len(theta1), point.theta3), omega1=w1, omega2=w2, l_S_dot=lsd)
    return vel[:, 0], acc[:, 0]


def _jacobian(machine: Machine, point: Point, theta1, theta2, l_S, l_Y):
    """``Jj`` (n, 3, 3) = dp / d(theta1, theta2, l_S), ``Ja`` = dp / d(H, l_Y, l_S) and cond(Ja) (inf when
    singular, NaN where a joint is NaN)."""
    g = machine.geometry
    n = len(theta1)
    zero, one = np.zeros(n), np.ones(n)
    Jj = np.stack([_point_motion(machine, point, theta1, theta2, l_S, *w)[0]
                   for w in ((one, zero, zero), (zero, one, zero), (zero, zero, one))], axis=-1)
    b1 = loop_derivatives(g, theta2)[2]
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.stack([one / g.pinion_radius, l_Y / b1, one], axis=-1)  # joint rate per unit actuator rate
    Ja = Jj * scale[:, None, :]
    cond = np.full(n, np.nan)
    finite = np.isfinite(Ja).all(axis=(1, 2))
    cond[np.isfinite(Jj).all(axis=(1, 2)) & ~finite] = np.inf
    with np.errstate(divide="ignore", invalid="ignore"):
        cond[finite] = np.linalg.cond(Ja[finite])
    return Jj, Ja, cond


def _rates(machine: Machine, point: Point, theta1, theta2, l_S, l_Y, Jj, good, v, a):
    """Actuator rates and accelerations at the good rows (NaN elsewhere); v, a None: at rest."""
    g = machine.geometry
    n = len(theta1)
    v = np.zeros((n, 3)) if v is None else v
    a = np.zeros((n, 3)) if a is None else a
    qd = np.full((n, 3), np.nan)
    qd[good] = np.linalg.solve(Jj[good], v[good][..., None])[..., 0]          # omega1, omega2, l_S_dot
    _, quad = _point_motion(machine, point, theta1, theta2, l_S, qd[:, 0], qd[:, 1], qd[:, 2])
    qdd = np.full((n, 3), np.nan)
    qdd[good] = np.linalg.solve(Jj[good], (a - quad)[good][..., None])[..., 0]
    omega1, omega2, l_S_dot = qd.T
    alpha1, alpha2, l_S_ddot = qdd.T
    _, _, b1, b2 = loop_derivatives(g, theta2)
    l_Y_dot = b1 * omega2 / l_Y
    l_Y_ddot = (alpha2 * b1 + b2 * omega2**2 - l_Y_dot**2) / l_Y
    rho = g.pinion_radius
    return rho * omega1, l_Y_dot, l_S_dot, rho * alpha1, l_Y_ddot, l_S_ddot


def _limit_error(machine, point, i, target, key, value, interval, unit, theta1, theta2, l_S) -> UnreachableTargetError:
    nearest = _clamped_point(machine, point, theta1, theta2, l_S)
    return UnreachableTargetError(
        f"target {fmt(target)} mm needs {key} = {value:.6g} {unit}, outside limits.{key} = [{interval[0]:g}, "
        f"{interval[1]:g}] {unit}; nearest reachable point {fmt(nearest)} mm (actuators clamped to their limits)",
        index=i, actuator=key, nearest=nearest)


def _clamped_point(machine: Machine, point: Point, theta1: float, theta2: float, l_S: float) -> np.ndarray:
    """The point reached when each actuator is clamped to its limits (the nearest in actuator space)."""
    g, lim = machine.geometry, machine.limits
    slew = lim.slew_angle(g.pinion_radius)
    if slew is not None:
        theta1 = np.clip(theta1, *slew)
    if lim.l_S is not None:
        l_S = np.clip(l_S, *lim.l_S)
    if lim.l_Y is not None:
        l_Y = float(cylinder_length(g, theta2))
        theta2 = float(theta2_closed_form(g, [np.clip(l_Y, *lim.l_Y)])[0])
    return head_points(g, point.r1, theta1=np.array([theta1]), theta2=np.array([theta2]),
                       theta3=np.array([point.theta3]), l_S=np.array([l_S]))[0][0, 0]


def face_inverse(machine: Machine, u, v, l_S, heading: float = 0.0, point: Point | None = None):
    """theta1, theta2 (rad) and l_Y (mm) that put ``point`` (default O3) at face-view ``(u, v)`` (mm) with the
    sleeve at ``l_S`` (mm): the planner's inverse, where the depth along the tunnel is left free.

    In the boom plane the height fixes theta2: ``(L + c_x) sin theta2 + c_y cos theta2 = v``
    (``L = l_J + l_S``), the root nearer the boom's zero; then the slew: with
    ``w_x = l_Z + (L + c_x) cos theta2 - c_y sin theta2``, the tunnel-frame lateral
    position is ``c_z cos(theta1 + heading) - w_x sin(theta1 + heading) = u``, the root
    with the head ahead.  Returns arrays; NaN where (u, v) is out of reach or needs the lift
    cylinder's other assembly mode (the branch check of :func:`inverse`).
    """
    g = machine.geometry
    c = _point(point).offset(machine)
    u, v, l_S = np.broadcast_arrays(*(checks.real_array(x, k) for k, x in (("u", u), ("v", v), ("l_S", l_S))))
    L = g.l_J + l_S
    with np.errstate(invalid="ignore"):
        R, psi = np.hypot(L + c[0], c[1]), np.arctan2(c[1], L + c[0])
        theta2 = np.arcsin(v / R) - psi
        w_x = g.l_Z + (L + c[0]) * np.cos(theta2) - c[1] * np.sin(theta2)
        r_xz, gamma = np.hypot(w_x, c[2]), np.arctan2(w_x, c[2])     # the point's distance from the slew axis
        theta1 = wrap_angle(np.arccos(u / r_xz) - gamma - heading)
    theta2 = wrap_angle(theta2)
    l_Y = cylinder_length(g, theta2)
    off = ~_on_branch(g, l_Y, theta2)
    return (np.where(off, np.nan, theta1), np.where(off, np.nan, theta2), np.where(off, np.nan, l_Y))
