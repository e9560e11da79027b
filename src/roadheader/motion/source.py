"""Where the states of a run come from: one time-ordered source of actuator states, read in chunks.

Everything that consumes a run reads it from here: the kinematics
(:func:`~roadheader.motion.simulation.iter_chunks`), the cutting loads (:class:`~roadheader.cutting.loads.LoadsRun`)
and the dynamics job.  Two kinds:

- :class:`StateStream`, the interface: consecutive chunks of states (:class:`StateChunk`), in time order, and
  where a state is for an error message.  A live stream (guidance reading a machine's sensors) implements
  just this: its length is not known, and it can be read once.
- :class:`StateSource`, a finite run that can be read again and in any slice: a scenario's time grid (made chunk
  by chunk, so a run of any length streams), given times of a scenario, or logged state columns with their
  times ``t``.

States are by name (:data:`~roadheader.kinematics.forward.STATE_NAMES`: rad, mm, s); a column is one value per
state or one value for all (broadcast).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator, Mapping
from dataclasses import dataclass

import numpy as np

from .. import checks
from ..errors import InputError
from ..kinematics.forward import HEAD_STATES, LIFT, SLEEVE, SLEW_ANGLE, SLEW_RACK
from .scenario import Scenario


def actuator_states(scenario: Scenario, t) -> dict[str, np.ndarray]:
    """Position, rate and acceleration of every actuator at times ``t`` (s, ``(n_states,)``), by state name."""
    out = {}
    for triple in (SLEW_RACK if scenario.slew == "H" else SLEW_ANGLE, LIFT, SLEEVE, HEAD_STATES):
        for name, values in zip(triple, scenario.profiles[triple[0]].evaluate(t)):
            out[name] = values
    return out


def state_columns(t: np.ndarray, states: Mapping[str, object]) -> dict[str, np.ndarray]:
    """``t`` and the actuator states of consecutive states as columns ``(k,)`` (scalars broadcast): the input
    columns of the tables a run writes."""
    return {"t": t, **{k: np.broadcast_to(v, t.shape) for k, v in states.items()}}


@dataclass(frozen=True)
class StateChunk:
    """Consecutive states of a run: ``start``, the index of the first in the run; times ``t`` ``(k,)`` s; the
    actuator ``states`` by name, each ``(k,)``."""

    start: int
    t: np.ndarray
    states: dict[str, np.ndarray]


class StateStream(ABC):
    """Time-ordered states, read as consecutive chunks (the interface every reader of a run takes)."""

    #: What the states are called in messages (a file, a scenario, a stream).
    name: str

    @abstractmethod
    def chunks(self, size: int) -> Iterator[StateChunk]:
        """Consecutive chunks of at most ``size`` states (the last may be shorter), in time order."""

    @abstractmethod
    def where(self, i: int) -> str:
        """Where state ``i`` (of the run) is, as the start of an error message."""


class StateSource(StateStream):
    """A finite run of states (module docstring): a :class:`~roadheader.motion.scenario.Scenario` (its grid, or
    the times ``t`` if given), or a mapping of state columns with ``t`` (s, finite, strictly increasing).

    A mapping's columns are each one value per state (as many as ``t``) or one value for all; anything else is
    an :class:`~roadheader.errors.InputError` naming the column.
    """

    def __init__(self, states: Scenario | Mapping[str, object], name: str = "(states)", *, t=None):
        if isinstance(states, Scenario):
            self.scenario, self.columns, self.name = states, None, states.source
            self.t = None if t is None else _times(t)
            self.n_states = states.n_states if self.t is None else self.t.size
            return
        if not isinstance(states, Mapping) or "t" not in states:
            raise InputError("states must be a Scenario or a mapping of state columns with 't' (s): a run is "
                             "read in the order of t", key="states")
        self.scenario, self.name = None, name
        self.t = _times(states["t"])
        bad = np.flatnonzero(np.diff(self.t) <= 0)
        if bad.size:
            i = int(bad[0]) + 1
            raise InputError(f"t must be strictly increasing (a run is read in that order): row {i + 1} has "
                             f"t = {self.t[i]:.10g} s after {self.t[i - 1]:.10g} s", key="t")
        self.n_states = self.t.size
        self.columns = {k: _column(k, v, self.n_states) for k, v in states.items() if k != "t"}

    def where(self, i: int) -> str:
        if self.scenario is None:
            return f"{self.name}: row {i + 1}: "
        t = self.scenario.times(i, i + 1)[0] if self.t is None else self.t[i]
        return f"{self.name}: at t = {t:.10g} s: "

    def chunk(self, lo: int, hi: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Times ``(k,)`` and states ``(k,)`` of states ``lo .. hi - 1`` (a value for all repeated: the readers
        size their buffers by the states)."""
        if self.scenario is not None:
            t = self.scenario.times(lo, hi) if self.t is None else self.t[lo:hi]
            return t, actuator_states(self.scenario, t)
        t = self.t[lo:hi]
        return t, {k: v[lo:hi] if v.ndim == 1 else np.broadcast_to(v, t.shape) for k, v in self.columns.items()}

    def chunks(self, size: int) -> Iterator[StateChunk]:
        size = checks.integer(size, "chunk_states", lo=1)
        for lo in range(0, self.n_states, size):
            yield StateChunk(lo, *self.chunk(lo, lo + size))


def _times(t) -> np.ndarray:
    t = checks.real_array(t, "t", ndim=1, finite=True)
    if t.size == 0:
        raise InputError("t is empty; give the time of every state", key="t")
    return t


def _column(key: str, values, n: int) -> np.ndarray:
    """A state column as one value per state ``(n,)`` or one for all (0-d)."""
    a = np.asarray(values)
    if a.ndim == 0 or (a.ndim == 1 and a.size == n):
        return a
    if a.size == 1:
        return a.reshape(())
    have = f"{a.size} values" if a.ndim == 1 else f"shape {a.shape}"
    raise InputError(f"{key} has {have}; give one value per state ({n}, as many as t) or one for all", key=key)
