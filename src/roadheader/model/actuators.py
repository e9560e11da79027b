"""The actuators that drive the joints, apart from the bodies they move (:mod:`~roadheader.model.bodies`).

Now: the lift cylinders (hydraulic), whose force ``F_Y`` (N, along O4 -> O5, all cylinders together) the
inverse dynamics computes and whose pressure is ``p_Y = F_Y / area`` (MPa = N/mm^2, per cylinder):

- cap side, pushing (``F_Y >= 0``): ``area = n pi bore^2 / 4``;
- rod side, pulling (``F_Y < 0``): ``area = n pi (bore^2 - rod^2) / 4`` (p_Y negative).

And the installed drives (:class:`Drives`, the machine file's ``[drives]``): the head motor's power and
speed(s), the drive efficiency, the largest head torque, sleeve thrust, slew force and lift-cylinder
pressure the machine can give, and the energy-transfer ratio ``k`` of the cutting-rate estimate
``ICR = k P / SE_opt`` (:mod:`roadheader.cutting.production`).  Every one is optional: a figure that needs an
absent value says so instead of being computed.  The forward dynamics (:mod:`roadheader.dynamics.forward`) takes
its actuators from here too: the hydraulics (:class:`Hydraulics`: the power unit, and per hydraulic actuator a
:class:`CylinderDrive`, its cylinders and valve) and the head motor's torque-speed law (:class:`Drives`).

In a machine file the lift cylinders are the ``[dynamics]`` keys ``lift_cylinders``, ``cylinder_bore``,
``cylinder_rod``, the drives the ``[drives]`` table, the hydraulics the ``[hydraulics]`` table and its
``[hydraulics.slew]``, ``[hydraulics.lift]``, ``[hydraulics.sleeve]`` sub-tables (:mod:`roadheader.io.schemas.machine`).

Pressures are gauge (above the atmosphere, as a machine's gauges read them), MPa = N/mm^2; a chamber cannot go
below absolute zero, ``-ATMOSPHERE``.  Flows are L/min in files and tables.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import checks
from ..errors import InputError
from .bounds import MAX_INERTIA, MAX_LENGTH, MIN_DIVISOR_LENGTH
from .values import value_class

#: The most identical lift cylinders one l_Y may stand for.
MAX_LIFT_CYLINDERS = 64


@value_class
@dataclass(frozen=True, eq=False)
class LiftCylinders:
    """``count`` identical lift cylinders that the model's one ``l_Y`` stands for; ``bore`` and ``rod``
    diameters in mm (optional: the pressure needs the bore, its rod side the rod, thinner than the bore).

    The diameters are at least :data:`~roadheader.model.bounds.MIN_DIVISOR_LENGTH` (they divide the force),
    at most :data:`~roadheader.model.bounds.MAX_LENGTH`; ``count`` is 1 .. :data:`MAX_LIFT_CYLINDERS`.
    """

    count: int = 1
    bore: float | None = None
    rod: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "count", checks.integer(self.count, "lift_cylinders", lo=1, hi=MAX_LIFT_CYLINDERS))
        for attr, key in (("bore", "cylinder_bore"), ("rod", "cylinder_rod")):
            if getattr(self, attr) is not None:
                object.__setattr__(self, attr, checks.real(getattr(self, attr), key, unit="mm", lo=MIN_DIVISOR_LENGTH,
                                                           hi=MAX_LENGTH))
        if self.rod is not None and self.bore is None:
            raise InputError("cylinder_rod is given without cylinder_bore; give the bore too", key="cylinder_rod")
        if self.rod is not None and self.rod >= self.bore:
            raise InputError(f"cylinder_rod = {self.rod:g} mm must be smaller than cylinder_bore = {self.bore:g} mm",
                             key="cylinder_rod")

    @property
    def pressure_unavailable(self) -> str | None:
        """Why :meth:`pressure` cannot be computed (None: it can)."""
        if self.bore is None:
            return "the machine has no lift-cylinder bore: give [dynamics] cylinder_bore (mm) in its file"
        return None

    def pressure(self, F_Y) -> np.ndarray:
        """``p_Y`` (MPa per cylinder, module docstring) for the cylinders' total force ``F_Y`` (N, any shape):
        cap side where ``F_Y >= 0``, rod side (negative) where it pulls; NaN where it pulls and no rod is
        given.  :class:`InputError` without a bore (:attr:`pressure_unavailable`)."""
        reason = self.pressure_unavailable
        if reason is not None:
            raise InputError(f"no lift-cylinder pressure: {reason}", key="cylinder_bore")
        F = np.asarray(F_Y, dtype=float)
        cap = self.count * np.pi * self.bore**2 / 4
        annulus = self.count * np.pi * (self.bore**2 - self.rod**2) / 4 if self.rod is not None else np.nan
        return np.where(F >= 0, F / cap, F / annulus)


#: Rostami, Ozdemir and Neil (1994) put the energy-transfer ratio k of ``ICR = k P / SE_opt`` for roadheaders at
#: 0.45 to 0.55 (as quoted by Balci et al. 2004, J. SAIMM 104, 633-642); the default is the middle.
DEFAULT_ICR_K = 0.5
#: Assumed, not from a source: the head drive's efficiency from motor power to power at the head (motor and
#: gearbox losses, a few per cent each); give ``[drives] efficiency`` for the machine's own.
DEFAULT_DRIVE_EFFICIENCY = 0.9
#: Assumed, not from a source: the rated slip of a head motor of 100-300 kW (induction motors of this size slip
#: 1-2 % at their rating) and its breakdown torque over its rated torque (2-3 for such motors).
DEFAULT_MOTOR_SLIP, DEFAULT_MOTOR_BREAKDOWN = 0.015, 2.5
#: Bounds of the drive figures (kW, rpm, kN m, kN, MPa): beyond them a value is a typo, not a machine.
MAX_POWER, MAX_SPEED, MAX_TORQUE, MAX_DRIVE_FORCE, MAX_PRESSURE = 1e5, 1e4, 1e5, 1e6, 1e3


@value_class
@dataclass(frozen=True, eq=False)
class Drives:
    """The installed drives (module docstring).  All optional (None: not known):

    - ``head_power`` -- the head (cutting) motor's rated power, kW;
    - ``efficiency`` -- from motor power to power at the head, in (0, 1] (default
      :data:`DEFAULT_DRIVE_EFFICIENCY`, assumed);
    - ``head_speeds`` -- the head's speed(s), rpm (one per gear or motor winding);
    - ``head_torque`` -- the largest head torque, kN m (default: the rated power at the head at the lowest speed,
      :attr:`torque_limit`);
    - ``sleeve_thrust`` -- the largest force the sleeve drive gives along the boom, kN;
    - ``slew_force`` -- the largest slew rack force, kN;
    - ``cylinder_pressure`` -- the lift cylinders' pressure limit (relief setting), MPa;
    - ``icr_k`` -- the energy-transfer ratio k of ``ICR = k P / SE_opt``, in (0, 1] (default
      :data:`DEFAULT_ICR_K`, Rostami et al. 1994);
    - ``motor_slip`` -- the head motor's rated slip (an induction motor's; default :data:`DEFAULT_MOTOR_SLIP`,
      assumed), its rated speed being the lowest ``head_speeds``;
    - ``motor_breakdown`` -- its breakdown (pull-out) torque over its rated torque, > 1 (default
      :data:`DEFAULT_MOTOR_BREAKDOWN`, assumed);
    - ``drive_inertia`` -- the motor rotor's and gear train's inertia reflected to the head axis, kg m^2
      (default 0: give it for the forward dynamics, where it dominates the head's inertia).

    The forward dynamics' head motor is :meth:`motor_torque` (Kloss's law).
    """

    head_power: float | None = None
    efficiency: float = DEFAULT_DRIVE_EFFICIENCY
    head_speeds: tuple[float, ...] = ()
    head_torque: float | None = None
    sleeve_thrust: float | None = None
    slew_force: float | None = None
    cylinder_pressure: float | None = None
    icr_k: float = DEFAULT_ICR_K
    motor_slip: float | None = None
    motor_breakdown: float | None = None
    drive_inertia: float = 0.0

    def __post_init__(self):
        put = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 -- frozen: fields are set once, here
        for key, unit, hi in (("head_power", "kW", MAX_POWER), ("head_torque", "kN m", MAX_TORQUE),
                              ("sleeve_thrust", "kN", MAX_DRIVE_FORCE), ("slew_force", "kN", MAX_DRIVE_FORCE),
                              ("cylinder_pressure", "MPa", MAX_PRESSURE)):
            if getattr(self, key) is not None:
                put(key, checks.real(getattr(self, key), key, unit=unit, lo=0.0, lo_open=True, hi=hi))
        for key in ("efficiency", "icr_k"):
            put(key, checks.real(getattr(self, key), key, unit="", lo=0.0, lo_open=True, hi=1.0))
        speeds = tuple(checks.real(v, f"head_speeds[{i}]", unit="rpm", lo=0.0, lo_open=True, hi=MAX_SPEED)
                       for i, v in enumerate(checks.real_array(self.head_speeds, "head_speeds", ndim=1)))
        put("head_speeds", speeds)
        put("motor_slip", checks.real(DEFAULT_MOTOR_SLIP if self.motor_slip is None else self.motor_slip,
                                      "motor_slip", unit="", lo=0.0, lo_open=True, hi=0.5))
        put("motor_breakdown", checks.real(DEFAULT_MOTOR_BREAKDOWN if self.motor_breakdown is None
                                           else self.motor_breakdown, "motor_breakdown", unit="", lo=1.0,
                                           lo_open=True, hi=10.0))
        put("drive_inertia", checks.real(self.drive_inertia, "drive_inertia", unit="kg m^2", lo=0.0, hi=MAX_INERTIA))

    @property
    def power_at_head(self) -> float | None:
        """The rated power the head gets, ``head_power efficiency`` (kW), or None."""
        return None if self.head_power is None else self.head_power * self.efficiency

    @property
    def turn_time(self) -> float | None:
        """The time of one turn of the head at its rated (lowest) speed, s: ``60 / min(head_speeds)`` (rpm), or
        None without ``head_speeds``."""
        return 60.0 / min(self.head_speeds) if self.head_speeds else None

    @property
    def torque_limit(self) -> float | None:
        """The largest head torque, N m: ``head_torque`` if given, else the power at the head at the lowest
        head speed, ``P eta / omega_min`` (a motor's rated torque; its breakdown torque is higher), or None."""
        if self.head_torque is not None:
            return self.head_torque * 1e3
        if self.head_power is None or not self.head_speeds:
            return None
        return self.power_at_head * 1e3 / (min(self.head_speeds) * 2 * np.pi / 60)

    def motor(self) -> tuple[float, float, float]:
        """The head motor's law at the head (Kloss): synchronous speed ``omega_s`` rad/s, breakdown torque
        ``T_b`` N m and breakdown slip ``s_b``, with ``T(omega) = 2 T_b / (s / s_b + s_b / s)``, ``s = 1 -
        omega / omega_s``.  Its rated point (rated torque ``P eta / omega_r`` at the rated speed ``omega_r``, the
        lowest ``head_speeds``, slip ``s_r``) fixes ``omega_s = omega_r / (1 - s_r)`` and ``s_b = s_r (k + sqrt(k^2
        - 1))``, k = ``motor_breakdown``.  :class:`InputError` without ``head_power`` and ``head_speeds``."""
        if self.head_power is None or not self.head_speeds:
            raise InputError("the head motor needs [drives] head_power (kW) and head_speeds (rpm)", key="head_power")
        w_r = min(self.head_speeds) * 2 * np.pi / 60
        T_r = self.power_at_head * 1e3 / w_r
        k = self.motor_breakdown
        return w_r / (1 - self.motor_slip), k * T_r, self.motor_slip * (k + np.sqrt(k * k - 1))

    def motor_torque(self, omega3) -> np.ndarray:
        """The head motor's torque at the head, N m, at head speeds ``omega3`` rad/s (any shape; :meth:`motor`).
        Above the synchronous speed it brakes (negative), as an induction motor generates."""
        w_s, T_b, s_b = self.motor()
        s = 1 - np.asarray(omega3, dtype=float) / w_s
        return 2 * T_b * s * s_b / (s * s + s_b * s_b)

    def missing(self, what: str) -> str | None:
        """Why the figure ``what`` ("power", "torque", "sleeve", "slew", "pressure") has no limit, or None."""
        need = {"power": ("head_power", self.head_power), "torque": ("head_torque or head_power with head_speeds",
                                                                      self.torque_limit),
                "sleeve": ("sleeve_thrust", self.sleeve_thrust), "slew": ("slew_force", self.slew_force),
                "pressure": ("cylinder_pressure", self.cylinder_pressure)}[what]
        return None if need[1] is not None else f"the machine's [drives] has no {need[0]}"


#: The atmosphere's pressure, MPa: a gauge pressure below ``-ATMOSPHERE`` would be a negative absolute pressure.
ATMOSPHERE = 0.101325
#: The hydraulic actuators, in the order of every per-actuator array of the forward dynamics; the stroke
#: (state, mm) each drives and the letter of its table columns (``F_Y``, ``p_a_S``, as ``roadheader dynamics``).
HYDRAULIC = ("slew", "lift", "sleeve")
STROKES = {"slew": "H", "lift": "l_Y", "sleeve": "l_S"}
LETTERS = {"slew": "H", "lift": "Y", "sleeve": "S"}
#: Bounds of the hydraulic figures (L/min, L, Hz, MPa): beyond them a value is a typo, not a machine.
MAX_FLOW, MAX_VOLUME, MAX_BANDWIDTH, MAX_BULK = 1e5, 1e4, 1e4, 1e5
PUMPS = ("constant-pressure", "load-sensing")
#: A counterbalance valve's pilot ratio (Sun Hydraulics' standard 3:1; a low ratio meters an overrunning load more
#: stably, a high one costs less pressure) and the rise over its setting (MPa) that opens it fully (Sun's valves
#: reseat above 85 % of the setting: about 3 MPa at a 20 MPa setting).  The largest pilot ratio taken.
DEFAULT_PILOT_RATIO, DEFAULT_COUNTERBALANCE_BAND, MAX_PILOT_RATIO = 3.0, 3.0, 100.0


def _checked(obj, key: str, unit: str, hi: float, lo_open: bool = True) -> None:
    object.__setattr__(obj, key, checks.real(getattr(obj, key), key, unit=unit, lo=0.0, lo_open=lo_open, hi=hi))


@value_class
@dataclass(frozen=True, eq=False)
class CylinderDrive:
    """One hydraulic actuator: ``count`` identical double-acting cylinders that its one stroke stands for (the
    slew rack's H, the lift's l_Y, the sleeve's l_S), of ``bore`` and ``rod`` diameter (mm), and its one
    zero-lapped 4/3 proportional valve.

    - ``valve_flow`` L/min through one metering edge fully open at a drop of ``valve_dp`` MPa per edge (a
      valve's rating); an edge passes ``valve_flow |u| sqrt(dp / valve_dp)`` at opening u, with a laminar zone
      near ``dp = 0`` (:class:`Hydraulics` ``laminar_dp``);
    - ``valve_bandwidth`` Hz: the spool's first-order lag (its -3 dB frequency);
    - ``dead_volume_a``, ``dead_volume_b`` L: hose and dead volume of the cap and rod sides, all cylinders
      together, so that ``V_a = dead_volume_a + A_a (x - x_min)``, ``V_b = dead_volume_b + A_b (x_max - x)``;
    - ``leakage`` L/min/MPa: internal, cap side to rod side, ``leakage (p_a - p_b)``;
    - ``friction_coulomb`` N and ``friction_viscous`` N s/mm, all cylinders together (Coulomb with a smooth zero
      crossing, :class:`Hydraulics` ``friction_velocity``);
    - ``counterbalance_a``, ``counterbalance_b`` MPa: the setting of a counterbalance (over-centre) valve in the
      line to the cap or rod side, piloted by the other side's pressure (0: none, the default and the
      presets': with them on, the lift's metering limit-cycles at a 3:1 ratio under an upward overrunning load).  Flow into the chamber passes its check freely; flow out of it passes only as
      far as ``(p_chamber - p_t) + pilot_ratio (p_pilot - p_t)`` exceeds the setting, the poppet opening in
      proportion over ``counterbalance_band`` MPa to ``counterbalance_flow`` L/min at ``valve_dp`` (default
      ``valve_flow``): Sun Hydraulics' counterbalance cartridges ("pilot assist at port 3 lowers the effective
      setting of the relief at a rate determined by the pilot ratio"; set at least 1.3 times the largest load-induced
      pressure; standard ratios 3:1, 4.5:1, 10:1) with the spring chamber vented to tank (Sun's vented models;
      Hopsan's HydraulicOverCenterValve has the same opening law, ``p_1 - p_ref + a_ratio p_control``);
    - ``relief_pressure`` MPa (None: none, the default), ``relief_override`` MPa and ``relief_flow`` L/min (default
      the ``[hydraulics]`` table's): shock reliefs mounted at this actuator's cylinders, one on each chamber, beside
      the table's (a cushion or shock valve "located between the control valve and the actuator", which protects
      it with the valve in neutral; HydraForce's load-lowering blocks carry one "gasket mounted directly on the
      actuator", opening "under overload or shock conditions"): each cracks at ``relief_pressure`` and passes
      ``relief_flow`` at ``relief_override`` above it, in proportion (:meth:`Hydraulics.port_relief`; the
      corner rounded over 0.02 MPa, nothing at all below it).  A setting whose full flow, ``relief_pressure +
      relief_override``, is the cylinders' rating holds the chambers within it while the flow is within
      ``relief_flow`` (transverse-72's lift: 23 MPa, 1000 L/min at 25 MPa, docs/guides/control.md); a shock that
      asks more makes the cylinder give way further, as a real one does.

    ``A_a = count pi bore^2 / 4`` and ``A_b = count pi (bore^2 - rod^2) / 4`` (mm^2) are :attr:`areas`.
    """

    count: int = 1
    bore: float = 100.0
    rod: float = 70.0
    valve_flow: float = 100.0
    valve_dp: float = 3.5
    valve_bandwidth: float = 20.0
    dead_volume_a: float = 1.0
    dead_volume_b: float = 1.0
    leakage: float = 0.0
    friction_coulomb: float = 0.0
    friction_viscous: float = 0.0
    counterbalance_a: float = 0.0
    counterbalance_b: float = 0.0
    pilot_ratio: float = DEFAULT_PILOT_RATIO
    counterbalance_band: float = DEFAULT_COUNTERBALANCE_BAND
    counterbalance_flow: float | None = None
    relief_pressure: float | None = None
    relief_override: float | None = None
    relief_flow: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "count", checks.integer(self.count, "count", lo=1, hi=MAX_LIFT_CYLINDERS))
        for key, unit, hi in (("bore", "mm", MAX_LENGTH), ("rod", "mm", MAX_LENGTH), ("valve_flow", "L/min", MAX_FLOW),
                              ("valve_dp", "MPa", MAX_PRESSURE), ("valve_bandwidth", "Hz", MAX_BANDWIDTH),
                              ("dead_volume_a", "L", MAX_VOLUME), ("dead_volume_b", "L", MAX_VOLUME)):
            _checked(self, key, unit, hi)
        for key, unit, hi in (("leakage", "L/min/MPa", MAX_FLOW), ("friction_coulomb", "N", MAX_DRIVE_FORCE * 1e3),
                              ("friction_viscous", "N s/mm", MAX_DRIVE_FORCE * 1e3)):
            _checked(self, key, unit, hi, lo_open=False)
        if self.rod >= self.bore:
            raise InputError(f"rod = {self.rod:g} mm must be smaller than bore = {self.bore:g} mm", key="rod")
        for key in ("counterbalance_a", "counterbalance_b"):
            _checked(self, key, "MPa", MAX_PRESSURE, lo_open=False)
        for key, unit, hi in (("pilot_ratio", "", MAX_PILOT_RATIO), ("counterbalance_band", "MPa", MAX_PRESSURE)):
            _checked(self, key, unit, hi)
        object.__setattr__(self, "counterbalance_flow", self.valve_flow if self.counterbalance_flow is None
                           else self.counterbalance_flow)
        _checked(self, "counterbalance_flow", "L/min", MAX_FLOW)
        for key, unit, hi in (("relief_pressure", "MPa", MAX_PRESSURE), ("relief_override", "MPa", MAX_PRESSURE),
                              ("relief_flow", "L/min", MAX_FLOW)):
            if getattr(self, key) is not None:
                _checked(self, key, unit, hi)

    @property
    def counterbalanced(self) -> bool:
        """Whether a counterbalance valve sits in either line."""
        return self.counterbalance_a > 0.0 or self.counterbalance_b > 0.0

    @property
    def areas(self) -> tuple[float, float]:
        """The cap and rod-side (annulus) areas of all the cylinders together, mm^2."""
        return (self.count * np.pi * self.bore**2 / 4, self.count * np.pi * (self.bore**2 - self.rod**2) / 4)


@value_class
@dataclass(frozen=True, eq=False)
class Hydraulics:
    """The machine's hydraulics: one power unit feeding the valves of the slew, lift and sleeve actuators
    (a :class:`CylinderDrive` each).

    - ``supply_pressure`` MPa: the pump's pressure setting; ``pump`` ``"constant-pressure"`` (a pressure-
      compensated pump holding it) or ``"load-sensing"`` (holding the highest working port's pressure plus
      ``margin`` MPa, at most ``supply_pressure``); the compensator takes the flow from ``pump_flow`` (L/min,
      the pump's largest, which the valves share) down to none over the last ``compensator_band`` MPa;
    - ``tank_pressure`` MPa: the return line's;
    - ``bulk_modulus`` MPa: effective, the oil's with the hoses' and the entrained air's compliance;
    - ``relief_pressure`` MPa: the relief valves' setting, on the supply and on every chamber (port reliefs;
      an actuator's :class:`CylinderDrive` may add shock reliefs of its own at the cylinders);
      each passes ``relief_flow`` L/min (default ``pump_flow``) at ``relief_override`` MPa above its setting,
      in proportion, so a chamber stays below ``relief_pressure + relief_override`` while its flow is within
      ``relief_flow``;
    - ``supply_volume`` L: the oil between the pump and the valves;
    - ``laminar_dp`` MPa: below about this drop an orifice's flow turns from turbulent (``sqrt(dp)``) to laminar
      (``dp``), smoothly, so that no flow has an infinite slope in the pressure;
    - ``friction_velocity`` mm/s: the Coulomb friction changes sign over about this speed (``tanh(v / v_f)``);
    - ``stop_stiffness`` N/mm and ``stop_damping`` N s/mm: the end stops, a stiff spring and damper acting past a
      stroke's limit.

    Pressures are gauge (module docstring).  Every default is an assumed round value, printed by ``roadheader
    machine show``.
    """

    slew: CylinderDrive
    lift: CylinderDrive
    sleeve: CylinderDrive
    supply_pressure: float = 21.0
    tank_pressure: float = 0.3
    bulk_modulus: float = 1000.0
    relief_pressure: float = 25.0
    relief_override: float = 1.0
    relief_flow: float | None = None
    pump_flow: float = 250.0
    pump: str = "constant-pressure"
    margin: float = 2.0
    compensator_band: float = 0.5
    supply_volume: float = 2.0
    laminar_dp: float = 0.1
    friction_velocity: float = 1.0
    stop_stiffness: float = 1e6
    stop_damping: float = 1e4

    def __post_init__(self):
        for name in HYDRAULIC:
            if not isinstance(getattr(self, name), CylinderDrive):
                raise InputError(f"{name} must be a CylinderDrive, got {type(getattr(self, name)).__name__}", key=name)
        for key, unit, hi in (("supply_pressure", "MPa", MAX_PRESSURE), ("bulk_modulus", "MPa", MAX_BULK),
                              ("relief_pressure", "MPa", MAX_PRESSURE), ("relief_override", "MPa", MAX_PRESSURE),
                              ("pump_flow", "L/min", MAX_FLOW), ("margin", "MPa", MAX_PRESSURE),
                              ("compensator_band", "MPa", MAX_PRESSURE), ("supply_volume", "L", MAX_VOLUME),
                              ("laminar_dp", "MPa", MAX_PRESSURE), ("friction_velocity", "mm/s", MAX_LENGTH),
                              ("stop_stiffness", "N/mm", 1e12), ("stop_damping", "N s/mm", 1e12)):
            _checked(self, key, unit, hi)
        _checked(self, "tank_pressure", "MPa", MAX_PRESSURE, lo_open=False)
        object.__setattr__(self, "relief_flow", self.pump_flow if self.relief_flow is None else self.relief_flow)
        _checked(self, "relief_flow", "L/min", MAX_FLOW)
        checks.choice(self.pump, "pump", PUMPS)
        if self.tank_pressure >= self.supply_pressure:
            raise InputError(f"tank_pressure = {self.tank_pressure:g} MPa must be below supply_pressure = "
                             f"{self.supply_pressure:g} MPa", key="tank_pressure")
        for name in HYDRAULIC:
            d = self.drive(name)
            if d.relief_pressure is None and (d.relief_override is not None or d.relief_flow is not None):
                raise InputError(f"hydraulics.{name}: relief_override or relief_flow without relief_pressure; give the "
                                 "shock reliefs' setting (MPa)", key=f"{name}.relief_pressure")
            if d.relief_pressure is not None and d.relief_pressure < self.supply_pressure:
                raise InputError(f"hydraulics.{name}.relief_pressure = {d.relief_pressure:g} MPa is below "
                                 f"supply_pressure = {self.supply_pressure:g} MPa: its shock reliefs would pass the "
                                 "pump's flow to tank whenever its valve opens; give at least the supply's",
                                 key=f"{name}.relief_pressure")
        if self.bulk_modulus < 10.0:
            raise InputError(f"bulk_modulus = {self.bulk_modulus:g} MPa is no liquid's (mineral oil's is about "
                             "1400-1800 MPa, an effective one with hoses and air 500-1500); give at least 10 MPa",
                             key="bulk_modulus")

    def drive(self, name: str) -> CylinderDrive:
        """The :class:`CylinderDrive` of ``name`` (one of :data:`HYDRAULIC`)."""
        return getattr(self, checks.choice(name, "actuator", HYDRAULIC))

    def port_relief(self, name: str) -> tuple[float, float, float] | None:
        """The shock reliefs at actuator ``name``'s cylinders: cracking pressure MPa, override MPa and the flow L/min
        at it (:class:`CylinderDrive`'s ``relief_*``, the override and flow defaulting to this table's), or None."""
        d = self.drive(name)
        if d.relief_pressure is None:
            return None
        return tuple(float(getattr(self, k) if getattr(d, k) is None else getattr(d, k))
                     for k in ("relief_pressure", "relief_override", "relief_flow"))

    def lowest_relief(self, name: str) -> float:
        """The lowest relief setting on actuator ``name``'s chambers, MPa: its shock reliefs' or the table's."""
        port = self.port_relief(name)
        return self.relief_pressure if port is None else min(self.relief_pressure, port[0])


@value_class
@dataclass(frozen=True, eq=False)
class Actuators:
    """The machine's actuators (module docstring): ``lift``, its :class:`LiftCylinders` (default: one, no
    bore given), ``drives``, its installed :class:`Drives` (default: none known), and ``hydraulics``, its
    :class:`Hydraulics` (None: not given, so no forward dynamics)."""

    lift: LiftCylinders = field(default_factory=LiftCylinders)
    drives: Drives = field(default_factory=Drives)
    hydraulics: Hydraulics | None = None

    def __post_init__(self):
        if not isinstance(self.lift, LiftCylinders):
            raise InputError(f"lift must be a LiftCylinders, got {type(self.lift).__name__}", key="lift")
        if not isinstance(self.drives, Drives):
            raise InputError(f"drives must be a Drives, got {type(self.drives).__name__}", key="drives")
        if self.hydraulics is not None and not isinstance(self.hydraulics, Hydraulics):
            raise InputError(f"hydraulics must be a Hydraulics, got {type(self.hydraulics).__name__}",
                             key="hydraulics")
