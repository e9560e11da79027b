"""The actuators that drive the joints, apart from the bodies they move (:mod:`~roadheader.model.bodies`).

Now: the lift cylinders (hydraulic), whose force ``F_Y`` (N, along O4 -> O5, all cylinders together) the
inverse dynamics computes and whose pressure is ``p_Y = F_Y / area`` (MPa = N/mm^2, per cylinder):

- cap side, pushing (``F_Y >= 0``): ``area = n pi bore^2 / 4``;
- rod side, pulling (``F_Y < 0``): ``area = n pi (bore^2 - rod^2) / 4`` (p_Y negative).

This is the home of what the drives are made of: the slew and sleeve drives and the head drive's power (of
the cutting-physics issue) join :class:`Actuators` beside ``lift`` when they become data the code reads, and
forward dynamics (``dynamics/forward.py``, to come) takes its actuator forces from here.

In a machine file these are the ``[dynamics]`` keys ``lift_cylinders``, ``cylinder_bore``, ``cylinder_rod``
(:mod:`roadheader.io.schemas.machine`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import checks
from ..errors import InputError
from .bounds import MAX_LENGTH, MIN_DIVISOR_LENGTH
from .values import value_class

#: The most identical lift cylinders one l_Y may stand for.
MAX_LIFT_CYLINDERS = 64


@value_class
@dataclass(frozen=True, eq=False)
class LiftCylinders:
    """``count`` identical lift cylinders that the model's one ``l_Y`` stands for; ``bore`` and ``rod``
    diameters in mm (optional: the pressure needs the bore, its rod side the rod, thinner than the bore).

    The diameters are at least :data:`~roadheader.model.bounds.MIN_DIVISOR_LENGTH` (they divide the force),
    at most :data:`~roadheader.model.bounds.MAX_LENGTH`; ``count`` is 1 .. :data:`MAX_LIFT_CYLINDERS`.
    """

    count: int = 1
    bore: float | None = None
    rod: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "count", checks.integer(self.count, "lift_cylinders", lo=1, hi=MAX_LIFT_CYLINDERS))
        for attr, key in (("bore", "cylinder_bore"), ("rod", "cylinder_rod")):
            if getattr(self, attr) is not None:
                object.__setattr__(self, attr, checks.real(getattr(self, attr), key, unit="mm", lo=MIN_DIVISOR_LENGTH,
                                                           hi=MAX_LENGTH))
        if self.rod is not None and self.bore is None:
            raise InputError("cylinder_rod is given without cylinder_bore; give the bore too", key="cylinder_rod")
        if self.rod is not None and self.rod >= self.bore:
            raise InputError(f"cylinder_rod = {self.rod:g} mm must be smaller than cylinder_bore = {self.bore:g} mm",
                             key="cylinder_rod")

    @property
    def pressure_unavailable(self) -> str | None:
        """Why :meth:`pressure` cannot be computed (None: it can)."""
        if self.bore is None:
            return "the machine has no lift-cylinder bore: give [dynamics] cylinder_bore (mm) in its file"
        return None

    def pressure(self, F_Y) -> np.ndarray:
        """``p_Y`` (MPa per cylinder, module docstring) for the cylinders' total force ``F_Y`` (N, any shape):
        cap side where ``F_Y >= 0``, rod side (negative) where it pulls; NaN where it pulls and no rod is
        given.  :class:`InputError` without a bore (:attr:`pressure_unavailable`)."""
        reason = self.pressure_unavailable
        if reason is not None:
            raise InputError(f"no lift-cylinder pressure: {reason}", key="cylinder_bore")
        F = np.asarray(F_Y, dtype=float)
        cap = self.count * np.pi * self.bore**2 / 4
        annulus = self.count * np.pi * (self.bore**2 - self.rod**2) / 4 if self.rod is not None else np.nan
        return np.where(F >= 0, F / cap, F / annulus)


@value_class
@dataclass(frozen=True, eq=False)
class Actuators:
    """The machine's actuators (module docstring): ``lift``, its :class:`LiftCylinders` (default: one, no
    bore given)."""

    lift: LiftCylinders = field(default_factory=LiftCylinders)

    def __post_init__(self):
        if not isinstance(self.lift, LiftCylinders):
            raise InputError(f"lift must be a LiftCylinders, got {type(self.lift).__name__}", key="lift")
