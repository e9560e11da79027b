"""A Kalman filter per actuator: position, rate and acceleration from noisy samples at irregular times.

Model (per actuator, in its own unit u: mm or rad): the state ``x = (p, v, a)`` moves with a constant
acceleration between samples, driven by white jerk of spectral density ``q`` (u^2/s^5):

    x(t + dt) = F x(t) + w,   F = [[1, dt, dt^2/2], [0, 1, dt], [0, 0, 1]],
    Q = cov(w) = q [[dt^5/20, dt^4/8, dt^3/6], [dt^4/8, dt^3/3, dt^2/2], [dt^3/6, dt^2/2, dt]]

(the discretised white-jerk model, Bar-Shalom, Li & Kirubarajan, *Estimation with Applications to Tracking
and Navigation*, 2001, section 6.2.3); a sample measures ``p`` with noise of standard deviation ``r`` (u).
Each sample is a predict over its own ``dt`` since that actuator's previous sample, then the standard update
(Joseph form, which keeps ``P`` symmetric positive definite in float64).  The estimate at a common time
``t`` is each filter's prediction to ``t`` (not stored): its covariance grows with the time since the last
sample (as dt^5 in position), which is how a sensor that stops shows.

A first sample starts the filter at ``(p, 0, 0)`` with the covariance ``diag(r^2, rate_sd^2,
accel_sd^2)``.  :class:`FilterTuning` holds ``q``, ``r`` and those two; :data:`DEFAULT_TUNING` the values
used when neither the machine nor a guidance file gives them.  All filters of a machine share one array
(:data:`ROW`), so that one compiled call predicts them all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import checks
from ..compiled import Layout, jit
from ..errors import InputError


@dataclass(frozen=True)
class FilterTuning:
    """One actuator's filter (unit u of its sensor, mm or rad): ``r`` the sensor's noise (standard deviation,
    u), ``q`` the white-jerk spectral density (u^2/s^5: larger follows sharper changes of acceleration and
    passes more noise), ``rate_sd`` and ``accel_sd`` the initial uncertainty of the rate (u/s) and the
    acceleration (u/s^2)."""

    r: float
    q: float
    rate_sd: float
    accel_sd: float

    def __post_init__(self):
        for k, unit in (("r", "u"), ("q", "u^2/s^5"), ("rate_sd", "u/s"), ("accel_sd", "u/s^2")):
            object.__setattr__(self, k, checks.real(getattr(self, k), k, unit=unit, lo=0.0, lo_open=True,
                                                    hi=1e12))


#: Defaults (assumed, not measured: override them in a guidance file, ``[filter.NAME]``).  Strokes: 0.2 mm
#: noise (a magnetostrictive or draw-wire transducer on a vibrating boom: the resolution of such sensors is
#: 0.001-0.01 mm, the noise of the reading is the machine's) and a jerk density of 500 mm^2/s^5, chosen on the
#: tests' replayed runs at 100 Hz (slews to 80 mm/s, twice the paper's planning limit): 50 lags a fast slew by
#: up to 0.5 mm of stroke, 5000 passes 40 % more noise; rates to 200 mm/s and accelerations to 100 mm/s^2 at
#: the start.  The slew angle theta1 as the rack over rho = 1500 mm; the head angle theta3 from an encoder of
#: 1e-3 rad.
DEFAULT_TUNING = {
    "H": FilterTuning(r=0.2, q=500.0, rate_sd=200.0, accel_sd=100.0),
    "l_Y": FilterTuning(r=0.2, q=500.0, rate_sd=200.0, accel_sd=100.0),
    "l_S": FilterTuning(r=0.2, q=500.0, rate_sd=200.0, accel_sd=100.0),
    "theta1": FilterTuning(r=0.2 / 1500, q=500.0 / 1500**2, rate_sd=200.0 / 1500, accel_sd=100.0 / 1500),
    "theta3": FilterTuning(r=1e-3, q=1.0, rate_sd=10.0, accel_sd=10.0),
}


#: One filter's row of :attr:`Filters.state`: its state ``x`` (p, v, a), its covariance ``P`` (row-major 3 x 3),
#: the time ``t`` of its last sample (NaN before the first), its initial variances ``p0`` and its ``q`` and ``r``.
#: All filters in one array, so that a compiled call takes one array, not six: numba's unboxing of each array
#: argument costs more than the 3 x 3 update itself, and the update runs for every sample.
ROW = Layout(("x", 3), ("P", 9), ("t", 1), ("p0", 3), ("q", 1), ("r", 1))
_X, _P, _T, _P0, _Q, _R = ROW.offsets
#: :meth:`Filters.predict`'s output row: the predicted state and its standard deviations.
OUT = Layout(("x", 3), ("sd", 3))
_OX, _OSD = OUT.offsets


class Filters:
    """The Kalman filters of ``names`` (module docstring), one row each of ``state`` ``(n, ROW.size)``
    (:data:`ROW`), with views of its fields: ``x`` ``(n, 3)``, ``P`` ``(n, 3, 3)``, ``t`` ``(n,)`` s the time of
    each one's last sample (NaN before the first), ``p0`` ``(n, 3)``, ``q`` and ``r`` ``(n,)``."""

    def __init__(self, names: tuple[str, ...], tuning: dict[str, FilterTuning]):
        missing = [k for k in names if k not in tuning]
        if missing:
            raise InputError(f"no filter tuning for {', '.join(missing)}", key="filter")
        self.names = tuple(names)
        self.row = {k: i for i, k in enumerate(self.names)}
        n = len(self.names)
        tune = [tuning[k] for k in self.names]
        self.state = np.zeros((n, ROW.size))
        self.x, self.t = self.state[:, ROW.slice("x")], self.state[:, _T]
        self.P = self.state[:, ROW.slice("P")].reshape(n, 3, 3)      # a view: the rows are C-contiguous
        self.p0, self.q, self.r = self.state[:, ROW.slice("p0")], self.state[:, _Q], self.state[:, _R]
        self.q[:] = [f.q for f in tune]
        self.r[:] = [f.r for f in tune]
        self.p0[:] = [[f.r**2, f.rate_sd**2, f.accel_sd**2] for f in tune]
        self.t[:] = np.nan
        self.out = np.zeros((n, OUT.size))
        self.out_x, self.out_sd = self.out[:, OUT.slice("x")], self.out[:, OUT.slice("sd")]

    def reset(self, i: int) -> None:
        """Forget filter ``i``: its next sample starts it again."""
        self.t[i] = np.nan

    def update(self, i: int, t: float, z: float) -> float:
        """Filter ``i`` predicted to ``t`` (s, after its last sample) and updated with the measurement ``z``;
        returns the innovation ``z - p_predicted`` (0 on a first sample).  One compiled call on the whole
        array (no per-sample views: this runs for every sample)."""
        return _update(self.state, i, t, z)

    def update_rows(self, t: float, z: np.ndarray) -> None:
        """Filters ``0 .. n-1`` updated (:meth:`update`) at ``t`` (s) with the measurements ``z`` ``(n,)``: a
        sample of several sensors at once, in one compiled call."""
        _update_rows(self.state, t, z)

    def predict(self, t: float, horizon: float) -> tuple[np.ndarray, np.ndarray]:
        """Every filter predicted to ``t`` (s): ``(n, 3)`` states and their standard deviations ``(n, 3)`` (views
        of a buffer reused call after call).  The mean is carried at most ``horizon`` s past a filter's last
        sample (beyond that it stays at the value there, the rate and acceleration the model gives there); the
        covariance grows with the whole time since."""
        _predict(self.state, t, horizon, self.out)
        return self.out_x, self.out_sd


@jit()
def _sandwich(A, P, out):
    """``A P A'`` of 3 x 3 matrices into ``out`` (loops: numba's ``@`` calls BLAS, whose call costs more than
    a 3 x 3 product)."""
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for k in range(3):
                acc += (A[i, 0] * P[0, k] + A[i, 1] * P[1, k] + A[i, 2] * P[2, k]) * A[j, k]
            out[i, j] = acc


@jit()
def _transition(s, i, dt, q, out_x, out_P):
    """Row ``i`` of the filters' ``state`` (:data:`ROW`) over ``dt``: ``F x`` and ``F P F' + Q`` into ``out_x``
    (3,) and ``out_P`` (3, 3), with F's zeros and ones left out of the products (no array is made: this runs
    twice per filter per estimate)."""
    h = 0.5 * dt * dt
    out_x[0] = s[i, _X] + dt * s[i, _X + 1] + h * s[i, _X + 2]
    out_x[1] = s[i, _X + 1] + dt * s[i, _X + 2]
    out_x[2] = s[i, _X + 2]
    for k in range(3):                     # F P, row by row, into out_P
        out_P[0, k] = s[i, _P + k] + dt * s[i, _P + 3 + k] + h * s[i, _P + 6 + k]
        out_P[1, k] = s[i, _P + 3 + k] + dt * s[i, _P + 6 + k]
        out_P[2, k] = s[i, _P + 6 + k]
    for r in range(3):                     # (F P) F', in place: each row's columns from its own old values
        a0, a1, a2 = out_P[r, 0], out_P[r, 1], out_P[r, 2]
        out_P[r, 0] = a0 + dt * a1 + h * a2
        out_P[r, 1] = a1 + dt * a2
        out_P[r, 2] = a2
    d2, d3 = dt * dt, dt * dt * dt
    out_P[0, 0] += q * d3 * d2 / 20
    out_P[0, 1] += q * d2 * d2 / 8
    out_P[0, 2] += q * d3 / 6
    out_P[1, 0] += q * d2 * d2 / 8
    out_P[1, 1] += q * d3 / 3
    out_P[1, 2] += q * d2 / 2
    out_P[2, 0] += q * d3 / 6
    out_P[2, 1] += q * d2 / 2
    out_P[2, 2] += q * dt


@jit()
def _update(s, i, t, z):
    """Row ``i`` of the filters' ``state`` (:data:`ROW`) to ``t`` with the measurement ``z``; a row with no
    sample yet (its ``t`` NaN) starts at ``(z, 0, 0)`` with the covariance ``diag(p0)``."""
    if np.isnan(s[i, _T]):
        s[i, _X], s[i, _X + 1], s[i, _X + 2] = z, 0.0, 0.0
        for j in range(9):
            s[i, _P + j] = 0.0
        for j in range(3):
            s[i, _P + 4 * j] = s[i, _P0 + j]
        s[i, _T] = t
        return 0.0
    xp, Pp, out = np.empty(3), np.empty((3, 3)), np.empty((3, 3))
    _transition(s, i, t - s[i, _T], s[i, _Q], xp, Pp)
    s[i, _T] = t
    innovation = z - xp[0]
    rr = s[i, _R] * s[i, _R]
    d = Pp[0, 0] + rr
    k = Pp[:, 0] / d
    IKH = np.eye(3)
    for j in range(3):
        s[i, _X + j] = xp[j] + k[j] * innovation
        IKH[j, 0] -= k[j]
    _sandwich(IKH, Pp, out)
    for a in range(3):                                         # Joseph form: + r^2 k k'
        for b in range(3):
            s[i, _P + 3 * a + b] = out[a, b] + rr * k[a] * k[b]
    return innovation


@jit()
def _update_rows(s, t, z):
    """Rows ``0 .. len(z) - 1`` of the filters' ``state`` to ``t`` with the measurements ``z`` (:func:`_update`)."""
    for i in range(z.shape[0]):
        _update(s, i, t, z[i])


@jit()
def _predict(s, t, horizon, out):
    """Every row of the filters' ``state`` (:data:`ROW`) predicted to ``t`` into ``out`` (:data:`OUT`): the mean
    over at most ``horizon`` s past its last sample, the standard deviations over the whole time since."""
    Pp = np.empty((3, 3))
    xp = np.empty(3)
    for i in range(s.shape[0]):
        if np.isnan(s[i, _T]):
            out[i, _OX:_OX + 3] = np.nan
            out[i, _OSD:_OSD + 3] = np.inf
            continue
        dt = max(t - s[i, _T], 0.0)
        _transition(s, i, min(dt, horizon), 0.0, xp, Pp)
        out[i, _OX:_OX + 3] = xp
        _transition(s, i, dt, s[i, _Q], xp, Pp)
        for j in range(3):
            out[i, _OSD + j] = math.sqrt(max(Pp[j, j], 0.0))
