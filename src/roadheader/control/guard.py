"""The profile guard: the head's clearance to the design section, as the guidance estimator sees it from the
machine's stroke sensors, slows and stops the feed before the design line.

Sensors (:class:`SensorModel`, ``[sensors]``): each stroke (H, l_Y, l_S, mm) is read ``delay`` s late, with white
Gaussian noise of ``noise`` mm standard deviation, quantized to ``quantum`` mm -- the samples the guidance filters
(:class:`~roadheader.guidance.estimator.Estimator`, its default tuning) take; the estimate is predicted to the
present (so the filter's rate bridges the delay), and its O3 and head axis give the clearance
(:class:`~roadheader.guidance.clearance.SectionClearance`, mm, < 0 beyond the line).

The guard limits the speed factor ``s`` of the path (:meth:`Guard.limit`) by a braking-distance law: a clearance
``d`` mm above its limit, approached at ``v`` mm/s, can be stopped after a dead time ``T`` s at the deceleration
``a`` mm/s^2 (``decel``) when ``v T + v^2 / (2 a) <= d``, so the fastest approach allowed is

    v_max(d, T) = a (sqrt(T^2 + 2 d / a) - T)            (0 for d <= 0)

and with ``w`` (mm per s of path time) the rate at which the path's setpoint approaches the line (its clearance,
exact kinematics, at ``tau`` and ``probe`` s of path time later), ``s <= v_max / w``:

- the setpoint: ``d = c_ref - margin``, ``T = period`` (the step the factor takes effect over) -- the servo's
  setpoint itself stops ``margin`` mm inside the line, decelerating at ``a`` (its rate, the servo's feedforward,
  falls as a ramp, not a step);
- the head: ``d = c - stop`` with ``c`` the estimated clearance, ``T = delay + lag`` (the sensors' delay and the
  time the head takes to follow its setpoint) -- a head ahead of its setpoint (overshoot, a load pushing it) stops
  the feed before its own estimated clearance reaches ``stop``; once it has, the feed stays stopped until the
  head's clearance is ``resume`` mm above ``stop`` (hysteresis: the noise of the estimate toggles no feed).

A head past ``stop`` (its estimate) also moves the servo's setpoint (:meth:`Guard.clamp`): inside by ``pull``
times the excursion, along the gradient of the setpoint's clearance in the strokes, and the servo's integral is
cleared on the strokes where it pushes towards the line -- under a load (the rock pressing the head off the line)
the integral takes up the load, and when the load goes (the picks break out) it throws the head past its
setpoint; the feed's stop does not bring it back, the servo must.

A path moving away from the line or along it (``w <= 0``) is not limited.  ``s`` rises by at most ``period /
ramp`` per period (a stopped feed restarts as a ramp): a guard that switches the feed between 0 and 1 steps the
slew's feedforward by the path's whole rate each time, and the slew's lightly damped hydraulic mode (about 4 Hz on
transverse-72) then rang with a growing amplitude into the line -- the limit cycle of the guard that stopped on
a clearance predicted at its rate of approach (docs/guides/control.md).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from .. import checks
from ..errors import InputError
from ..guidance.clearance import SectionClearance
from ..guidance.estimator import Estimator
from ..guidance.filter import DEFAULT_TUNING
from ..guidance.pose import Pose
from ..kinematics.forward import forward_kinematics
from ..kinematics.layout import HEAD, L_S, L_Y, LOCAL_Z, THETA1
from ..model.machine import Machine
from ..planning.section import Section
from .interface import Reading

#: The strokes the guard reads, as the estimator names its sensors.
STROKES = ("H", "l_Y", "l_S")
#: The strokes' step (mm) of the central differences of the setpoint's clearance (:meth:`Guard.clamp`): well
#: above the clearance's float rounding, well below the clearance's curvature (the head's tip circles, 100s of mm).
GRADIENT_STEP = 0.5


@dataclass(frozen=True)
class SensorModel:
    """``[sensors]``: ``noise`` mm (standard deviation; 0.2, the guidance filters' default ``r``: a stroke
    transducer on a vibrating boom), ``quantum`` mm (0.01: a 16-bit reading of a 600 mm stroke), ``delay`` s (0.02:
    a PLC's bus cycle and filter, assumed), ``seed`` of the noise."""

    noise: float = 0.2
    quantum: float = 0.01
    delay: float = 0.02
    seed: int = 0

    def __post_init__(self):
        for name, hi in (("noise", 100.0), ("quantum", 100.0), ("delay", 1.0)):
            object.__setattr__(self, name, checks.real(getattr(self, name), f"sensors.{name}", unit="mm" if name !=
                                                       "delay" else "s", lo=0.0, hi=hi))
        if not isinstance(self.seed, int) or isinstance(self.seed, bool):
            raise InputError(f"sensors.seed must be an integer, got {self.seed!r}", key="seed")


@dataclass(frozen=True)
class GuardOptions:
    """``[control.guard]`` (module docstring): ``standoff`` mm the plan's path keeps from the line (5: room for the stop
    and a few mm of tracking error under load); ``margin`` mm the setpoint stops inside the line (3: below the standoff,
    so a path along the line is not slowed; above ``stop`` by more than the head's overshoot of a stopping setpoint);
    ``stop`` mm of the head's estimated clearance (1: above the clearance's noise, about 0.3 mm with the default
    sensors); ``resume`` mm above ``stop`` the head must be before a feed it stopped restarts (1); ``decel`` mm/s^2 the
    deceleration of the approach to the line (100: a setpoint that decelerates at ``a`` and stops leaves the head, whose
    rate lags the setpoint's by ``a tau``, about ``a tau^2`` past it, tau about 0.12 s on transverse-72's slew: 1.4 mm,
    within ``margin - stop``; the plan's 37.5 mm/s slew moves the head about 125 mm/s towards a wall, stopped in 1.25 s
    and 78 mm); ``lag`` s the head takes to follow its setpoint's stop beyond the sensors' delay (0.1: the valve's lag
    and the servo with its rate feedforward); ``ramp`` s the guard's factor takes at least to rise from 0 to 1 (0.5: the
    servo's time constant 1 / kp); ``probe`` s of path time over which the setpoint's rate of approach is taken (0.05:
    the plan's samples); ``pull`` the fraction of a head's estimated excursion past ``stop`` by which the setpoint is
    moved inside (0.5: the servo's gain in that direction 1.5 times its own, within the loops' stability margins,
    :func:`~roadheader.control.servo.check_gains`).  Chosen, not measured."""

    standoff: float = 5.0
    margin: float = 3.0
    stop: float = 1.0
    resume: float = 1.0
    decel: float = 100.0
    lag: float = 0.1
    ramp: float = 0.5
    probe: float = 0.05
    pull: float = 0.5

    def __post_init__(self):
        for name, unit, lo, hi in (("standoff", "mm", -100.0, 1000.0), ("margin", "mm", -100.0, 1000.0),
                                   ("stop", "mm", -100.0, 1000.0), ("resume", "mm", 0.0, 1000.0),
                                   ("decel", "mm/s^2", 1.0, 1e5), ("lag", "s", 0.0, 10.0), ("ramp", "s", 0.0, 100.0),
                                   ("probe", "s", 1e-3, 10.0), ("pull", "", 0.0, 1.0)):
            object.__setattr__(self, name, checks.real(getattr(self, name), f"control.guard.{name}", unit=unit, lo=lo,
                                                       hi=hi))
        if self.margin > self.standoff:
            raise InputError(f"control.guard.margin = {self.margin:g} mm must not exceed standoff = "
                             f"{self.standoff:g} mm (the setpoint would stop short of the plan's path)", key="margin")


def braking_speed(d: float, T: float, a: float) -> float:
    """The fastest approach (mm/s) that stops within ``d`` mm after ``T`` s of dead time at ``a`` mm/s^2 (module
    docstring): the root of ``v T + v^2 / (2 a) = d``, 0 for ``d <= 0``."""
    return a * (np.sqrt(T * T + 2.0 * d / a) - T) if d > 0.0 else 0.0


class Guard:
    """The clearance of ``machine``'s head to ``section`` placed at ``pose``, from simulated sensor samples, and
    the guard's limit on the speed factor, stepped once per controller ``period`` s."""

    def __init__(self, machine: Machine, section: Section, pose: Pose, options: GuardOptions, sensors: SensorModel,
                 period: float = 0.01):
        self.options, self.sensors, self.pose, self.period = options, sensors, pose, float(period)
        self.estimator = Estimator(machine, {k: DEFAULT_TUNING[k] for k in (*STROKES, "theta3")}
                                   | {k: _tuned(DEFAULT_TUNING[k], sensors.noise) for k in STROKES})
        self.clearance = SectionClearance(machine, section)
        self.rng = np.random.default_rng(sensors.seed)
        self._late: deque[Reading] = deque()
        self.c, self.c_ref, self.s = np.inf, np.inf, 0.0
        self.held = False
        self._data = {}                  # the kinematics' buffers of reference(), by the number of setpoints
        self._rho = machine.geometry.pinion_radius

    def sample(self, reading: Reading) -> np.ndarray | None:
        """The strokes ``(3,)`` mm the sensors deliver at ``reading.t``: the reading ``delay`` s old, noisy and
        quantized (None until the first one is that old)."""
        self._late.append(reading)
        while len(self._late) > 1 and self._late[1].t <= reading.t - self.sensors.delay + 1e-9:
            self._late.popleft()
        old = self._late[0]
        if old.t > reading.t - self.sensors.delay + 1e-9:
            return None
        z = np.array([old.values[k] for k in STROKES]) + self.sensors.noise * self.rng.standard_normal(3)
        q = self.sensors.quantum
        return np.round(z / q) * q if q > 0 else z

    def update(self, reading: Reading) -> float:
        """The head's clearance (mm) estimated at ``reading.t`` from the sensors' sample (:attr:`c`; inf until the
        first sample is ``delay`` s old)."""
        z = self.sample(reading)
        if z is None:
            return self.c
        t_sample = reading.t - self.sensors.delay
        self.estimator.filters.update_rows(t_sample, z)
        state = self.estimator.at(reading.t, horizon=max(2 * self.sensors.delay, 0.05))
        self.c = self.clearance(state.o3, state.axis, self.pose, state.strokes).clearance_mm
        return self.c

    def reference(self, strokes: np.ndarray):
        """The clearances ``(n,)`` mm of the setpoints ``strokes`` ``(n, 3)`` mm (H, l_Y, l_S), exact kinematics
        in one compiled call for the n (a period's setpoints go together); of one setpoint ``(3,)``, a float."""
        if strokes.ndim == 1:
            return float(self.reference(strokes[None])[0])
        n = strokes.shape[0]
        data = self._data.get(n) or self._data.setdefault(n, self.estimator.model.create_data(n))
        states = data.states
        states[:] = 0.0
        states[THETA1], states[L_Y], states[L_S] = strokes[:, 0] / self._rho, strokes[:, 1], strokes[:, 2]
        forward_kinematics(self.estimator.model, data)
        axes = np.ascontiguousarray(data.links[:, HEAD, LOCAL_Z])          # the head's axes, as the estimator's
        return np.array([self.clearance(data.position[i, 0], axes[i], self.pose, tuple(strokes[i])).clearance_mm
                         for i in range(n)])

    def limit(self, reading: Reading, path, tau: float, ref: np.ndarray | None = None) -> float:
        """The guard's limit on the speed factor (module docstring) for the period after ``reading``, the path
        (``path.at(tau)`` its setpoints ``(3,)`` mm first) at ``tau`` s of its own time, ``ref`` its setpoints
        ``(3,)`` mm there when the caller has them (the cycle evaluates the path once per period); :attr:`c` the
        head's clearance estimated, :attr:`c_ref` the setpoint's (mm)."""
        o = self.options
        c = self.update(reading)
        if c == np.inf:
            self.s = 0.0                     # no estimate yet: no feed
            return 0.0
        ref = path.at(tau)[0] if ref is None else ref
        self.c_ref, c_probe = self.reference(np.stack([ref, path.at(tau + o.probe)[0]])).tolist()
        w = (self.c_ref - c_probe) / o.probe
        if self.held and c > o.stop + o.resume:
            self.held = False
        if w <= 0.0:
            s = 1.0                          # moving away from the line, or along it
        else:
            v_ref = braking_speed(self.c_ref - o.margin, self.period, o.decel)
            v_head = braking_speed(c - o.stop, self.sensors.delay + o.lag, o.decel)
            if v_head == 0.0:
                self.held = True
            s = 0.0 if self.held else min(v_ref, v_head) / w
        ramp = self.period / o.ramp if o.ramp > 0 else np.inf
        self.s = float(min(s, self.s + ramp, 1.0))
        return self.s

    def clamp(self, ref: np.ndarray, integral: np.ndarray, ki) -> np.ndarray:
        """The servo's setpoint ``ref`` ``(3,)`` mm (H, l_Y, l_S) as the guard gives it (module docstring): while
        the head's estimated clearance :attr:`c` is below ``stop``, moved inside by ``pull`` times the excursion
        (along the setpoint clearance's gradient in the strokes, central differences of :meth:`reference`), and the
        servo's ``integral`` ``(3,)`` (mm s; gains ``ki`` ``(3,)`` 1/s^2) cleared where it pushes the head
        beyond the line -- in place (the load it held is gone; what it carried is the excursion)."""
        o = self.options
        if not self.c < o.stop:
            return ref
        h = GRADIENT_STEP
        c = self.reference(np.concatenate([ref + h * np.eye(3), ref - h * np.eye(3)]))
        grad = (c[:3] - c[3:]) / (2 * h)
        norm = float(grad @ grad)
        if norm == 0.0:
            return ref
        integral[grad * np.asarray(ki) * integral < 0.0] = 0.0
        return ref + o.pull * (o.stop - self.c) * grad / norm


def _tuned(tuning, noise: float):
    """The filter ``tuning`` with the sensors' ``noise`` (a filter told the noise it sees)."""
    return replace(tuning, r=max(noise, 1e-3))
