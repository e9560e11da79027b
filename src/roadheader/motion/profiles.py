"""Motion profiles of one actuator: position, rate and acceleration as functions of time.

Each profile's :meth:`evaluate` takes times ``t`` (s, any shape) and returns
``(x, x_dot, x_ddot)`` of that shape, in the actuator's units (mm or rad, per s,
per s^2).  Profiles are right-continuous at their switch times: at a switch the
acceleration is that of the phase that begins there (MODEL.md "Motion"), and at
rest after the last phase it is 0.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ..errors import ProfileError
from ..model.bounds import MAX_TIME

#: Any position, rate or acceleration a profile may state (its actuator's own bounds apply when evaluated).
MAX_VALUE = 1e12


def _check_numbers(profile) -> None:
    """Every field of ``profile`` a finite real number; times within MAX_TIME, other values within MAX_VALUE."""
    for f in fields(profile):
        v = getattr(profile, f.name)
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.floating, np.integer)):
            raise ProfileError(f"{f.name} = {v!r}: give a number", key=f.name)
        bound = MAX_TIME if f.name.startswith("t_") else MAX_VALUE
        if not abs(float(v)) <= bound:
            raise ProfileError(f"{f.name} = {v!r} must be finite with magnitude at most {bound:g}", key=f.name)
        object.__setattr__(profile, f.name, float(v))

#: Relative tolerance within which an over-specified trapezoid's end position counts as consistent.
CONSISTENCY_RTOL = 1e-9


@dataclass(frozen=True)
class Trapezoid:
    """Rest-to-rest trapezoidal velocity: accelerate, cruise, decelerate, then hold.

    ``start`` (position at rest before ``t_start``), ``accel`` (the acceleration of
    the first phase, signed), phase durations ``t_accel > 0``, ``t_cruise >= 0``,
    ``t_decel > 0`` (s).  The cruise rate is ``accel t_accel``; the deceleration is
    whatever brings that rate to 0 in ``t_decel``.  Use :meth:`from_end` to give the
    end position instead of the acceleration.
    """

    start: float
    accel: float
    t_accel: float
    t_cruise: float
    t_decel: float
    t_start: float = 0.0

    def __post_init__(self):
        _check_numbers(self)
        if not (self.t_accel > 0 and self.t_cruise >= 0 and self.t_decel > 0):
            raise ProfileError(
                f"trapezoid phase times must be t_accel > 0, t_cruise >= 0, t_decel > 0 s; got "
                f"{self.t_accel}, {self.t_cruise}, {self.t_decel}")

    @property
    def rate(self) -> float:
        """Cruise rate (units/s)."""
        return self.accel * self.t_accel

    @property
    def stroke(self) -> float:
        """End minus start position: the area under the velocity trapezoid."""
        return self.rate * (self.t_accel / 2 + self.t_cruise + self.t_decel / 2)

    @property
    def end(self) -> float:
        return self.start + self.stroke

    @property
    def duration(self) -> float:
        return self.t_accel + self.t_cruise + self.t_decel

    @classmethod
    def from_end(cls, start: float, end: float, t_accel: float, t_cruise: float, t_decel: float,
                 t_start: float = 0.0) -> Trapezoid:
        """The trapezoid from ``start`` to ``end`` with the given phase times."""
        shape = t_accel / 2 + t_cruise + t_decel / 2
        if not shape > 0:
            raise ProfileError(f"trapezoid phase times must be positive; got {t_accel}, {t_cruise}, {t_decel}")
        return cls(start, (end - start) / shape / t_accel, t_accel, t_cruise, t_decel, t_start)

    @classmethod
    def checked(cls, start: float, accel: float, end: float, t_accel: float, t_cruise: float, t_decel: float,
                t_start: float = 0.0) -> Trapezoid:
        """The over-specified form: ``accel`` and ``end`` must agree, else :class:`ProfileError`
        stating the end that the other values imply (and the acceleration the end implies)."""
        profile = cls(start, accel, t_accel, t_cruise, t_decel, t_start)
        if not np.isclose(profile.end, end, rtol=CONSISTENCY_RTOL, atol=CONSISTENCY_RTOL * abs(profile.stroke)):
            implied = cls.from_end(start, end, t_accel, t_cruise, t_decel, t_start).accel
            raise ProfileError(
                f"over-specified trapezoid is inconsistent: start {start:g} with accel {accel:g} and phase times "
                f"{t_accel:g}/{t_cruise:g}/{t_decel:g} s implies end = {profile.end:.10g} (stroke {profile.stroke:.10g}), "
                f"but end = {end:.10g} is given (it needs accel = {implied:.10g}); give accel or end, not both"
            )
        return profile

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        tau = np.asarray(t, dtype=float) - self.t_start
        t1, t2, t3 = self.t_accel, self.t_accel + self.t_cruise, self.duration
        a, v = self.accel, self.rate
        decel = v / self.t_decel
        x1 = self.start + a * t1**2 / 2          # at the end of acceleration
        x2 = x1 + v * self.t_cruise              # at the end of cruise
        s1, s2 = tau - t1, tau - t2
        phases = [tau < 0, tau < t1, tau < t2, tau < t3]  # first true wins: half-open [t_k, t_k+1)
        x = np.select(phases, [self.start, self.start + a * tau**2 / 2, x1 + v * s1, x2 + v * s2 - decel * s2**2 / 2],
                      self.end)
        xd = np.select(phases, [0.0, a * tau, v, v - decel * s2], 0.0)
        xdd = np.select(phases, [0.0, a, 0.0, -decel], 0.0)
        return x, xd, xdd


@dataclass(frozen=True)
class ConstantRate:
    """``x = start + rate (t - t_start) + accel (t - t_start)^2 / 2`` for all t (constant rate when accel = 0).

    Used for the cutting head (``theta3`` at ``omega3``, optional ``alpha3``), for
    any actuator that moves at a steady rate, and, with rate 0, for one that holds.
    """

    start: float = 0.0
    rate: float = 0.0
    accel: float = 0.0
    t_start: float = 0.0

    def __post_init__(self):
        _check_numbers(self)

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        tau = np.asarray(t, dtype=float) - self.t_start
        return (self.start + self.rate * tau + self.accel * tau**2 / 2,
                self.rate + self.accel * tau,
                np.full(tau.shape, float(self.accel)))


@dataclass(frozen=True)
class MoveSequence:
    """Rest-to-rest moves one after another: ``moves`` in time order, each starting where the last ended.

    Before the first move the actuator holds ``moves[0].start``; between and after moves it holds.
    Used for planned setpoints (:mod:`~roadheader.plan`).
    """

    moves: tuple[Trapezoid, ...]

    def __post_init__(self):
        for a, b in zip(self.moves, self.moves[1:]):
            if b.t_start < a.t_start + a.duration - 1e-9 or not np.isclose(b.start, a.end, rtol=1e-12, atol=1e-9):
                raise ProfileError(f"moves must follow each other: one ends at t = {a.t_start + a.duration:g} s at "
                                   f"{a.end:g}, the next starts at t = {b.t_start:g} s at {b.start:g}")

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        x, v, a = self.moves[0].evaluate(t)
        for move in self.moves[1:]:
            later = t >= move.t_start  # each move holds its end, so the later move takes over from its start
            mx, mv, ma = move.evaluate(t)
            x, v, a = np.where(later, mx, x), np.where(later, mv, v), np.where(later, ma, a)
        return x, v, a


Profile = Trapezoid | ConstantRate | MoveSequence
