"""Forward dynamics: how the machine moves under its valve commands, its head motor and the rock.

:class:`ForwardModel` is a machine made ready for the compiled model (:mod:`~roadheader.dynamics.hydraulic`,
which documents the equations): its bodies, its hydraulics (:class:`~roadheader.model.actuators.Hydraulics`),
its head motor.  It gives

- :meth:`ForwardModel.mass_matrix` and :meth:`ForwardModel.forces`, the equations of motion in the actuator
  coordinates (H, l_Y, l_S in m, theta3 rad) with the lift loop closed: ``M(q) q_ddot + G(q) + h(q, q_dot) +
  Q_cut = Q_act``, read off the inverse dynamics' kernel (so :func:`~roadheader.dynamics.inverse.inverse_dynamics`
  agrees with them by construction, and is itself checked against Pinocchio);
- :meth:`ForwardModel.rhs` and :meth:`ForwardModel.function`: the right-hand side ``dx/dt = f(t, x)`` for any
  integrator (SciPy's ``solve_ivp`` takes :meth:`function` as it is);
- :meth:`ForwardModel.start`: the state at rest at given strokes with the chamber pressures in equilibrium with
  gravity (:func:`equilibrium_pressures`).

:class:`Commands` are the valve commands, held from each of their times to the next.  The run that steps the model
with the rock in the loop is :func:`~roadheader.dynamics.drive.drive`.

State vector (:data:`~roadheader.dynamics.hydraulic.X`), SI inside: ``q`` (H m, l_Y m, l_S m, theta3 rad), ``v``
their rates, ``p`` Pa gauge (``p_a, p_b`` of slew, lift, sleeve, then the supply ``p_s``), ``u`` the spools.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import checks
from ..errors import InputError, OutOfBoundsError
from ..kinematics import kernel as kinematics_kernel
from ..model.actuators import ATMOSPHERE, HYDRAULIC, STROKES, Hydraulics
from ..model.machine import Machine
from ..model.units import MM
from . import hydraulic as hk
from .inverse import dynamics_of
from .kernel import pack_bodies

#: MPa -> Pa, L -> m^3, L/min -> m^3/s.
MPA, LITRE, LPM = 1e6, 1e-3, 1e-3 / 60
#: The command columns of a commands table, in actuator order (slew, lift, sleeve).
COMMANDS = ("u_H", "u_Y", "u_S")


def hydraulics_of(machine: Machine) -> Hydraulics:
    """The machine's hydraulics, or an :class:`InputError` saying how to give them."""
    h = machine.actuators.hydraulics
    if h is None:
        raise InputError(f"machine {machine.name!r} ({machine.source}) has no [hydraulics]: give the table (supply, "
                         "pump, bulk modulus, relief) and [hydraulics.slew], [hydraulics.lift], [hydraulics.sleeve] "
                         "(cylinders and valve) in its file; transverse-72 has illustrative ones", key="hydraulics")
    return h


def stroke_limits(machine: Machine) -> np.ndarray:
    """The strokes' ends ``(3, 2)`` mm (H, l_Y, l_S), from ``[limits]``; each must be given (the chamber volumes
    and the end stops follow from them)."""
    g, lim = machine.geometry, machine.limits
    out = np.empty((3, 2))
    for k, (name, value) in enumerate((("H", lim.slew_rack(g.pinion_radius)), ("l_Y", lim.l_Y), ("l_S", lim.l_S))):
        if value is None:
            raise InputError(f"machine {machine.name!r} ({machine.source}) has no [limits] {name}: the forward dynamics "
                             "needs each stroke's ends (its cylinders' ends: the chamber volumes and end stops)",
                             key=f"limits.{name}")
        out[k] = value
    return out


def equilibrium_pressures(G, area_a, area_b, p_supply, p_tank):
    """Chamber pressures (Pa) that hold the generalized forces ``G`` ``(3,)`` N with the valves closed: ``p_a A_a -
    p_b A_b = G`` with ``p_a + p_b = p_s + p_t`` (the null of a matched zero-lapped valve, centred between
    supply and tank), each kept within [p_t, p_s] where it can be (the other then takes the load).  Returns
    ``(p_a, p_b)``, each ``(3,)``."""
    G, Aa, Ab = (np.asarray(a, dtype=float) for a in (G, area_a, area_b))
    pa = (G + Ab * (p_supply + p_tank)) / (Aa + Ab)
    pa = np.clip(pa, p_tank, p_supply)
    pb = (pa * Aa - G) / Ab
    low = pb < p_tank
    pb = np.where(low, p_tank, pb)
    pa = np.where(low, (G + pb * Ab) / Aa, pa)
    return pa, pb


@dataclass(frozen=True, eq=False)
class Commands:
    """Valve commands in [-1, 1]: ``t`` ``(k,)`` s, strictly increasing, and ``u`` ``(k, 3)`` (slew, lift, sleeve:
    columns :data:`COMMANDS`), each row held from its time to the next (the last to the run's end)."""

    t: np.ndarray
    u: np.ndarray

    def __post_init__(self):
        t = checks.real_array(self.t, "t", ndim=1, finite=True)
        u = checks.real_array(self.u, "commands", ndim=2)
        if u.shape != (t.size, 3) or t.size == 0:
            raise InputError(f"commands have shape {u.shape} for {t.size} times; give ({t.size}, 3): u_H, u_Y, u_S",
                             key="commands")
        bad = np.flatnonzero(~(np.abs(u) <= 1.0).all(axis=1))
        if bad.size:
            i = int(bad[0])
            k = int(np.flatnonzero(~(np.abs(u[i]) <= 1.0))[0])
            raise OutOfBoundsError(f"row {i + 1} (t = {t[i]:g} s): {COMMANDS[k]} = {u[i, k]:g} is outside [-1, 1] "
                                   "(a valve opening: -1 fully to retract, 1 fully to extend)", index=i,
                                   key=COMMANDS[k])
        if t.size > 1 and not (np.diff(t) > 0).all():
            i = int(np.flatnonzero(~(np.diff(t) > 0))[0]) + 1
            raise InputError(f"row {i + 1}: t = {t[i]:g} s does not increase (the row before has {t[i - 1]:g} s)",
                             key="t")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "u", np.ascontiguousarray(u))

    @classmethod
    def of(cls, columns, n: int | None = None) -> Commands:
        """From columns by name: ``t`` and any of :data:`COMMANDS` (a missing one is a closed valve, 0)."""
        if "t" not in columns:
            raise InputError(f"the commands have no column 't' (s); columns: t, {', '.join(COMMANDS)}", key="t")
        t = checks.real_array(columns["t"], "t", ndim=1)
        unknown = sorted(set(columns) - {"t", *COMMANDS})
        if unknown:
            raise InputError(f"unknown command column(s) {', '.join(unknown)}; valid: t, {', '.join(COMMANDS)}",
                             key=unknown[0])
        u = np.stack([checks.real_array(columns[c], c, ndim=1) if c in columns else np.zeros(t.size)
                      for c in COMMANDS], axis=1)
        return cls(t, u)

    def at(self, t) -> np.ndarray:
        """The commands held at times ``t`` ``(n,)`` s: ``(n, 3)`` (before the first time, the first row's)."""
        i = np.searchsorted(self.t, np.asarray(t, dtype=float), side="right") - 1
        return self.u[np.clip(i, 0, self.t.size - 1)]


@dataclass(frozen=True, eq=False)
class ForwardModel:
    """A machine made ready for the compiled forward dynamics (module docstring).

    ``motor``: the head motor on (Kloss's law, :meth:`~roadheader.model.actuators.Drives.motor`) or off (no torque:
    the head turns freely).  The machine needs mass properties, ``[hydraulics]`` and each stroke's ``[limits]``.
    """

    machine: Machine
    motor: bool
    geo: np.ndarray
    par: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    gravity: np.ndarray
    limits: np.ndarray

    @classmethod
    def of(cls, machine: Machine, motor: bool = False) -> ForwardModel:
        if not isinstance(machine, Machine):
            raise InputError(f"machine must be a Machine, got {type(machine).__name__}", key="machine")
        dyn, hyd = dynamics_of(machine), hydraulics_of(machine)
        limits = stroke_limits(machine)
        geo = kinematics_kernel.pack(machine.geometry, np.full((3, 2), (-np.inf, np.inf)))
        mass, com, inertia = pack_bodies(dyn)
        par = np.zeros(hk.PARAMS.size)

        def put(name, value):
            par[hk.PARAMS.slice(name)] = value

        drives = [hyd.drive(name) for name in HYDRAULIC]
        areas = np.array([d.areas for d in drives]) * MM * MM                   # m^2
        put("area_a", areas[:, 0])
        put("area_b", areas[:, 1])
        put("x_min", limits[:, 0] * MM)
        put("x_max", limits[:, 1] * MM)
        put("dead_a", [d.dead_volume_a * LITRE for d in drives])
        put("dead_b", [d.dead_volume_b * LITRE for d in drives])
        put("k_valve", [d.valve_flow * LPM / np.sqrt(d.valve_dp * MPA) for d in drives])
        put("w_valve", [2 * np.pi * d.valve_bandwidth for d in drives])
        put("leak", [d.leakage * LPM / MPA for d in drives])
        put("f_coulomb", [d.friction_coulomb for d in drives])
        put("f_viscous", [d.friction_viscous / MM for d in drives])              # N s/mm -> N s/m
        put("cb_a", [d.counterbalance_a * MPA for d in drives])
        put("cb_b", [d.counterbalance_b * MPA for d in drives])
        put("cb_ratio", [d.pilot_ratio for d in drives])
        put("cb_band", [d.counterbalance_band * MPA for d in drives])
        put("k_cb", [d.counterbalance_flow * LPM / np.sqrt(d.valve_dp * MPA) for d in drives])
        ports = np.array([hyd.port_relief(name) or (0.0, 1.0, 0.0) for name in HYDRAULIC])   # MPa, MPa, L/min
        put("p_port", ports[:, 0] * MPA)                                           # 0: none
        put("k_port", ports[:, 2] * LPM / (ports[:, 1] * MPA))
        for name, value in (("p_supply", hyd.supply_pressure * MPA), ("p_tank", hyd.tank_pressure * MPA),
                            ("beta", hyd.bulk_modulus * MPA), ("p_relief", hyd.relief_pressure * MPA),
                            ("k_relief", hyd.relief_flow * LPM / (hyd.relief_override * MPA)),
                            ("q_pump", hyd.pump_flow * LPM), ("load_sensing", float(hyd.pump == "load-sensing")),
                            ("margin", hyd.margin * MPA), ("band", hyd.compensator_band * MPA),
                            ("v_supply", hyd.supply_volume * LITRE), ("dp_laminar", hyd.laminar_dp * MPA),
                            ("v_friction", hyd.friction_velocity * MM), ("k_stop", hyd.stop_stiffness / MM),
                            ("c_stop", hyd.stop_damping / MM), ("rho", machine.geometry.pinion_radius * MM),
                            ("motor_on", float(bool(motor))), ("j_drive", machine.actuators.drives.drive_inertia),
                            ("p_vacuum", -ATMOSPHERE * MPA)):
            put(name, value)
        if motor:
            w_s, T_b, s_b = machine.actuators.drives.motor()
            put("w_sync", w_s)
            put("t_break", T_b)
            put("s_break", s_b)
        frozen = [np.ascontiguousarray(a) for a in (geo, par, mass, com, inertia, np.asarray(dyn.gravity, float))]
        for a in frozen:
            a.flags.writeable = False
        return cls(machine, bool(motor), *frozen, limits)

    @property
    def hydraulics(self) -> Hydraulics:
        return self.machine.actuators.hydraulics

    def _args(self):
        return self.geo, self.par, self.mass, self.com, self.inertia, self.gravity

    def _x(self, x) -> np.ndarray:
        x = checks.real_array(x, "x", ndim=1, finite=True)
        if x.shape != (hk.N_X,):
            raise InputError(f"x has shape {x.shape}; give ({hk.N_X},): {', '.join(n for n, _ in hk.X)}", key="x")
        return np.ascontiguousarray(x)

    def _check_flags(self, flag: int, x) -> None:
        if flag:
            H, lY, lS = np.asarray(x[hk.Q0:hk.Q0 + 3]) / MM
            raise OutOfBoundsError(f"the machine cannot take H = {H:.6g} mm, l_Y = {lY:.6g} mm, l_S = {lS:.6g} mm: "
                                   "l_Y is out of the lift loop's reach or at its singular ends", key="l_Y")

    def mass_matrix(self, x) -> np.ndarray:
        """``M`` ``(4, 4)`` at state ``x`` (module docstring): kg for (H, l_Y, l_S), kg m^2 for theta3, kg m for the
        couplings; the drive's reflected inertia included."""
        return self.forces(x)[0]

    def forces(self, x, wrench=None) -> tuple[np.ndarray, np.ndarray]:
        """``(M, parts)``: the mass matrix ``(4, 4)`` and ``parts`` ``(3, 4)``, the gravity ``G``, velocity ``h`` and
        cutting ``Q_cut`` generalized forces (N for H, l_Y, l_S; N m for theta3) at state ``x`` with the rock's
        ``wrench`` ``(6,)`` at O3 (N, N m, inertial; None: none)."""
        x = self._x(x)
        ws, h = np.zeros(hk.WS.size), np.empty((3, 4))
        w = np.zeros(6) if wrench is None else checks.vector(wrench, "wrench", 6)
        self._check_flags(hk.mechanics(x, w, self.geo, self.mass, self.com, self.inertia, self.gravity,
                                       self.par[hk.RHO], self.par[hk.J_DRIVE], ws, h), x)
        return ws[hk.WS.slice("M")].reshape(4, 4).copy(), h

    def rhs(self, t, x, commands=(0.0, 0.0, 0.0), wrench=None) -> tuple[np.ndarray, np.ndarray]:
        """``(dx, aux)``: the derivatives ``(N_X,)`` of state ``x`` (SI, module docstring) under valve ``commands``
        ``(3,)`` and the rock's ``wrench`` ``(6,)``, and what the right-hand side found beside them
        (:data:`~roadheader.dynamics.hydraulic.AUX`).  ``t`` is not used (the model is autonomous); it is there
        for the integrators' signature."""
        del t
        x = self._x(x)
        u = np.ascontiguousarray(checks.vector(commands, "commands", 3))
        w = np.zeros(6) if wrench is None else np.ascontiguousarray(checks.vector(wrench, "wrench", 6))
        dx, aux = np.empty(hk.N_X), np.empty(hk.N_AUX)
        self._check_flags(hk.rhs(x, u, w, *self._args(), np.zeros(hk.WS.size), dx, aux), x)
        return dx, aux

    def function(self, commands: Commands, wrench=None):
        """``f(t, x) -> dx/dt`` with ``commands`` held in time and a constant rock ``wrench`` (None: none): the
        right-hand side as SciPy's ``solve_ivp`` and other integrators take it.  The energies are not in it (they
        are :func:`~roadheader.dynamics.drive.drive`'s quadratures)."""
        if not isinstance(commands, Commands):
            raise InputError(f"commands must be a Commands, got {type(commands).__name__}", key="commands")
        w = np.zeros(6) if wrench is None else np.ascontiguousarray(checks.vector(wrench, "wrench", 6))
        dx, aux = np.empty(hk.N_X), np.empty(hk.N_AUX)
        args = self._args()

        def f(t, x):
            u = np.ascontiguousarray(commands.at(np.atleast_1d(t))[0])
            self._check_flags(hk.rhs(np.ascontiguousarray(x, dtype=float), u, w, *args, np.zeros(hk.WS.size), dx, aux),
                              x)
            return dx.copy()
        return f

    def start(self, H: float, l_Y: float, l_S: float, theta3: float = 0.0) -> np.ndarray:
        """The state at rest at strokes ``H``, ``l_Y``, ``l_S`` (mm) and head angle ``theta3`` (rad), each stroke within
        its limits, the spools closed, the supply at its setting (or the relief's, if lower) and the chambers in
        equilibrium with gravity
        (:func:`equilibrium_pressures`)."""
        q = []
        for k, (name, value) in enumerate((("H", H), ("l_Y", l_Y), ("l_S", l_S))):
            v = checks.real(value, name, unit="mm")
            lo, hi = self.limits[k]
            if not lo <= v <= hi:
                raise OutOfBoundsError(f"start {name} = {v:g} mm is outside its stroke [{lo:g}, {hi:g}] mm "
                                       "([limits] of the machine)", key=name)
            q.append(v * MM)
        q.append(checks.real(theta3, "theta3", unit="rad"))
        x = np.zeros(hk.N_X)
        x[hk.Q0:hk.Q0 + 4] = q
        p_s, p_t = min(self.par[hk.P_SUPPLY], self.par[hk.P_RELIEF]), self.par[hk.P_TANK]   # the relief caps it
        x[hk.P0 + 6] = p_s
        G = self.forces(x)[1][0]
        pa, pb = equilibrium_pressures(G[:3], self.par[hk.PARAMS.slice("area_a")], self.par[hk.PARAMS.slice("area_b")],
                                       p_s, p_t)
        relief = np.array([self.hydraulics.lowest_relief(name) for name in HYDRAULIC]) * MPA
        if (pa > relief).any() or (pb > relief).any():
            k = int(np.argmax(np.maximum(pa, pb) - relief))
            raise OutOfBoundsError(f"at this start the {HYDRAULIC[k]} cylinders cannot hold gravity "
                                   f"({G[k] / 1e3:.4g} kN) below their relief setting "
                                   f"({relief[k] / MPA:g} MPa)", key=STROKES[HYDRAULIC[k]])
        x[hk.P0:hk.P0 + 6:2], x[hk.P0 + 1:hk.P0 + 6:2] = pa, pb
        return x

    def middle(self) -> dict[str, float]:
        """The middle of each stroke (mm): the default start."""
        return {name: float(self.limits[k].mean()) for k, name in enumerate(("H", "l_Y", "l_S"))}
