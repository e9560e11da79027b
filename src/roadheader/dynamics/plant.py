"""The simulated machine, stepped: the forward dynamics (:class:`~roadheader.dynamics.forward.ForwardModel`) with
the rock in the loop, advanced one integrator step at a time under valve commands that may change at any step --
what an open-loop drive (:func:`~roadheader.dynamics.drive.drive`) replays from a table, and what a controller
closes a loop around.

Per step of ``dt`` s: the SDIRK2 step (:func:`~roadheader.dynamics.hydraulic.integrate`) under the commands held
over it and the rock's wrench of the state it starts from; then the cutting kernel cuts the state it ends on
(:class:`~roadheader.cutting.stepper.RockStepper`), whose wrench acts over the next step.  Every state is
recorded (:func:`~roadheader.dynamics.drive.drive` makes its tables from them).  A head that has run and falls below the motor's pull-out speed
(:func:`stall_speed`) stops the plant: :attr:`Plant.stalled` is its time, and :meth:`Plant.step` does nothing
more.
"""

from __future__ import annotations

import numpy as np

from ..cutting.rock import Rock
from ..cutting.stepper import RockStepper
from ..cutting.surface import DEFAULT_RESOLUTION
from ..errors import InputError, OutOfBoundsError
from ..cutting.loads import head_range
from ..kinematics.forward import forward
from ..model.machine import Machine
from ..motion.source import StateSource
from ..model.units import MM
from . import hydraulic as hk
from .forward import ForwardModel

#: The default step (s): the cutting cycles' (5 mm of tip travel per step at 2.5 m/s, about one rock cell).
DEFAULT_DT = 0.002
#: Columns of the per-state cutting record: the wrench (6), T3_cut, P_cut, n_cutting, dV.
CUT_SIZE = 10
_NO_WRENCH = np.zeros(6)
STARTS = ("H", "l_Y", "l_S", "theta3")
#: The deepest a pick's tip may be past the rock's face at the start (mm): a head started deeper would take the
#: whole overlap as one chip in its first steps (the forces of a cut that never happened).
START_DEPTH = 1.0


def head_reach(machine: Machine, limits: np.ndarray) -> tuple[tuple[float, float], tuple[float, float]]:
    """The z and y ranges (mm) of the head centre O3 over the strokes' ``limits`` ``(3, 2)`` mm (H, l_Y, l_S; a grid
    of 9 x 9 x 3 strokes, :func:`~roadheader.cutting.loads.head_range` over them): the rock a drive may reach."""
    H, lY, lS = (a.ravel() for a in np.meshgrid(np.linspace(*limits[0], 9), np.linspace(*limits[1], 9),
                                                np.linspace(*limits[2], 3)))
    grid = StateSource({"t": np.arange(H.size, dtype=float), "H": H, "l_Y": lY, "l_S": lS, "theta3": 0.0},
                       "the strokes' reach")
    return head_range(machine, grid)[:2]


def stall_speed(model: ForwardModel) -> float:
    """The head speed (rad/s) below which a running head motor has pulled out: ``omega_s (1 - 2 s_b)``, twice the
    breakdown slip (past the breakdown the torque falls as the speed falls, and the head stops)."""
    return float(model.par[hk.W_SYNC] * (1 - 2 * model.par[hk.S_BREAK]))


class _Records:
    """Every state's arrays, grown as the plant steps (amortized doubling)."""

    def __init__(self, capacity: int):
        self.n = 0
        self.t = np.empty(capacity)
        self.cmd = np.empty((capacity, 3))
        self.x, self.accel = np.empty((capacity, hk.N_X)), np.empty((capacity, 4))
        self.aux, self.energy = np.empty((capacity, hk.N_AUX)), np.empty((capacity, hk.N_E))
        self.clamps, self.cut = np.zeros(capacity, dtype=np.int64), np.zeros((capacity, CUT_SIZE))

    def room(self, k: int) -> None:
        """Room for ``k`` more states."""
        if self.n + k <= self.t.shape[0]:
            return
        size = max(2 * self.t.shape[0], self.n + k)
        for name in ("t", "cmd", "x", "accel", "aux", "energy", "clamps", "cut"):
            old = getattr(self, name)
            new = np.zeros((size,) + old.shape[1:], dtype=old.dtype)
            new[:self.n] = old[:self.n]
            setattr(self, name, new)

    def arrays(self) -> dict[str, np.ndarray]:
        return {name: getattr(self, name)[:self.n] for name in ("t", "cmd", "x", "accel", "aux", "energy", "clamps",
                                                                "cut")}


class Plant:
    """``machine`` (with mass properties, ``[hydraulics]`` and its strokes' ``[limits]``) at rest at ``start``
    (strokes ``H``, ``l_Y``, ``l_S`` mm and ``theta3`` rad; default the middle of each stroke, and with a rock the
    sleeve retracted; the chambers in equilibrium with gravity), in front of ``rock`` (None: no cutting; a head
    started inside it is refused), stepped by ``dt`` s.  ``motor``: the head
    motor on (default: when a rock is given).  ``resolution``: the rock grid's cell, mm."""

    def __init__(self, machine: Machine, rock: Rock | None = None, *, dt: float = DEFAULT_DT,
                 start: dict[str, float] | None = None, motor: bool | None = None,
                 resolution: float = DEFAULT_RESOLUTION, capacity: int = 4096):
        if rock is not None and not isinstance(rock, Rock):
            raise InputError(f"rock must be a Rock or None, got {type(rock).__name__}", key="rock")
        self.machine, self.rock, self.dt = machine, rock, dt
        self.model = ForwardModel.of(machine, motor=rock is not None if motor is None else bool(motor))
        begin = dict(self.model.middle(), **(start or {}))
        unknown = sorted(set(begin) - set(STARTS))
        if unknown:
            raise InputError(f"unknown start stroke(s) {', '.join(unknown)}; valid: H, l_Y, l_S (mm), theta3 (rad)",
                             key="start")
        if rock is not None and "l_S" not in (start or {}):
            begin["l_S"] = float(self.model.limits[2, 0])            # with a rock: the sleeve retracted
        self.x = self.model.start(**begin)
        self.x0 = self.x.copy()
        self._W, self._stats, self._E = np.empty((hk.N_X, hk.N_X)), np.zeros(hk.STATS.size), np.zeros(hk.N_E)
        self._stats[hk.S_H] = np.nan                                    # no iteration matrix yet
        self._ws, self._fx = np.zeros(hk.WS.size), np.full(hk.N_X, np.nan)
        self._args = (self.model.geo, self.model.par, self.model.mass, self.model.com, self.model.inertia,
                      self.model.gravity)
        self.records = _Records(capacity)
        self.stepper = None if rock is None else RockStepper(machine, rock, *head_reach(machine, self.model.limits),
                                                             resolution)
        self._link = np.empty(24)
        self._trip, self._armed = stall_speed(self.model), False
        self.stalled: float | None = None
        self._wrench = _NO_WRENCH
        self._begin()

    @property
    def t(self) -> float:
        """The time of the current state, s."""
        return float(self.records.t[self.records.n - 1])

    @property
    def stats(self) -> np.ndarray:
        """The integrator's running figures (:data:`~roadheader.dynamics.hydraulic.STATS`)."""
        return self._stats

    def _begin(self) -> None:
        r = self.records
        r.room(1)
        cmd = np.zeros((1, 3))
        status, _ = hk.integrate(self.x, np.zeros(1), cmd, _NO_WRENCH, *self._args, self._ws, self._W, self._stats,
                                 self._E, self._fx, r.x[:1], r.accel[:1], r.aux[:1], r.energy[:1], r.clamps[:1])
        self._check(status, 0)
        r.t[0], r.cmd[0] = 0.0, 0.0
        r.n = 1
        self._cut(0, 0.0)
        if self.rock is None:
            return
        q = self.x[hk.Q0:hk.Q0 + 4]
        tips = forward(self.machine, {"H": q[0] / MM, "l_Y": q[1] / MM, "l_S": q[2] / MM, "theta3": q[3]})
        depth = float(tips.picks.position[0, :, 0].max()) - self.rock.face_x
        if depth > START_DEPTH:
            raise OutOfBoundsError(f"the head starts inside the rock: a pick is {depth:.4g} mm deep at the start (H = "
                                   f"{self.x[hk.Q0] / MM:.6g}, l_Y = {self.x[hk.Q0 + 1] / MM:.6g}, l_S = "
                                   f"{self.x[hk.Q0 + 2] / MM:.6g} mm; the face is at x = {self.rock.face_x:g} mm): "
                                   "start it in front of the face (a shorter l_S)", key="start")

    def _cut(self, i: int, dt: float, final: bool = False) -> None:
        if self.stepper is None:
            return
        r = self.records
        hk.head_link(r.x[i], r.accel[i], self.model.geo, self.machine.geometry.pinion_radius, self._link)
        self._wrench = self.stepper.cut(self._link, dt, final, r.cut[i])

    def _check(self, status: int, i: int) -> None:
        if status == hk.STEP_OK:
            return
        why = {hk.STEP_NEWTON: f"the integrator's Newton iteration did not converge after halving the step "
                               f"{hk.MAX_HALVINGS} times",
               hk.STEP_NONFINITE: "the equations of motion gave a non-finite value (a force or pressure overflowed)",
               }.get(status, "a stroke left the lift loop's reach (l_Y out of its interval or at its singular ends)")
        x = self.records.x[max(i - 1, 0)]
        raise OutOfBoundsError(f"the drive stopped at t = {self.records.t[max(i - 1, 0)] + self.dt:g} s: {why}; the "
                               "state before: " + ", ".join(f"{k} = {v:.6g} mm" for k, v in
                                                            zip(("H", "l_Y", "l_S"), x[:3] / MM)), index=i, key="dt")

    def step(self, u, steps: int = 1, final: bool = False, to: float | None = None) -> bool:
        """Advance ``steps`` steps with the valve commands ``u`` ``(3,)`` (slew, lift, sleeve; in [-1, 1]) held:
        steps of ``dt``, or of equal length ending at time ``to`` (s); ``final``: the last of them ends the run (the
        rock's last sweep is closed).  Returns False once the head has stalled (the plant then stays where it
        stopped)."""
        if self.stalled is not None:
            return False
        r = self.records
        now = r.t[r.n - 1]
        end = now + steps * self.dt if to is None else to
        times = now + (end - now) * np.arange(1, steps + 1) / steps
        times[-1] = end
        cmd = np.ascontiguousarray(np.broadcast_to(np.clip(np.asarray(u, dtype=float), -1.0, 1.0), (2, 3)))
        if self.stepper is None:
            # no rock: the steps in one compiled call
            r.room(steps)
            i = r.n - 1
            t = np.concatenate(([now], times))
            cmds = np.ascontiguousarray(np.broadcast_to(cmd[0], (steps + 1, 3)))
            status, row = hk.integrate(self.x, t, cmds, _NO_WRENCH, *self._args, self._ws, self._W, self._stats,
                                       self._E, self._fx, r.x[i:i + steps + 1], r.accel[i:i + steps + 1],
                                       r.aux[i:i + steps + 1], r.energy[i:i + steps + 1], r.clamps[i:i + steps + 1])
            self._check(status, i + row)
            r.t[i + 1:i + steps + 1], r.cmd[i:i + steps + 1] = t[1:], cmd[0]
            r.n += steps
            return True
        r.room(steps)
        t = np.concatenate(([now], times)).tolist()
        for k in range(steps):
            i = r.n - 1
            status, _ = hk.integrate(self.x, np.array(t[k:k + 2]), cmd, self._wrench, *self._args, self._ws, self._W,
                                     self._stats, self._E, self._fx, r.x[i:i + 2], r.accel[i:i + 2],
                                     r.aux[i:i + 2], r.energy[i:i + 2], r.clamps[i:i + 2])
            self._check(status, i + 1)
            r.t[i + 1] = t[k + 1]
            r.cmd[i:i + 2] = cmd
            r.n += 1
            w3 = self.x[hk.V0 + 3]
            self._armed = self._armed or w3 > self._trip
            stalled = self._armed and w3 < self._trip
            self._cut(i + 1, t[k + 1] - t[k], final=stalled or (final and k == steps - 1))
            if stalled:                  # pulled out: the overload protection stops the machine
                self.stalled = t[k + 1]
                return False
        return True
