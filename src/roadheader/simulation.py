"""Simulation: a scenario's actuator profiles on its time grid, through the forward kinematics.

Nothing is integrated: the actuator motions are given, so each time step is
independent (MODEL.md "Calculation flow") and the grid is evaluated in chunks of
whole arrays (a chunk is the unit of progress reporting).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .errors import RowError
from .kinematics import HEAD, LIFT, SLEEVE, SLEW_ANGLE, SLEW_RACK, ForwardResult, concatenate, forward
from .loop import Solver
from .machine import Machine
from .scenario import Scenario

#: States per chunk of :func:`simulate`; bounds the temporaries of one forward pass.
CHUNK_STATES = 20_000


def actuator_names(scenario: Scenario) -> tuple[str, ...]:
    """Actuator columns of a scenario's results: the slew triple (H... or theta1...), then l_Y, l_S, theta3 triples."""
    slew = SLEW_RACK if scenario.slew == "H" else SLEW_ANGLE
    return slew + LIFT + SLEEVE + HEAD


def actuator_states(scenario: Scenario, t) -> dict[str, np.ndarray]:
    """Position, rate and acceleration of every actuator at times ``t`` (s, ``(n_states,)``), by state name."""
    out = {}
    for triple in (SLEW_RACK if scenario.slew == "H" else SLEW_ANGLE, LIFT, SLEEVE, HEAD):
        for name, values in zip(triple, scenario.profiles[triple[0]].evaluate(t)):
            out[name] = values
    return out


@dataclass(frozen=True)
class Simulation:
    """A run: times ``t`` ``(n_states,)`` s, the actuator states by name ``(n_states,)``, and the kinematics."""

    machine: Machine
    scenario: Scenario
    t: np.ndarray
    actuators: dict[str, np.ndarray]
    result: ForwardResult


def simulate(
    machine: Machine,
    scenario: Scenario,
    *,
    solver: Solver = "closed-form",
    chunk_states: int = CHUNK_STATES,
    progress: Callable[[int], None] | None = None,
) -> Simulation:
    """Run ``scenario`` on ``machine``.

    ``progress(n)`` is called after each chunk with the number of states it held.
    A state the machine cannot take (unreachable or singular l_Y, a stroke outside
    ``[limits]``) raises the row-level error with its time in the message.
    """
    t = scenario.time_grid()
    actuators = actuator_states(scenario, t)
    parts = []
    for lo in range(0, t.size, chunk_states):
        chunk = {k: v[lo:lo + chunk_states] for k, v in actuators.items()}
        try:
            parts.append(forward(machine, chunk, solver=solver))
        except RowError as exc:
            i = lo + exc.index
            raise exc.relocated(f"{scenario.source}: at t = {t[i]:.10g} s: ", i) from None
        if progress is not None:
            progress(len(chunk["l_Y"]))
    return Simulation(machine, scenario, t, actuators, concatenate(parts))

