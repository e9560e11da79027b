"""Scenarios: how long to simulate, at which time step, and one motion profile per actuator.

A scenario drives ``l_Y``, ``l_S``, the slew (as ``H`` in mm or ``theta1`` in rad) and optionally the head
``theta3`` (default: held at 0).  Its time grid is ``t = i dt`` for i = 0, 1, ... while ``t <= duration``;
the grid is never built whole unless asked (:meth:`Scenario.times` gives any slice of it), so runs of any
length stream.  The file format is in :mod:`roadheader.io.schemas.scenario`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .. import checks
from ..errors import InputError, SizeError
from ..model.bounds import MAX_TIME
from .profiles import ConstantRate, MoveSequence, Profile, Trapezoid

#: The most states one run may have (it streams, but 10^9 states already take hours to write).
MAX_STATES = 10**9
ACTUATORS = ("H", "theta1", "l_Y", "l_S", "theta3")


@dataclass(frozen=True)
class Scenario:
    """Duration and step (s, ``0 < dt <= duration``) and a profile per actuator.

    ``profiles`` maps ``"H"`` or ``"theta1"`` (exactly one), ``"l_Y"``, ``"l_S"`` and ``"theta3"`` to a
    :mod:`~roadheader.motion.profiles` profile in that actuator's units; ``theta3`` defaults to holding at 0.
    ``source`` says where it came from; ``notes`` are the assumptions behind it, printed with every run.
    """

    name: str
    duration: float
    dt: float
    profiles: dict[str, Profile]
    source: str = "(in memory)"
    notes: tuple[str, ...] = field(default=())

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise InputError("name must be a non-empty string", key="name")
        duration = checks.real(self.duration, "duration", unit="s", lo=0.0, lo_open=True, hi=MAX_TIME)
        dt = checks.real(self.dt, "dt", unit="s", lo=0.0, lo_open=True)
        if dt > duration:
            raise InputError(f"dt = {dt:g} s is longer than duration = {duration:g} s", key="dt")
        object.__setattr__(self, "duration", duration)
        object.__setattr__(self, "dt", dt)
        if not isinstance(self.profiles, dict):
            raise InputError("profiles must be a dict of actuator name -> profile", key="profiles")
        profiles = dict(self.profiles)
        unknown = sorted(set(profiles) - set(ACTUATORS))
        if unknown:
            raise InputError(f"unknown actuator(s) {', '.join(unknown)}; valid: {', '.join(ACTUATORS)}",
                             key="actuators")
        if ("H" in profiles) == ("theta1" in profiles):
            raise InputError("give exactly one slew profile: H (mm) or theta1 (rad)", key="actuators")
        missing = [k for k in ("l_Y", "l_S") if k not in profiles]
        if missing:
            raise InputError(f"missing profile(s) for {', '.join(missing)}", key="actuators")
        for k, p in profiles.items():
            if not isinstance(p, (Trapezoid, ConstantRate, MoveSequence)):
                raise InputError(f"profile of {k} is {type(p).__name__}; give a Trapezoid, ConstantRate or "
                                 "MoveSequence", key=k)
        profiles.setdefault("theta3", ConstantRate())
        object.__setattr__(self, "profiles", profiles)
        object.__setattr__(self, "notes", tuple(self.notes))
        n = self.duration / self.dt
        if n > MAX_STATES:
            raise SizeError(f"dt = {self.dt:g} s over duration = {self.duration:g} s gives {n:.3g} states; at most "
                            f"{MAX_STATES:.0e} are supported (give a larger dt)", key="dt")

    @property
    def slew(self) -> str:
        """``"H"`` or ``"theta1"``: how this scenario drives the slew."""
        return "H" if "H" in self.profiles else "theta1"

    @property
    def n_states(self) -> int:
        """Length of the time grid."""
        return int(np.floor(self.duration / self.dt + 1e-9)) + 1

    def times(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        """States ``start .. stop - 1`` of the grid ``t = i dt`` (s), shape ``(stop - start,)``."""
        stop = self.n_states if stop is None else min(stop, self.n_states)
        return np.arange(start, stop) * self.dt

    def time_grid(self) -> np.ndarray:
        """The whole grid ``t = i dt`` for i = 0, 1, ... while ``t <= duration`` (to 1e-9 dt), ``(n_states,)`` s."""
        return self.times()

    def replace(self, **changes) -> Scenario:
        """A copy with some fields changed (``dt=...`` for another step), checked like a new scenario."""
        return dataclasses.replace(self, **changes)
