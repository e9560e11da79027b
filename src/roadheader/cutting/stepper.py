"""The rock cut one state at a time: the cutting kernel for a run whose next state is not known until the forces of
this one have acted (the forward dynamics with the rock in the loop, :func:`~roadheader.dynamics.drive.drive`).

:class:`RockStepper` holds what :class:`~roadheader.cutting.loads.LoadsRun` holds across its chunks (the picks'
records, the rock surface, the kernel's run and per-pick carry) and feeds the kernel chunks of one state, so that
a run stepped here gives, state for state, what :class:`~roadheader.cutting.loads.LoadsRun` gives over the same
head links and times (the kernel is the same, and so are the steps: tests/test_drive.py).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..kinematics.layout import LINK
from ..model.machine import Machine
from . import kernel, layout
from .loads import CutPicks
from .rock import Rock
from .surface import DEFAULT_RESOLUTION, RockSurface


#: The wrench's slots in the kernel's state output, looked up once (Layout.slice builds the offsets on each call,
#: which cost ~15 % of a state's cut in a closed-loop cycle).
_WRENCH = layout.STATE.slice("wrench")
#: The state's figures a plant records after the wrench, in its order (:meth:`RockStepper.cut`).
_FIGURES = [layout.S_T3, layout.S_P, layout.S_N_CUTTING, layout.S_DV]


class RockStepper:
    """The rock in front of ``machine``'s picks over ``z_range`` x ``y_range`` (mm, the head centre's reach; the
    picks' reach is added), cut state by state with :meth:`cut`; ``wear`` mm^2, each pick's wear flat (as
    ``loads --wear``)."""

    def __init__(self, machine: Machine, rock: Rock, z_range, y_range, resolution: float = DEFAULT_RESOLUTION,
                 wear: float = 0.0):
        if not isinstance(rock, Rock):
            raise InputError(f"rock must be a Rock, got {type(rock).__name__}", key="rock")
        self.rock = rock
        self.picks = CutPicks.of(machine, rock, wear)
        reach = self.picks.reach
        self.surface = RockSurface.covering((z_range[0] - reach, z_range[1] + reach),
                                            (y_range[0] - reach, y_range[1] + reach), resolution, rock.face_x)
        s, p = self.surface, machine.n_picks
        self._frame = layout.Frame(s.z0, s.y0, s.h, s.face_x)
        self._run, self.carry = np.zeros(1, dtype=layout.RUN), self.picks.carry()
        self._head, self._dt = np.empty((1, LINK.size)), np.zeros(1)
        self._per_pick = [np.empty((1, p)) for _ in range(5)]           # depth, relief, area, Fc, Fn
        self._F, self._state = np.empty((1, p, 3)), np.empty((layout.STATE.size, 1))

    def cut(self, head, dt: float, final: bool, row: np.ndarray) -> np.ndarray:
        """Cut the state whose head link is ``head`` ``(24,)`` (:data:`~roadheader.kinematics.layout.LINK`, mm), ``dt``
        s after the state before (0 at the first); ``final``: it is the run's last.  What the rock did into ``row``
        ``(10,)`` (a plant's record of the state, written in place): its wrench (6; N on the picks and N m about O3,
        inertial), ``T3_cut`` N m, ``P_cut`` kW, ``n_cutting`` picks in rock, ``dV`` mm^3 removed in the step (as
        :class:`~roadheader.cutting.loads.Loads`).  Returns the wrench, a copy ``(6,)``."""
        self._head[0] = head
        self._dt[0] = dt
        s = self.surface
        kernel.cut(self._head, self._dt, self.picks.records, s.cells, s.before, self._frame, self._run, self.carry,
                   *self._per_pick, self._F, self._state, bool(final))
        st = self._state[:, 0]
        row[:6] = st[_WRENCH]
        row[6:] = st[_FIGURES]
        return row[:6].copy()
