"""The machine: geometry, picks (explicit and generated), stroke limits, mass properties and actuators.

A :class:`Machine` made in code is checked exactly like one read from a file (the file schemas in
:mod:`roadheader.io.schemas` only translate TOML into these objects): the geometry's own checks
(:class:`~roadheader.model.geometry.Geometry`), unique pick names, finite tips within the bounds, ordered
limits.  Machines compare and hash by value, so they can key caches and design sweeps.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .. import checks
from ..errors import InputError
from .actuators import Actuators
from .bodies import Dynamics
from .bounds import MAX_ANGLE, MAX_LENGTH
from .geometry import Geometry
from .head import CuttingHead
from .picks import Picks
from .values import cached, value_class

LIMIT_KEYS = ("l_Y", "l_S", "H", "theta1")


@value_class
@dataclass(frozen=True, eq=False)
class Limits:
    """Actuator stroke limits, each ``(min, max)`` with min < max, or None (unlimited).

    ``l_Y``, ``l_S``, ``H`` in mm, ``theta1`` in rad; at most one of ``H``/``theta1``.
    """

    l_Y: tuple[float, float] | None = None
    l_S: tuple[float, float] | None = None
    H: tuple[float, float] | None = None
    theta1: tuple[float, float] | None = None

    def __post_init__(self):
        for k in LIMIT_KEYS:
            v = getattr(self, k)
            if v is None:
                continue
            bound = MAX_ANGLE if k == "theta1" else MAX_LENGTH
            unit = "rad" if k == "theta1" else "mm"
            lo, hi = (checks.real(x, f"limits.{k}", unit=unit, lo=-bound, hi=bound) for x in checks.vector(v, k, 2))
            if not lo < hi:
                raise InputError(f"limits.{k} = [{lo}, {hi}] must be [min, max] with min < max", key=k)
            object.__setattr__(self, k, (lo, hi))
        if self.H is not None and self.theta1 is not None:
            raise InputError("give the slew limit as H (mm) or as theta1 (rad), not both", key="H")

    @property
    def empty(self) -> bool:
        """True when no stroke is limited."""
        return all(getattr(self, k) is None for k in LIMIT_KEYS)

    def slew_angle(self, pinion_radius: float) -> tuple[float, float] | None:
        """The slew limit as theta1 (rad), whichever way it was given."""
        if self.H is not None:
            return self.H[0] / pinion_radius, self.H[1] / pinion_radius
        return self.theta1

    def slew_rack(self, pinion_radius: float) -> tuple[float, float] | None:
        """The slew limit as rack displacement H (mm), whichever way it was given."""
        if self.theta1 is not None:
            return self.theta1[0] * pinion_radius, self.theta1[1] * pinion_radius
        return self.H


@value_class
@dataclass(frozen=True, eq=False)
class Machine:
    """A roadheader: geometry, picks, limits, mass properties, and what was assumed to describe it.

    ``picks`` are the explicit picks, ``head`` a generated cutting head (either may be absent, not both);
    the machine's picks are the explicit ones first, then the head's, in :attr:`all_picks`.  ``dynamics``
    holds the mass properties (None: no dynamics possible), ``actuators`` what drives the joints (the lift
    cylinders' count, bore and rod; :mod:`~roadheader.model.actuators`).  ``source`` says where the machine came from and
    ``assumptions`` are the plain-language statements ``machine show`` prints; neither takes part in
    comparisons.
    """

    name: str
    geometry: Geometry
    picks: Picks = field(default_factory=Picks.none)
    head: CuttingHead | None = None
    limits: Limits = field(default_factory=Limits)
    dynamics: Dynamics | None = None
    actuators: Actuators = field(default_factory=Actuators)
    source: str = field(default="(in memory)", compare=False)
    assumptions: tuple[str, ...] = field(default=(), compare=False)
    all_picks: Picks = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise InputError("name must be a non-empty string", key="name")
        for k, cls in (("geometry", Geometry), ("picks", Picks), ("limits", Limits)):
            if not isinstance(getattr(self, k), cls):
                raise InputError(f"{k} must be a {cls.__name__}, got {type(getattr(self, k)).__name__}", key=k)
        if self.head is not None and not isinstance(self.head, CuttingHead):
            raise InputError(f"head must be a CuttingHead or None, got {type(self.head).__name__}", key="head")
        if self.dynamics is not None and not isinstance(self.dynamics, Dynamics):
            raise InputError(f"dynamics must be a Dynamics or None, got {type(self.dynamics).__name__}",
                             key="dynamics")
        if not isinstance(self.actuators, Actuators):
            raise InputError(f"actuators must be an Actuators, got {type(self.actuators).__name__}", key="actuators")
        everything = self.picks if self.head is None else self.picks + self.head.picks
        if everything.n == 0:
            raise InputError("no picks: give explicit picks and/or a cutting head", key="picks")
        object.__setattr__(self, "assumptions", tuple(self.assumptions))
        object.__setattr__(self, "all_picks", everything)

    def replace(self, **changes) -> Machine:
        """A copy with some fields changed, checked like a new machine."""
        return dataclasses.replace(self, **changes)

    @property
    def pick_names(self) -> tuple[str, ...]:
        return self.all_picks.names

    @property
    def r1(self) -> np.ndarray:
        """Pick tips ``(n_picks, 3)`` mm, head frame."""
        return self.all_picks.r1

    @property
    def axes(self) -> np.ndarray:
        """Unit pick axes ``(n_picks, 3)``, head frame."""
        return self.all_picks.axes

    @property
    def n_picks(self) -> int:
        return self.all_picks.n


def _with_centre_pick(machine: Machine) -> Machine:
    return machine.replace(picks=Picks.explicit(("O3",), [[0.0, 0.0, 0.0]]), head=None)


def centre_machine(machine: Machine) -> Machine:
    """``machine`` with the head centre O3 as its one pick (built once per machine): for the runs that need
    the links' motion and not the picks' (the cutting kernel and the dynamics carry the picks themselves)."""
    return cached(machine, "centre", _with_centre_pick)
