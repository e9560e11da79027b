"""Inverse kinematics: actuator strokes, rates and accelerations that put a point of the head at a target.

The point is the cutting-head centre O3, or a named pick held at a fixed head
angle theta3; either way it sits at ``c = r2 + R3 r1`` from O7 in the boom frame
(``c = r2`` for O3).  Targets are in the inertial frame (mm, mm/s, mm/s^2);
shapes ``(n_targets, 3)``.

Position, in closed form (no iteration).  With ``w = R1^T p`` the point in the
turntable frame, and ``L = l_J + l_S``:

1. slew: the boom's plane must contain the point, ``w_z = c_z``, i.e.
   ``rho sin(theta1 + delta) = c_z`` with ``rho = hypot(p_x, p_z)``,
   ``delta = atan2(p_z, p_x)``.  Two roots; the one with the head ahead of
   the slew axis (``w_x > 0``), ``theta1 = asin(c_z / rho) - delta``, is taken;
   the other points the boom backwards.
2. sleeve: in the boom plane ``a = (w_x - l_Z, w_y) = R2 (L + c_x, c_y)``, so
   ``(L + c_x)^2 + c_y^2 = |a|^2``; the root ``L = -c_x + sqrt(|a|^2 - c_y^2)``
   (the other puts O7 behind the boom pivot) gives ``l_S = L - l_J``.
3. boom: ``theta2 = atan2(a_y, a_x) - atan2(c_y, L + c_x)``.
4. lift cylinder: ``l_Y = |d + R2 r3|`` (MODEL.md loop).  theta2 must lie on
   the machine's assembly branch; a target that needs the other mode is
   unreachable.

Rates, through the actuator Jacobian ``J = [dp/dH, dp/dl_Y, dp/dl_S]``
(``dp/dH = m1 / rho_pinion``, ``dp/dl_Y = m2 l_Y / b1``, ``dp/dl_S = m4``,
the paper's m terms evaluated by :func:`~roadheader.picks.pick_motion` with
unit rates): ``(H_dot, l_Y_dot, l_S_dot) = J^-1 v``.  Accelerations:
``q_ddot = Jj^-1 (a - Jj_dot q_dot)`` in joint space (theta1, theta2, l_S),
the velocity-product terms being pick_motion's acceleration with zero joint
accelerations, then ``H_ddot = rho alpha1`` and
``l_Y_ddot = (alpha2 b1 + b2 omega2^2 - l_Y_dot^2) / l_Y``.  ``cond`` is the
2-norm condition number of J (dimensionless: every column is mm per mm of
stroke); it grows without bound at the loop's singular ends.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError, RowError, flag_rows, settle
from .loop import theta2_closed_form
from .machine import Machine
from .picks import pick_motion, pick_position
from .rotations import Rz, Sz, apply, wrap_angle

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

    def offset(self, machine: Machine) -> np.ndarray:
        """``c = r2 + R3 r1``: the point from O7 in the boom frame, mm."""
        return machine.geometry.r2 + apply(Rz(self.theta3), self.r1)


def head_centre() -> Point:
    return Point(np.zeros(3))


def pick_point(machine: Machine, name: str, theta3: float = 0.0) -> Point:
    """The named pick at head angle ``theta3``; :class:`InputError` naming the valid picks if unknown."""
    if name not in machine.pick_names:
        shown = ", ".join(machine.pick_names[:10]) + (" ..." if machine.n_picks > 10 else "")
        raise InputError(f"no pick named {name!r}; the machine's picks are {shown}")
    return Point(machine.r1[machine.pick_names.index(name)], theta3, name)


@dataclass(frozen=True)
class IKResult:
    """Actuator values for n targets, each ``(n_states,)``: ``theta1`` (rad), ``H``, ``l_Y``, ``l_S`` (mm),
    ``theta2`` (rad), their rates and accelerations (zero when no target velocity / acceleration was given),
    and ``cond``, the actuator Jacobian's condition number (NaN without target rates)."""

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
    rho = np.hypot(px, pz)
    with np.errstate(invalid="ignore", divide="ignore"):
        slew_ok = rho >= abs(c[2])
        beta = np.arcsin(np.clip(c[2] / rho, -1, 1))
        theta1 = wrap_angle(beta - np.arctan2(pz, px))
        w_x = np.sqrt(np.maximum(rho**2 - c[2] ** 2, 0.0))
        a_x, a_y = w_x - g.l_Z, py
        a2 = a_x**2 + a_y**2
        sleeve_ok = a2 >= c[1] ** 2
        L = -c[0] + np.sqrt(np.maximum(a2 - c[1] ** 2, 0.0))
        theta2 = wrap_angle(np.arctan2(a_y, a_x) - np.arctan2(c[1], L + c[0]))
    return theta1, theta2, L - g.l_J, ~(slew_ok & sleeve_ok)


def inverse(machine: Machine, targets, velocities=None, accelerations=None, *, point: Point | None = None,
            errors: str = "raise") -> IKResult:
    """Actuator strokes (and rates, accelerations) that put ``point`` (default O3) at ``targets``.

    ``targets`` ``(n, 3)`` mm, inertial frame; ``velocities`` / ``accelerations`` ``(n, 3)`` mm/s, mm/s^2
    (optional).  An unreachable target raises :class:`UnreachableTargetError` (with ``errors="nan"`` its
    row is NaN and recorded in ``bad`` / ``issues``).
    """
    point = point or head_centre()
    g, lim = machine.geometry, machine.limits
    p = np.atleast_2d(np.asarray(targets, dtype=float))
    if p.ndim != 2 or p.shape[1] != 3:
        raise InputError(f"targets have shape {p.shape}; give (n_targets, 3) points in mm")
    c = point.offset(machine)
    theta1, theta2, l_S, geometric = _joints(machine, p, c)
    l_Y = np.linalg.norm(g.loop.d + apply(Rz(theta2), g.r3), axis=-1)
    issues: list = []
    flag_rows(~np.isfinite(p).all(axis=1), lambda i: UnreachableTargetError(
        "target has a NaN or infinite coordinate", index=i, actuator=None, nearest=None), issues)
    flag_rows(geometric & np.isfinite(p).all(axis=1), lambda i: UnreachableTargetError(
        f"target {_fmt(p[i])} mm is out of the boom's reach: no slew and sleeve stroke put {point.name} there",
        index=i, actuator="l_S", nearest=None), issues)
    on_branch = np.abs(wrap_angle(theta2_closed_form(g, l_Y, issues=[]) - theta2)) <= BRANCH_TOLERANCE
    flag_rows(~on_branch & ~geometric & np.isfinite(l_Y), lambda i: UnreachableTargetError(
        f"target {_fmt(p[i])} mm needs theta2 = {theta2[i]:.6g} rad, on the other assembly mode of the lift "
        f"cylinder (the machine's branch is set by theta2_guess = {g.theta2_guess:g} rad)",
        index=i, actuator="l_Y", nearest=None), issues)
    H = theta1 * g.pinion_radius
    strokes = {"H": H, "theta1": theta1, "l_Y": l_Y, "l_S": l_S}
    for key, unit in (("l_Y", "mm"), ("l_S", "mm"), ("H", "mm"), ("theta1", "rad")):
        interval = getattr(lim, key)
        if interval is None:
            continue
        v = strokes[key]
        outside = (v < interval[0]) | (v > interval[1])
        flag_rows(outside, lambda i, key=key, v=v, interval=interval, unit=unit: _limit_error(
            machine, point, i, p[i], key, v[i], interval, unit, theta1[i], theta2[i], l_S[i]), issues)
    bad = settle(issues, errors, len(p))
    theta1, theta2, l_S, l_Y, H = (np.where(bad, np.nan, x) for x in (theta1, theta2, l_S, l_Y, H))
    zero = np.zeros(len(p))
    rates = _rates(machine, point, theta1, theta2, l_S, l_Y, velocities, accelerations) if (
        velocities is not None or accelerations is not None) else (zero, zero, zero, zero, zero, zero, zero + np.nan)
    return IKResult(theta1, theta2, H, l_Y, l_S, *rates, theta3=point.theta3, bad=bad, issues=tuple(issues))


def _rates(machine: Machine, point: Point, theta1, theta2, l_S, l_Y, v, a):
    g = machine.geometry
    n = len(theta1)
    v = np.zeros((n, 3)) if v is None else np.asarray(v, dtype=float).reshape(n, 3)
    a = np.zeros((n, 3)) if a is None else np.asarray(a, dtype=float).reshape(n, 3)
    zero = np.zeros(n)

    def motion(w1=zero, w2=zero, lsd=zero):
        return pick_motion(g, point.r1[None, :], theta1=theta1, omega1=w1, alpha1=zero, theta2=theta2, omega2=w2,
                           alpha2=zero, theta3=zero + point.theta3, omega3=zero, alpha3=zero, l_S=l_S, l_S_dot=lsd,
                           l_S_ddot=zero)

    one = np.ones(n)
    Jj = np.stack([motion(w1=one).velocity[:, 0], motion(w2=one).velocity[:, 0], motion(lsd=one).velocity[:, 0]],
                  axis=-1)                                              # (n, 3, 3): d p / d (theta1, theta2, l_S)
    b1 = apply(Rz(theta2), Sz @ g.r3) @ g.loop.d
    b2 = apply(Rz(theta2), Sz @ Sz @ g.r3) @ g.loop.d
    scale = np.stack([one / g.pinion_radius, l_Y / b1, one], axis=-1)  # joint rate per unit actuator rate
    Ja = Jj * scale[:, None, :]
    finite = np.isfinite(Ja).all(axis=(1, 2))
    cond = np.full(n, np.nan)
    cond[finite] = np.linalg.cond(Ja[finite])
    qd = np.full((n, 3), np.nan)
    qd[finite] = np.linalg.solve(Jj[finite], v[finite][..., None])[..., 0]   # omega1, omega2, l_S_dot
    quad = motion(w1=qd[:, 0], w2=qd[:, 1], lsd=qd[:, 2]).acceleration[:, 0]
    qdd = np.full((n, 3), np.nan)
    qdd[finite] = np.linalg.solve(Jj[finite], (a - quad)[finite][..., None])[..., 0]
    omega1, omega2, l_S_dot = qd.T
    alpha1, alpha2, l_S_ddot = qdd.T
    l_Y_dot = b1 * omega2 / l_Y
    l_Y_ddot = (alpha2 * b1 + b2 * omega2**2 - l_Y_dot**2) / l_Y
    rho = g.pinion_radius
    return rho * omega1, l_Y_dot, l_S_dot, rho * alpha1, l_Y_ddot, l_S_ddot, cond


def _limit_error(machine, point, i, target, key, value, interval, unit, theta1, theta2, l_S) -> UnreachableTargetError:
    nearest = _clamped_point(machine, point, theta1, theta2, l_S)
    return UnreachableTargetError(
        f"target {_fmt(target)} mm needs {key} = {value:.6g} {unit}, outside limits.{key} = [{interval[0]:g}, "
        f"{interval[1]:g}] {unit}; nearest reachable point {_fmt(nearest)} mm (actuators clamped to their limits)",
        index=i, actuator=key, nearest=nearest)


def _clamped_point(machine: Machine, point: Point, theta1: float, theta2: float, l_S: float) -> np.ndarray:
    """The point reached when each actuator is clamped to its limits (the nearest in actuator space)."""
    g, lim = machine.geometry, machine.limits
    if lim.H is not None:
        theta1 = np.clip(theta1, lim.H[0] / g.pinion_radius, lim.H[1] / g.pinion_radius)
    if lim.theta1 is not None:
        theta1 = np.clip(theta1, *lim.theta1)
    if lim.l_S is not None:
        l_S = np.clip(l_S, *lim.l_S)
    if lim.l_Y is not None:
        l_Y = np.linalg.norm(g.loop.d + apply(Rz(theta2), g.r3))
        theta2 = float(theta2_closed_form(g, [np.clip(l_Y, *lim.l_Y)])[0])
    return pick_position(g, point.r1, theta1=np.array([theta1]), theta2=np.array([theta2]),
                         theta3=np.array([point.theta3]), l_S=np.array([l_S]))[0]


def _fmt(v) -> str:
    return "[" + ", ".join(f"{x:.6g}" for x in v) + "]"



def face_inverse(machine: Machine, u, v, l_S, heading: float = 0.0, point: Point | None = None):
    """theta1, theta2 (rad) and l_Y (mm) that put ``point`` (default O3) at face-view ``(u, v)`` (mm) with the
    sleeve at ``l_S`` (mm): the planner's inverse, where the depth along the tunnel is left free.

    In the boom plane the height fixes theta2: ``(L + c_x) sin theta2 + c_y cos theta2 = v``
    (``L = l_J + l_S``), the root nearer the boom's zero; then the slew: with
    ``w_x = l_Z + (L + c_x) cos theta2 - c_y sin theta2``, the tunnel-frame lateral
    position is ``c_z cos(theta1 + heading) - w_x sin(theta1 + heading) = u``, the root
    with the head ahead.  Returns arrays; NaN where (u, v) is out of reach.
    """
    g = machine.geometry
    c = (point or head_centre()).offset(machine)
    u, v, l_S = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (u, v, l_S)))
    L = g.l_J + l_S
    with np.errstate(invalid="ignore"):
        R, psi = np.hypot(L + c[0], c[1]), np.arctan2(c[1], L + c[0])
        theta2 = np.arcsin(v / R) - psi
        w_x = g.l_Z + (L + c[0]) * np.cos(theta2) - c[1] * np.sin(theta2)
        rho, gamma = np.hypot(w_x, c[2]), np.arctan2(w_x, c[2])
        theta1 = wrap_angle(np.arccos(u / rho) - gamma - heading)
    l_Y = np.linalg.norm(g.loop.d + apply(Rz(theta2), g.r3), axis=-1)
    return theta1, wrap_angle(theta2), l_Y
