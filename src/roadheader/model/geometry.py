"""The link geometry of the machine and the constants of its lift-cylinder loop, validated when made.

Lengths mm, angles rad; frames of MODEL.md ("Geometry parameters"): ``l_Z`` O1 -> O2 along the turntable x,
``l_J`` O2 -> O6 along the boom x, ``r2`` O3 from O7 (boom frame), ``r3`` O5 from O2 (boom frame), ``r4`` O4
from O1 (turntable frame), ``pinion_radius`` rho with H = rho theta1, ``theta2_guess`` the boom angle near the
assembled pose, which selects the assembly branch.

The loop constants (paper eq. 46) depend on the geometry only; they are computed once, when the geometry is
made, because the checks need them: a degenerate loop (a hinge on the pivot axis) or a guess that cannot pick
a branch is an error of the geometry, whether it comes from a file or from code.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .. import checks
from ..errors import InputError, fmt
from .bounds import MAX_ANGLE, MAX_LENGTH, MIN_DIVISOR_LENGTH
from .rotations import I1, I2, Sz, e1, wrap_angle
from .values import frozen, value_class

#: Relative tolerance of the planarity check r3_z == r4_z (MODEL.md: the cylinder moves in a plane normal to z).
PLANE_TOLERANCE = 1e-9
#: theta2_guess closer than this (rad) to phi or phi + pi cannot choose a branch.
BRANCH_AMBIGUITY = 1e-9


@dataclass(frozen=True)
class LoopConstants:
    """Geometry-only constants of the loop (turntable frame, mm).

    ``d = l_Z e1 - r4``; ``K1 = 2 d^T I1 r3``, ``K2 = 2 d^T Sz r3`` (mm^2), ``A = hypot(K1, K2)``,
    ``phi = atan2(K2, K1)``; ``K3 = l_Y^2 - K0`` with ``K0 = |d|^2 + |r3|^2 + 2 d^T I2 r3``;
    ``interval`` the reachable l_Y range ``(| |d_xy| - |r3_xy| |, |d_xy| + |r3_xy|)``;
    ``branch`` the sign s of the assembly mode (+1 or -1) in ``theta2 = phi + s acos(K3 / A)``.
    """

    d: np.ndarray
    K1: float
    K2: float
    K0: float
    A: float
    phi: float
    d_xy: float
    r3_xy: float
    interval: tuple[float, float]
    branch: int


def loop_constants(l_Z: float, r3: np.ndarray, r4: np.ndarray, theta2_guess: float) -> LoopConstants:
    """The constants of :class:`LoopConstants` (paper eq. 46)."""
    d = frozen(l_Z * e1 - r4)
    K1 = 2 * d @ I1 @ r3
    K2 = 2 * d @ Sz @ r3
    K0 = d @ d + r3 @ r3 + 2 * d @ I2 @ r3
    d_xy, r3_xy = float(np.hypot(d[0], d[1])), float(np.hypot(r3[0], r3[1]))
    phi = float(np.arctan2(K2, K1))
    side = float(wrap_angle(theta2_guess - phi))
    return LoopConstants(d=d, K1=float(K1), K2=float(K2), K0=float(K0), A=float(np.hypot(K1, K2)), phi=phi,
                         d_xy=d_xy, r3_xy=r3_xy, interval=(abs(d_xy - r3_xy), d_xy + r3_xy),
                         branch=1 if side > 0 else -1)


@value_class
@dataclass(frozen=True, eq=False)
class Geometry:
    """Link geometry (module docstring); lengths mm, vectors ``(3,)`` in the frames stated.

    Made from a file or in code, it is checked the same way: finite values within
    :mod:`~roadheader.model.bounds`, positive lengths, ``r3_z == r4_z``, a loop that moves the
    boom, and a ``theta2_guess`` that selects one assembly mode.  :class:`InputError` otherwise,
    with ``key`` naming the field.  ``loop`` holds the derived :class:`LoopConstants`.
    """

    l_Z: float
    l_J: float
    r2: np.ndarray
    r3: np.ndarray
    r4: np.ndarray
    pinion_radius: float
    theta2_guess: float = 0.0
    loop: LoopConstants = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        put = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 -- frozen: fields are set once, here
        for k in ("l_Z", "l_J"):
            put(k, checks.real(getattr(self, k), k, unit="mm", lo=0.0, lo_open=True, hi=MAX_LENGTH))
        put("pinion_radius", checks.real(self.pinion_radius, "pinion_radius", unit="mm", lo=MIN_DIVISOR_LENGTH,
                                         hi=MAX_LENGTH))
        put("theta2_guess", checks.real(self.theta2_guess, "theta2_guess", unit="rad", lo=-MAX_ANGLE, hi=MAX_ANGLE))
        for k in ("r2", "r3", "r4"):
            v = checks.vector(getattr(self, k), k)
            if np.abs(v).max() > MAX_LENGTH:
                raise InputError(f"{k} = {fmt(v)} mm: a component exceeds {MAX_LENGTH:g} mm", key=k)
            put(k, frozen(v))
        r3z, r4z = self.r3[2], self.r4[2]
        if abs(r3z - r4z) > PLANE_TOLERANCE * max(1.0, abs(r3z), abs(r4z)):
            raise InputError(f"r3_z = {r3z} mm and r4_z = {r4z} mm differ: the lift cylinder must move in a plane "
                             "normal to z (MODEL.md), so r3[2] must equal r4[2]", key="r3")
        c = loop_constants(self.l_Z, self.r3, self.r4, self.theta2_guess)
        if min(c.d_xy, c.r3_xy) < MIN_DIVISOR_LENGTH:
            raise InputError(f"the cylinder hinges O4 and O5 lie on the boom pivot axis (|d_xy| = {c.d_xy:g} mm, "
                             f"|r3_xy| = {c.r3_xy:g} mm, each must be >= {MIN_DIVISOR_LENGTH:g} mm): l_Y cannot "
                             "move the boom", key="r3")
        side = float(wrap_angle(self.theta2_guess - c.phi))
        if min(abs(side), np.pi - abs(side)) < BRANCH_AMBIGUITY:
            raise InputError(f"theta2_guess = {self.theta2_guess!r} rad lies on the line between the two assembly "
                             f"modes (phi = {c.phi:.12g} rad); choose a guess away from phi and phi + pi",
                             key="theta2_guess")
        put("loop", c)

    def replace(self, **changes) -> Geometry:
        """A copy with some fields changed, checked like a new geometry."""
        return dataclasses.replace(self, **changes)
