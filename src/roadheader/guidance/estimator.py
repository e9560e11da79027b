"""The machine's state at one time from its four actuator filters, and the head centre by forward kinematics.

The sensors are the actuators of a state file (:mod:`~roadheader.kinematics.forward`): the slew as ``H``
(mm, the rack) or ``theta1`` (rad), ``l_Y`` and ``l_S`` (mm), ``theta3`` (rad; optional: it moves no point of
the outline, and is 0 with rate 0 until its sensor speaks).  Each has its own
:class:`~roadheader.guidance.filter.Filters` row; :meth:`Estimator.at` predicts them all to one time and runs
the compiled kinematics on the preallocated :class:`~roadheader.kinematics.model.Data` of the machine with
O3 as its one pick (:func:`~roadheader.model.machine.centre_machine`) and no ``[limits]`` (the readings are
checked against them before they are filtered): O3, its velocity and the head's axis (the head link's local
z, inertial frame).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..compiled import jit
from ..errors import InputError, RoadheaderError
from ..kinematics.forward import forward_kinematics
from ..kinematics.layout import HEAD, L_S, L_Y, LOCAL_Z, THETA1, THETA3
from ..kinematics.model import Model, model_of
from ..model.machine import Limits, Machine, centre_machine
from .filter import _OX, OUT, Filters, FilterTuning, _predict

#: The filters' output columns (:data:`~roadheader.guidance.filter.OUT`), once: a layout's lookup is Python.
_X_OUT, _SD_OUT = OUT.slice("x"), OUT.slice("sd")
#: The sensors that must have spoken before there is an estimate (the slew's name is H or theta1).
REQUIRED = ("l_Y", "l_S")
#: The head's angle: estimated when streamed, else 0.
OPTIONAL = ("theta3",)
SLEWS = ("H", "theta1")


class State(NamedTuple):
    """The estimate at ``t`` (s): ``values`` ``(n, 3)`` position, rate, acceleration per sensor (its unit),
    ``sd`` ``(n, 3)`` their standard deviations, ``o3`` ``(3,)`` mm, ``v_o3`` ``(3,)`` mm/s and ``axis``
    ``(3,)`` (unit) in the machine frame, ``strokes`` (H, l_Y, l_S) mm.  (A named tuple: one is made for every
    estimate, in a fraction of a frozen dataclass's time.)"""

    t: float
    values: np.ndarray
    sd: np.ndarray
    o3: np.ndarray
    v_o3: np.ndarray
    axis: np.ndarray
    strokes: tuple[float, float, float]


class Estimator:
    """The filters of ``machine``'s sensors (``slew`` is ``"H"`` or ``"theta1"``) and its kinematics buffers."""

    def __init__(self, machine: Machine, tuning: dict[str, FilterTuning], slew: str = "H"):
        if slew not in SLEWS:
            raise InputError(f"slew must be one of {', '.join(SLEWS)}, got {slew!r}", key="slew")
        self.slew, self.rho = slew, machine.geometry.pinion_radius
        self.names = (slew, *REQUIRED, *OPTIONAL)
        self.filters = Filters(self.names, tuning)
        # Without [limits]: a stroke read at its end stop may be estimated a little beyond it (noise); the
        # service checks the readings against the limits (with a margin) before they reach a filter.
        self.model = Model(centre_machine(machine).replace(limits=Limits()))
        self.data = self.model.create_data(1)
        self._rows = ((0, THETA1, 1.0 / self.rho if slew == "H" else 1.0), (1, L_Y, 1.0), (2, L_S, 1.0),
                      (3, THETA3, 1.0))
        # the same as one array for the compiled call of at(): per filter its first row of the kernel's states
        # and the factor from the sensor's unit to the kernel's
        self._spec = np.array([(row, scale) for _, row, scale in self._rows], dtype=np.float64)
        self._warm_up(machine, tuning)

    def _warm_up(self, machine: Machine, tuning: dict[str, FilterTuning]) -> None:
        """Compile (or load from numba's cache) the filter and the kinematics now, not on the first sample: a
        state in the middle of the strokes through a scratch filter."""
        scratch = Filters(self.names, tuning)
        lo, hi = model_of(machine).state_range["theta1"]
        for i, row, scale in self._rows:
            middle = (lo[row, 0] + hi[row, 0]) / 2 if np.isfinite(lo[row, 0] + hi[row, 0]) else 0.0
            scratch.update(i, 0.0, middle / scale)
            scratch.update(i, 0.01, middle / scale)
        _predict_states(scratch.state, 0.02, 1.0, scratch.out, self._spec, self.data.states)
        try:
            forward_kinematics(self.model, self.data)
        except RoadheaderError:          # a machine whose middle strokes do not assemble: compiled all the same
            pass

    def ready(self) -> list[str]:
        """The required sensors not heard from yet (empty when an estimate can be made)."""
        return [k for k in self.names[:3] if np.isnan(self.filters.t[self.filters.row[k]])]

    def at(self, t: float, horizon: float) -> State:
        """The state at ``t`` (s), each filter's mean carried at most ``horizon`` s past its last sample.
        Raises the kinematics' typed error for a state it rejects (unreachable, beyond the limits)."""
        f = self.filters
        _predict_states(f.state, t, horizon, f.out, self._spec, self.data.states)
        forward_kinematics(self.model, self.data)
        out = f.out.copy()                                # one copy: values and sd are views of it
        x, p = out[:, _X_OUT], out[:, _OX].tolist()
        return State(t, x, out[:, _SD_OUT], self.data.position[0, 0].copy(),
                     self.data.velocity[0, 0].copy(), self.data.links[0, HEAD, LOCAL_Z].copy(),
                     (p[0] if self.slew == "H" else p[0] * self.rho, p[1], p[2]))


@jit()
def _predict_states(s, t, horizon, out, spec, states):
    """The filters' ``state`` predicted to ``t`` (:meth:`Filters.predict
    <roadheader.guidance.filter.Filters.predict>`) into ``out`` (:data:`~roadheader.guidance.filter.OUT`), and
    each filter's position, rate and acceleration times ``spec[i, 1]`` into rows ``spec[i, 0]..spec[i, 0] + 2``
    of the kinematics' ``states`` (column 0).  The head angle (filter 3) before its first sample is 0, not
    turning, and certain (it moves no point of the outline)."""
    _predict(s, t, horizon, out)
    if np.isnan(out[3, _OX]):
        out[3, :] = 0.0
    for i in range(spec.shape[0]):
        row, scale = int(spec[i, 0]), spec[i, 1]
        for j in range(3):
            states[row + j, 0] = out[i, _OX + j] * scale
