"""The feed governor: how fast the path is followed, so that the head motor works at its setpoint power, its
power's peaks stay clear of its pull-out, and the cylinders' loads within what the supply can hold.

It scales the path's progress (a time warp: the path's plan time advances by ``s dt`` per ``dt`` of machine time,
its geometry untouched) by the speed factor ``s`` in ``[s_min, 1]``, from what a machine measures
(:class:`~roadheader.control.interface.Reading`): the head motor's power ``P_motor`` (kW), the cylinders'
chamber pressures ``p_a_H`` ... ``p_b_S`` (MPa) and the forces ``F = p_a A_a - p_b A_b`` they give.

The head's picks meet the rock line by line: on transverse-72 (3 starts, 40 rpm) the cutting power pulses at 2 Hz
between nothing and 3 to 5 times its mean, and the stiff induction motor (its slip's time constant with the drive's
inertia a few ms) passes the pulses on.  What the motor's rating bounds is its heating, the mean power over many
such pulses (IEC 60034-1: the rated output is a continuous, S1, rating; its section 9.4 asks an induction motor to
carry 1.6 times its rated torque for 15 s), and what stalls it is a pulse beyond its pull-out torque.  So the
governor holds, over the last ``window`` turns of the head (at its rated speed; by default one line period, a
``1 / starts`` turn, the pulses' own: a moving mean over it takes out the lacing's pulses and their harmonics, and
lags a sixth of a turn)::

    P_m   the mean motor power                   at P_set = power x the installed power at the head
    P_pk  the largest power (low-passed over tau)  under P_peak = peak x the motor's pull-out power at the head
    f_pk  the largest cylinder load                under load

``f`` a cylinder's force over its stall force in that direction (``p_s A_a - p_t A_b`` extending, ``p_s A_b - p_t
A_a`` retracting, ``p_s`` the supply's setting): a valve holds a stroke against its load only while the load is
below the stall force (its metering edges need a pressure drop to pass oil), and a rock force beyond it pushes the
boom off its path.

With the demand ratio ``r = min(P_set / P_m, P_peak / P_pk, load / f_pk)`` the factor follows ``d ln s / dt = k ln
min(r, 4)``: an integral controller on ln s (the cut's load is about proportional to the feed, so ``r ~ s_needed /
s`` and ln s approaches ln s_needed with the time constant ``1 / k`` whatever the feed, from afar as near; ``k``
under the inverse of the loop's lag, the window's half and the line of picks the cut's load follows the feed by).
Hard limits cut ``s`` at once by their ratio (the load then falls about to the limit in one step): the low-passed
power above the pull-out power, a chamber above its limit (the lift's ``cylinder_pressure``, the relief elsewhere),
and a full window's mean above the installed power (by ``P_set / P_m``; the window is emptied, so the next such cut
waits for a window that saw this one's effect).  A new kind of feed (:meth:`Governor.restart`) empties the window
too: the sump's load says nothing of the traverse's.

The forecast (``lookahead`` s > 0): with the path's removal rates ``q(tau)`` (mm^3 per s of path
time, :mod:`~roadheader.control.removal`: the head's envelope swept along the path against the face, what the plan
and the guidance scan give), the window's mean power over the removal the factor asked, ``P_m / mean(s q)``, is the
rock's specific energy as measured, and ``P_ahead = P_m s q_ahead / mean(s q)`` (``q_ahead`` the largest ``q`` over
the next ``s lookahead`` s of path, within the same kind of feed) the window's mean power the path asks ahead at the
present factor.  It stands for ``P_m`` in the ratio (never below it), and a forecast above the installed power cuts
``s`` at once by ``P_set / P_ahead``: the governor slows before the head's engagement grows, not a window after.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import checks
from ..errors import InputError
from ..model.machine import Machine
from .interface import PRESSURES, Reading
from .removal import RemovalProfile
from .servo import stall_forces


@dataclass(frozen=True)
class GovernorOptions:
    """``[control.governor]``: ``power`` the mean power's setpoint as a fraction of the installed power at the head
    (0.8: the margin a constant-power controller keeps below the rating, so that the mean's excursions as the head
    meets more or less rock stay under it); ``peak`` the largest power's as a fraction of the motor's pull-out power
    at the head (``motor_breakdown`` x the installed; 0.7: the pulse that comes before the loop acts has room);
    ``load`` the cylinders' largest load as a fraction of their stall force (module docstring; 0.9); ``window``
    the head's turns the mean and the peaks are taken over (None: a line period, ``1 / starts`` turn); ``gain``
    ``k`` (1/s, 0.8: with the window's lag of half its span and the cut's of a line period, 0.75 s on
    transverse-72 at 40 rpm, the loop keeps ~55 deg of phase margin); ``tau`` s the power's low-pass for its peaks
    (0.05: several pick impacts, well under a pulse of the lacing); ``s_min`` the smallest factor (0.01: the
    feed never quite stops for the load, so that the loop can see the load fall); ``s_restart`` the factor a new
    kind of feed (the traverse after the sump) starts from at most (0.5: the sump's factor says nothing of the
    traverse's load; measured on transverse-72's test traverse, 0.1 took 5 s to climb back in sandstone-60, the
    power not falling with the feed at first as the sump's last millimetres are still being cut, and 1.0 entered
    limestone-100 without a stall, the hard cuts catching the entry); ``lookahead`` s of machine time, the forecast's
    horizon (module docstring; 0: none).  Measured on the test traverse (tests/test_control.py, 60 mm sump at 10
    mm/s, 300 mm slew), 0 -> 0.5 s: limestone-100's time over the installed power (turn mean) 0.69 -> 0 s, its cycle
    29.6 -> 33.4 s, its mean power while cutting 67 -> 62.5 %, its lift pressure peak 25.0 -> 22.7 MPa; sandstone-60
    0 -> 0 s, 18.0 -> 18.3 s, 56 %.  Longer horizons are faster in limestone-100 (1.25 s: 30.5 s, 66 %) but its lift
    then rings to 24.6-25.5 MPa and 40-58 mm of tracking error (docs/guides/control.md).  The specific energy
    measured in the sump (thin chips: 3.3-3.8 times the traverse's in the plant) overstates the traverse's, so the
    forecast does not look across the sump's end (the removal profile's break)."""

    power: float = 0.8
    peak: float = 0.7
    load: float = 0.9
    window: float | None = None
    gain: float = 0.8
    tau: float = 0.05
    s_min: float = 0.01
    s_restart: float = 0.5
    lookahead: float = 0.5

    def __post_init__(self):
        if self.window is not None:
            object.__setattr__(self, "window", checks.real(self.window, "control.governor.window", unit="turns",
                                                           lo=0.01, hi=20.0))
        for name, lo, hi in (("power", 0.05, 1.0), ("peak", 0.05, 1.0), ("load", 0.05, 1.0), ("gain", 1e-3, 100.0),
                             ("tau", 0.0, 10.0), ("s_min", 1e-4, 1.0), ("s_restart", 1e-4, 1.0),
                             ("lookahead", 0.0, 100.0)):
            object.__setattr__(self, name, checks.real(getattr(self, name), f"control.governor.{name}", unit="",
                                                       lo=lo, hi=hi))


def window_samples(machine: Machine, window: float | None, period: float) -> int:
    """Samples of ``period`` s in ``window`` turns (None: ``1 / starts``) of ``machine``'s head at its rated (lowest)
    speed."""
    turns = 1.0 / machine.head.starts if window is None else window
    return max(1, int(round(turns * machine.actuators.drives.turn_time / period)))


class Governor:
    """The speed factor of ``machine`` (module docstring), stepped once per controller period ``period`` s."""

    def __init__(self, machine: Machine, options: GovernorOptions, period: float, areas: np.ndarray,
                 removal: RemovalProfile | None = None):
        """``areas`` ``(3, 2)`` mm^2: the cap and rod sides of slew, lift and sleeve (:class:`~roadheader.control.
        servo.Servo`); ``removal`` the path's removal rates (:mod:`~roadheader.control.removal`; None: no
        forecast)."""
        drives = machine.actuators.drives
        if drives.power_at_head is None or not drives.head_speeds:
            raise InputError(f"machine {machine.name!r} has no [drives] head_power and head_speeds: the governor "
                             "holds the head's power at a fraction of it over the head's turns", key="head_power")
        hyd = machine.actuators.hydraulics
        self.options, self.period = options, period
        self.installed = float(drives.power_at_head)
        # per chamber (p_a_H, p_b_H, p_a_Y, ..., p_b_S) its limit: the lift's rating, the relief elsewhere
        self.p_limit = np.full(6, float(hyd.relief_pressure))
        self.p_limit[2:4] = float(drives.cylinder_pressure or hyd.relief_pressure)
        self.pullout = float(drives.motor_breakdown) * self.installed
        self.P_set, self.P_peak = options.power * self.installed, options.peak * self.pullout
        # as the servo's no-load gains take them: the supply held to the relief's setting
        self.stall = stall_forces(min(float(hyd.supply_pressure), float(hyd.relief_pressure)),
                                  float(hyd.tank_pressure), areas[:, 0], areas[:, 1])
        self.s, self.P_f = 1.0, 0.0
        self._a = 1.0 - np.exp(-period / options.tau) if options.tau > 0 else 1.0
        n = window_samples(machine, options.window, period)
        self._P, self._Pf, self._p = np.zeros(n), np.zeros(n), np.zeros(n)   # the window's samples, a ring
        # (_p: the largest of the cylinders' loads; _Q: the removal rate the speed factor asked, s q)
        self._Q = np.zeros(n)
        self._i, self._n = 0, 0
        self.removal = removal

    def restart(self) -> None:
        """A new kind of feed begins: from at most ``s_restart``, the window emptied."""
        self.s = min(self.s, self.options.s_restart)
        self._i = self._n = 0

    def forecast(self, tau: float, P_m: float, w: slice) -> float:
        """The window's mean power (kW) the path asks ahead of path time ``tau`` at the present factor: the largest
        removal rate within the next ``lookahead`` s at ``s``, ``q_ahead``, times the rock's specific energy as
        measured over the window, ``P_m / mean(s q)`` (module docstring); ``P_m`` when the window saw no removal."""
        done = self._Q[w].mean()
        if done <= 0.0:
            return P_m
        return P_m * self.s * self.removal.peak(tau, tau + self.s * self.options.lookahead) / done

    def update(self, reading: Reading, force: np.ndarray, tau: float | None = None) -> float:
        """The speed factor for the next period, from ``reading``, the cylinders' forces ``force`` ``(3,)`` N
        (:meth:`~roadheader.control.servo.Servo.forces` of it) and the path time ``tau`` s of the setpoint (for the
        forecast of the load, with a ``removal`` profile)."""
        v, o = reading.values, self.options
        self.P_f += self._a * (v["P_motor"] - self.P_f)
        p = np.array([v[k] for k in PRESSURES])
        i = self._i
        load = np.where(force >= 0, force / self.stall[:, 0], -force / self.stall[:, 1]).max()
        forecast = self.removal is not None and tau is not None
        self._P[i], self._Pf[i], self._p[i] = v["P_motor"], self.P_f, load
        self._Q[i] = self.s * self.removal.at(tau) if forecast else 0.0
        self._i, self._n = (i + 1) % self._P.size, min(self._n + 1, self._P.size)
        w = slice(0, self._n)
        P_m = self._P[w].mean()
        P_ahead = max(self.forecast(tau, P_m, w), P_m) if forecast else P_m
        r = min(self.P_set / max(P_ahead, 1e-9), self.P_peak / max(self._Pf[w].max(), 1e-9),
                o.load / max(self._p[w].max(), 1e-9))
        over = min(self.pullout / max(self.P_f, 1e-9), (self.p_limit / np.maximum(p, 1e-9)).min())
        if self._n == self._P.size and P_m > self.installed:
            over = min(over, self.P_set / P_m)
            self._i = self._n = 0
        elif self._n == self._P.size and P_ahead > self.installed:     # the path ahead asks more than the motor has
            over = min(over, self.P_set / P_ahead)
        if over < 1.0:
            self.s *= over
        else:
            self.s *= np.exp(o.gain * np.log(min(r, 4.0)) * self.period)
        self.s = float(min(max(self.s, o.s_min), 1.0))
        return self.s
