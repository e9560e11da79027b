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

from ..errors import ProfileError, fmt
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
            raise ProfileError(f"{f.name} = {fmt(v)} must be finite with magnitude at most {bound:g}", key=f.name)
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


@dataclass(frozen=True, eq=False)
class PathMove:
    """A rest-to-rest move of one actuator along a path shared with others: the stroke is a cubic spline of a
    path parameter s, ``x = spline(s)``, and s runs from 0 to its end on a piecewise constant-acceleration time
    law (the form of a time-optimal path parameterization, :mod:`~roadheader.planning.timing`).

    ``t_knots`` ``(k,)`` s from ``t_start`` (0 first, increasing), ``s_knots`` and ``s_dot_knots`` ``(k,)``
    the path parameter and its rate there (``s_dot`` 0 at both ends: at rest before and after); between knots
    s accelerates uniformly.  ``breaks`` ``(m,)`` and ``coefficients`` ``(4, m - 1)``: the spline in the
    power form of :class:`scipy.interpolate.PPoly`.  So ``x_dot = x'(s) s_dot`` and
    ``x_ddot = x''(s) s_dot^2 + x'(s) s_ddot``.
    """

    t_knots: np.ndarray
    s_knots: np.ndarray
    s_dot_knots: np.ndarray
    breaks: np.ndarray
    coefficients: np.ndarray
    t_start: float = 0.0

    def __post_init__(self):
        for name in ("t_knots", "s_knots", "s_dot_knots", "breaks", "coefficients"):
            a = np.asarray(getattr(self, name), dtype=float)
            if not np.isfinite(a).all():
                raise ProfileError(f"{name} must be finite", key=name)
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        t, s = self.t_knots, self.s_knots
        if t.ndim != 1 or t.size < 2 or s.shape != t.shape or self.s_dot_knots.shape != t.shape or t[0] != 0 \
                or np.any(np.diff(t) <= 0):
            raise ProfileError("t_knots, s_knots, s_dot_knots must be equal-length (>= 2) and t_knots increasing "
                               "from 0", key="t_knots")
        if self.coefficients.shape != (4, self.breaks.size - 1):
            raise ProfileError(f"coefficients have shape {self.coefficients.shape}; a cubic spline on "
                               f"{self.breaks.size} breaks needs (4, {self.breaks.size - 1})", key="coefficients")
        object.__setattr__(self, "t_start", float(self.t_start))

    def _stroke(self, s: np.ndarray, order: int) -> np.ndarray:
        j = np.clip(np.searchsorted(self.breaks, s, side="right") - 1, 0, self.breaks.size - 2)
        c, ds = self.coefficients[:, j], s - self.breaks[j]
        if order == 0:
            return ((c[0] * ds + c[1]) * ds + c[2]) * ds + c[3]
        if order == 1:
            return (3 * c[0] * ds + 2 * c[1]) * ds + c[2]
        return 6 * c[0] * ds + 2 * c[1]

    @property
    def start(self) -> float:
        return float(self._stroke(self.s_knots[:1], 0)[0])

    @property
    def end(self) -> float:
        return float(self._stroke(self.s_knots[-1:], 0)[0])

    @property
    def duration(self) -> float:
        return float(self.t_knots[-1])

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        tau = np.clip(np.asarray(t, dtype=float) - self.t_start, 0.0, self.duration)
        i = np.clip(np.searchsorted(self.t_knots, tau, side="right") - 1, 0, self.t_knots.size - 2)
        h = self.t_knots[i + 1] - self.t_knots[i]
        s_ddot = (self.s_dot_knots[i + 1] - self.s_dot_knots[i]) / h
        d = tau - self.t_knots[i]
        s_dot = self.s_dot_knots[i] + s_ddot * d
        s = np.minimum(self.s_knots[i] + self.s_dot_knots[i] * d + s_ddot * d**2 / 2, self.s_knots[-1])
        moving = (np.asarray(t) >= self.t_start) & (np.asarray(t) < self.t_start + self.duration)
        x1 = self._stroke(s, 1)
        return (self._stroke(s, 0), x1 * s_dot,
                np.where(moving, self._stroke(s, 2) * s_dot**2 + x1 * s_ddot, 0.0))


@dataclass(frozen=True)
class MoveSequence:
    """Rest-to-rest moves one after another: ``moves`` (:class:`Trapezoid` or :class:`PathMove`) in time order,
    each starting where the last ended.

    Before the first move the actuator holds ``moves[0].start``; between and after moves it holds.
    Used for planned setpoints (:mod:`~roadheader.plan`).
    """

    moves: tuple[Trapezoid | PathMove, ...]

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
