"""Mass properties of the six moving bodies and gravity: what any dynamics (the inverse dynamics now, forward
dynamics later) needs besides the kinematics.  The actuators that move the bodies are
:mod:`~roadheader.model.actuators`.

Body frames (MODEL.md "Bodies and forces"; origin, axes):

=================  ==========================================  ========  =============================
body               origin                                      axes      moves with
=================  ==========================================  ========  =============================
turntable          O1                                          R1        theta1
boom               O2 = O1 + R1 l_Z e1                         R1 R2     theta1, theta2
sleeve             O7 = O2 + R1 R2 (l_J + l_S) e1              R1 R2     theta1, theta2, l_S
head               O3 = O7 + R1 R2 r2                          R1 R2 R3  theta1, theta2, l_S, theta3
cylinder_barrel    O4 = O1 + R1 r4                             R1 R4     theta1, theta4
cylinder_rod       O5 = O4 + R1 R4 l_Y e1                      R1 R4     theta1, theta4, l_Y
=================  ==========================================  ========  =============================

(the sleeve is everything that moves with ``l_S``: sleeve, motor, gearbox; the barrel's x runs from O4
towards O5).  Units: mass kg, centre of mass mm in the body's frame, inertia kg m^2 about the centre of mass
in the body's axes, given as ``[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]``, the entries of the inertia tensor (so
``Ixy = -integral(x y dm)``); gravity m/s^2 in the inertial frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import checks
from ..errors import InputError, fmt
from .bounds import MAX_GRAVITY, MAX_INERTIA, MAX_LENGTH, MAX_MASS
from .values import frozen, value_class

#: The bodies in the order of every per-body array (their indices: :data:`roadheader.kinematics.layout.BODIES`).
BODY_NAMES = ("turntable", "boom", "sleeve", "head", "cylinder_barrel", "cylinder_rod")
#: Relative tolerance of the inertia checks (positive definiteness, triangle inequality).
INERTIA_RTOL = 1e-9


def inertia_tensor(entries) -> np.ndarray:
    """The symmetric 3 x 3 tensor of ``[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]``."""
    xx, yy, zz, xy, xz, yz = entries
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]], dtype=float)


@value_class
@dataclass(frozen=True, eq=False)
class RigidBody:
    """Mass ``mass`` (kg, >= 0), centre of mass ``com`` (3,) mm in the body's frame, and ``inertia``
    (6,) kg m^2 about the centre of mass (module docstring).

    The inertia must be that of a real body: all zero (a point mass) or positive definite, with principal
    moments that satisfy the triangle inequality (each at most the sum of the other two).
    """

    mass: float
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = field(default_factory=lambda: np.zeros(6))

    def __post_init__(self):
        object.__setattr__(self, "mass", checks.real(self.mass, "mass", unit="kg", lo=0.0, hi=MAX_MASS))
        com = checks.vector(self.com, "com")
        if np.abs(com).max() > MAX_LENGTH:
            raise InputError(f"com = {fmt(com)} mm: a component exceeds {MAX_LENGTH:g} mm", key="com")
        entries = checks.vector(self.inertia, "inertia", 6)
        if np.abs(entries).max() > MAX_INERTIA:
            raise InputError(f"inertia: an entry exceeds {MAX_INERTIA:g} kg m^2", key="inertia")
        if entries.any():
            principal = np.linalg.eigvalsh(inertia_tensor(entries))
            scale = principal.max()
            if principal.min() <= INERTIA_RTOL * scale:
                raise InputError(f"inertia {fmt(entries)} kg m^2 is not positive definite (principal moments "
                                 f"{', '.join(f'{p:.6g}' for p in principal)}); a real body's are all > 0", key="inertia")
            if principal[2] > principal[0] + principal[1] + INERTIA_RTOL * scale:
                raise InputError(f"inertia {fmt(entries)} kg m^2 breaks the triangle inequality: principal moments "
                                 f"{', '.join(f'{p:.6g}' for p in principal)}, the largest exceeds the sum of the "
                                 "other two", key="inertia")
        object.__setattr__(self, "com", frozen(com))
        object.__setattr__(self, "inertia", frozen(entries))

    @property
    def tensor(self) -> np.ndarray:
        """The inertia tensor about the centre of mass, body axes, kg m^2, (3, 3)."""
        return inertia_tensor(self.inertia)


@value_class
@dataclass(frozen=True, eq=False)
class Dynamics:
    """The mass properties of the machine: what the dynamics needs besides the kinematics and the actuators.

    ``bodies``: a :class:`RigidBody` (or None: massless) per name of :data:`BODY_NAMES`, in that order;
    ``gravity`` (3,) m/s^2, inertial frame (default ``[0, -9.81, 0]``).
    """

    bodies: tuple[RigidBody | None, ...] = (None,) * len(BODY_NAMES)
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, -9.81, 0.0]))

    def __post_init__(self):
        bodies = tuple(self.bodies)
        if len(bodies) != len(BODY_NAMES) or not all(b is None or isinstance(b, RigidBody) for b in bodies):
            raise InputError(f"bodies: give a RigidBody or None for each of {', '.join(BODY_NAMES)}", key="bodies")
        object.__setattr__(self, "bodies", bodies)
        g = checks.vector(self.gravity, "gravity")
        if np.abs(g).max() > MAX_GRAVITY:
            raise InputError(f"gravity = {fmt(g)} m/s^2 is beyond any planet's "
                             f"(|g| <= {MAX_GRAVITY:g} m/s^2)", key="gravity")
        object.__setattr__(self, "gravity", frozen(g))

    @classmethod
    def of(cls, bodies: dict[str, RigidBody], **kw) -> Dynamics:
        """From a mapping body name -> :class:`RigidBody` (absent names are massless)."""
        unknown = sorted(set(bodies) - set(BODY_NAMES))
        if unknown:
            raise InputError(f"unknown body name(s) {', '.join(unknown)}; valid: {', '.join(BODY_NAMES)}",
                             key="bodies")
        return cls(tuple(bodies.get(name) for name in BODY_NAMES), **kw)

    def body(self, name: str) -> RigidBody | None:
        return self.bodies[BODY_NAMES.index(name)]
