"""What a controller sees of the machine: the sensors a real machine has, and the valves it commands.

:class:`MachineLink` is the interface; :class:`PlantLink` implements it in process over a
:class:`~roadheader.dynamics.plant.Plant` (a twin over MQTT implements it over the wire).  Units as in every table:
mm, mm/s, rad, rad/s, MPa (gauge), kW, s.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from ..dynamics import hydraulic as hk
from ..dynamics.forward import MPA
from ..dynamics.plant import Plant
from ..model.units import MM

#: The sensor readings, by name (:class:`Reading`).
SENSORS = ("H", "l_Y", "l_S", "theta3", "H_dot", "l_Y_dot", "l_S_dot", "omega3", "p_a_H", "p_b_H", "p_a_Y",
           "p_b_Y", "p_a_S", "p_b_S", "p_s", "P_motor")
#: The cylinders' chamber pressures among them, cap then rod side of slew, lift and sleeve.
PRESSURES = tuple(f"p_{side}_{X}" for X in "HYS" for side in "ab")


@dataclass(frozen=True)
class Reading:
    """One sample of the machine's sensors at time ``t`` (s): ``values`` by :data:`SENSORS` name -- the strokes and
    their rates (mm, mm/s; the slew as its rack H), the head's angle and speed (rad, rad/s), the chamber and supply
    pressures (MPa gauge) and the head motor's power (kW, what its drive measures); ``stalled``: the motor's overload
    protection has stopped the machine."""

    t: float
    values: dict[str, float]
    stalled: bool = False


class MachineLink(ABC):
    """The machine as a controller reaches it (module docstring)."""

    #: Why the link stopped, once :meth:`command` has returned False for a lost link (None: it works, or the
    #: machine itself stopped: a stalled head, which :class:`Reading` says).
    message: str | None = None

    @abstractmethod
    def read(self) -> Reading:
        """The sensors now."""

    @abstractmethod
    def command(self, u, duration: float) -> bool:
        """Hold the valve commands ``u`` ``(3,)`` (slew, lift, sleeve; in [-1, 1]) for ``duration`` s of machine time;
        False once the machine has stopped (stalled, or the link is lost: then the valves are closed)."""

    def finish(self) -> None:
        """The cycle is over: close the valves and end the run (optional; by default nothing)."""


#: Where the plant's state ``x`` holds :data:`SENSORS` but the motor's power (the last, from its auxiliaries), and
#: the factor each is divided by to the sensor's unit.
_STATE = np.array([hk.Q0, hk.Q0 + 1, hk.Q0 + 2, hk.Q0 + 3, hk.V0, hk.V0 + 1, hk.V0 + 2, hk.V0 + 3,
                   *range(hk.P0, hk.P0 + 7)])
_UNIT = np.array([MM, MM, MM, 1.0, MM, MM, MM, 1.0, *[MPA] * 7])


class PlantLink(MachineLink):
    """A :class:`MachineLink` over a :class:`~roadheader.dynamics.plant.Plant` in this process (sensors exact: noise,
    quantization and delay are the sensor model's, applied by the controller's side)."""

    def __init__(self, plant: Plant):
        self.plant = plant

    def read(self) -> Reading:
        p = self.plant
        r = p.records
        values = (p.x[_STATE] / _UNIT).tolist()
        values.append(float(r.aux[r.n - 1, hk.AUX_POWER + hk.E_MOTOR] / 1e3))
        return Reading(p.t, dict(zip(SENSORS, values)), p.stalled is not None)

    def command(self, u, duration: float) -> bool:
        steps = max(1, int(round(duration / self.plant.dt)))
        return self.plant.step(np.asarray(u, dtype=float), steps=steps)

    def finish(self) -> None:
        """One last step with the valves closed that ends the run (the rock's last sweeps are counted)."""
        self.plant.step(np.zeros(3), steps=1, final=True)
