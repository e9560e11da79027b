"""The machine file (TOML): its keys, and their translation into a :class:`~roadheader.model.machine.Machine`.

::

    name = "paper-2016"
    notes = ["..."]               # optional: what the values assume (machine show prints them)
    [geometry]                    # lengths mm, angles rad
    l_Z = 1270.0                  # O1 -> O2 along turntable x
    l_J = 696.0                   # O2 -> O6 along boom x
    r2 = [1360.0, 165.0, 0.0]     # O3 from O7, boom frame
    r3 = [20.0, -510.0, 0.0]      # O5 (rod hinge) from O2, boom frame
    r4 = [-618.0, -461.0, 0.0]    # O4 (base hinge) from O1, turntable frame
    pinion_radius = 1500.0        # rho, H = rho * theta1
    theta2_guess = 0.0            # optional: picks the assembly branch
    [[picks]]                     # explicit picks, and/or a [cutting_head]
    name = "paper"                # optional
    r1 = [79.0, 591.0, 515.0]     # pick tip from O3, head frame
    axis = [0.0, 1.0, 0.0]        # optional (default radial); tip_angle (rad), width (mm) optional too
    [limits]                      # optional, each [min, max]
    l_Y = [1900.0, 2400.0]
    [dynamics]                    # optional: gravity (m/s^2); and the lift cylinders (model/actuators.py):
    lift_cylinders = 2            #   how many identical cylinders l_Y stands for (default 1)
    cylinder_bore = 200.0         #   mm, optional: the pressure p_Y needs it
    cylinder_rod = 140.0          #   mm, optional, < bore: the rod-side (pulling) pressure needs it
    [bodies.boom]                 # optional, per body: mass (kg), com (mm, body frame), inertia (kg m^2)
    mass = 4000.0
    [drives]                      # optional, every key too (model/actuators.py Drives):
    head_power = 160.0            #   head motor rated power, kW
    efficiency = 0.9              #   motor -> head, (0, 1] (default 0.9, assumed)
    head_speeds = [40.0]          #   rpm, one per gear
    head_torque = 40.0            #   kN m (default: rated power at the head at the lowest speed)
    sleeve_thrust = 300.0         #   kN
    slew_force = 400.0            #   kN, at the slew rack
    cylinder_pressure = 25.0      #   MPa, the lift cylinders' pressure limit
    icr_k = 0.5                   #   k of ICR = k P / SE_opt (default 0.5, Rostami et al. 1994)
    motor_slip = 0.015            #   head motor's rated slip (default 0.015, assumed)
    motor_breakdown = 2.5         #   its breakdown / rated torque (default 2.5, assumed)
    drive_inertia = 3500.0        #   rotor and gears at the head axis, kg m^2 (default 0)
    [hydraulics]                  # optional: the forward dynamics' drives (model/actuators.py Hydraulics);
    supply_pressure = 21.0        #   MPa gauge; pump = "constant-pressure" | "load-sensing" (margin MPa)
    bulk_modulus = 1000.0         #   MPa, effective
    relief_pressure = 25.0        #   MPa; relief_override (1.0 MPa) at relief_flow (default pump_flow)
    pump_flow = 250.0             #   L/min, shared by the valves
    [hydraulics.lift]             # and [hydraulics.slew], [hydraulics.sleeve]: count, bore, rod (mm; the lift's
    valve_flow = 150.0            #   default to [dynamics]), valve_flow L/min at valve_dp MPa per edge,
    dead_volume_a = 2.0           #   valve_bandwidth Hz, dead volumes L, leakage L/min/MPa,
    dead_volume_b = 2.0           #   friction_coulomb N, friction_viscous N s/mm; counterbalance_a, _b MPa
    counterbalance_a = 25.0       #   (over-centre valves' settings, 0: none), pilot_ratio (3), counterbalance_band
    counterbalance_b = 25.0       #   MPa (3), counterbalance_flow L/min at valve_dp (default valve_flow);
    relief_pressure = 23.0        #   shock reliefs at its cylinders (default none): relief_pressure and
    relief_override = 2.0         #   relief_override MPa, relief_flow L/min (default: [hydraulics]' own)
    relief_flow = 1000.0

``[dynamics]`` and ``[bodies]`` make the machine's mass properties (:class:`~roadheader.model.bodies.Dynamics`:
gravity and the bodies); the lift-cylinder keys of ``[dynamics]`` and the ``[drives]`` table make its
actuators (:class:`~roadheader.model.actuators.Actuators`), which a machine has even without mass properties.

The schema checks types and structure; every range and consistency check is the domain objects' own
(:mod:`roadheader.model`), so a machine made in code is checked the same way.  Their errors are located here
as ``file: key: message``.
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import Field, model_validator

from ...errors import InputError
from ...model.actuators import (
    DEFAULT_COUNTERBALANCE_BAND, DEFAULT_DRIVE_EFFICIENCY, DEFAULT_ICR_K, DEFAULT_MOTOR_BREAKDOWN, DEFAULT_MOTOR_SLIP,
    DEFAULT_PILOT_RATIO, HYDRAULIC, Actuators, CylinderDrive, Drives, Hydraulics, LiftCylinders,
)
from ...model.bodies import BODY_NAMES, Dynamics, RigidBody
from ...model.geometry import Geometry
from ...model.head import CuttingHead, ProfileSection
from ...model.machine import Limits, Machine
from ...model.picks import DEFAULT_PICK_WIDTH, DEFAULT_TIP_ANGLE, Picks
from ..tomlfile import Strict, build, validate

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Pair = Annotated[list[float], Field(min_length=2, max_length=2)]
Inertia = Annotated[list[float], Field(min_length=6, max_length=6)]


class _GeometryFile(Strict):
    l_Z: float = Field(description="O1 -> O2 along turntable x, mm > 0")
    l_J: float = Field(description="O2 -> O6 along boom x, mm > 0")
    r2: Vec3 = Field(description="O3 (head centre) from O7 in the boom frame, [x, y, z] mm")
    r3: Vec3 = Field(description="O5 (cylinder rod hinge) from O2 in the boom frame, [x, y, z] mm")
    r4: Vec3 = Field(description="O4 (cylinder base hinge) from O1 in the turntable frame, [x, y, z] mm")
    pinion_radius: float = Field(description="slew pinion pitch radius rho (H = rho theta1), mm > 0")
    theta2_guess: float = Field(0.0, description="boom angle (rad) near the assembled pose; selects the branch")


class _PickFile(Strict):
    name: str | None = Field(None, min_length=1, description="pick name (default: its 1-based position)")
    r1: Vec3 = Field(description="pick tip from O3 in the head frame, [x, y, z] mm")
    axis: Vec3 | None = Field(None, description="pick axis direction in the head frame (default: radial)")
    tip_angle: float | None = Field(None, description="full cone angle of the pick, rad, 0 < angle < pi "
                                                       "(default 80 deg)")
    width: float | None = Field(None, description="length of the band the pick cuts along the head axis, mm >= 0 "
                                                   "(default 25)")


class _LimitsFile(Strict):
    l_Y: Pair | None = Field(None, description="[min, max] lift-cylinder length, mm")
    l_S: Pair | None = Field(None, description="[min, max] slip-sleeve stroke, mm")
    H: Pair | None = Field(None, description="[min, max] slew rack displacement, mm")
    theta1: Pair | None = Field(None, description="[min, max] slew angle, rad")


class _SectionFile(Strict):
    shape: str = Field(description='"cylinder", "cone" or "sphere"')
    z: Pair = Field(description="[z0, z1] axial extent of the section from O3 along the head axis, mm, 0 <= z0 < z1")
    radius: float | Pair = Field(
        description="tip radius mm (cylinder), [r at z0, r at z1] (cone), or the sphere's radius (sphere)")
    center: float | None = Field(None, description="sphere only: axial position of the sphere's centre, mm")

    @model_validator(mode="after")
    def _forms(self):
        pair = isinstance(self.radius, list)
        if self.shape in ("cylinder", "cone", "sphere") and pair != (self.shape == "cone"):
            raise ValueError(f"a {self.shape} takes radius = " + ("[r0, r1]" if self.shape == "cone" else "one number"))
        if (self.center is not None) != (self.shape == "sphere"):
            raise ValueError("center (mm) is given for a sphere section, and only for one")
        return self

    def build(self) -> ProfileSection:
        if isinstance(self.radius, list):
            return ProfileSection(self.shape, *self.z, self.radius[0], self.radius[1])
        return ProfileSection(self.shape, *self.z, self.radius, center=self.center or 0.0)


class CuttingHeadFile(Strict):
    """The ``[cutting_head]`` table of a machine file (see :mod:`roadheader.model.head`)."""

    starts: int = Field(description="number of helical lines (>= 1)")
    picks_per_line: int = Field(description="picks on each line (>= 1)")
    lead: float | None = Field(None, description="axial advance per turn of a line, mm, non-zero (sign = hand)")
    helix_angle: float | None = Field(None, description="line's angle to the plane of rotation at the largest radius, "
                                                         "rad, 0 < |beta| < pi/2")
    phase: float = Field(0.0, description="angle of line 1's first pick, rad")
    mirror: bool = Field(False, description="add the mirrored head on the other side of the boom")
    tilt: float = Field(0.0, description="pick axis turned from radial towards the cutting direction, rad")
    skew: float = Field(0.0, description="pick axis turned towards +z, rad")
    tip_angle: float = Field(DEFAULT_TIP_ANGLE, description="the picks' full cone angle, rad (default 80 deg)")
    axial: Pair | None = Field(None, description="[z_first, z_last] axial range of the picks, mm, inside the profile")
    profile: list[_SectionFile] = Field(min_length=1, description="one or more [[cutting_head.profile]] sections")

    @model_validator(mode="after")
    def _helix(self):
        if (self.lead is None) == (self.helix_angle is None):
            raise ValueError("give the helix as lead (mm per turn) or as helix_angle (rad), one of the two")
        return self

    def build(self, source: str) -> CuttingHead:
        sections = tuple(build(s.build, source, f"cutting_head.profile[{i}]") for i, s in enumerate(self.profile))
        kw = dict(starts=self.starts, picks_per_line=self.picks_per_line, phase=self.phase, mirror=self.mirror,
                  tilt=self.tilt, skew=self.skew, tip_angle=self.tip_angle)
        if self.lead is not None:
            return build(lambda: CuttingHead(lead=self.lead, sections=sections, axial=self.axial, **kw), source,
                         "cutting_head")
        return build(lambda: CuttingHead.from_helix_angle(self.helix_angle, sections, self.axial, **kw), source,
                     "cutting_head")


class _BodyFile(Strict):
    mass: float = Field(description="mass, kg >= 0")
    com: Vec3 = Field([0.0, 0.0, 0.0], description="centre of mass in the body's frame, [x, y, z] mm")
    inertia: Inertia = Field([0.0] * 6, description="[Ixx, Iyy, Izz, Ixy, Ixz, Iyz] kg m^2 about the centre of mass, "
                                                    "body axes (tensor entries: Ixy = -integral(x y dm))")


class _BodiesFile(Strict):
    turntable: _BodyFile | None = Field(None, description="origin O1, axes R1")
    boom: _BodyFile | None = Field(None, description="origin O2, axes R1 R2")
    sleeve: _BodyFile | None = Field(None, description="origin O7, axes R1 R2: sleeve, motor, gearbox")
    head: _BodyFile | None = Field(None, description="origin O3, axes R1 R2 R3")
    cylinder_barrel: _BodyFile | None = Field(None, description="origin O4, axes R1 R4, x from O4 towards O5")
    cylinder_rod: _BodyFile | None = Field(None, description="origin O5, axes R1 R4")


class _DynamicsFile(Strict):
    gravity: Vec3 = Field([0.0, -9.81, 0.0], description="gravity in the inertial frame, m/s^2")
    lift_cylinders: int = Field(1, description="how many identical cylinders l_Y stands for (>= 1)")
    cylinder_bore: float | None = Field(None, description="lift-cylinder bore, mm (the pressure p_Y needs it)")
    cylinder_rod: float | None = Field(None, description="lift-cylinder rod diameter, mm, < bore (the rod-side "
                                                         "pressure needs it)")


class _DrivesFile(Strict):
    head_power: float | None = Field(None, description="head (cutting) motor rated power, kW > 0")
    efficiency: float = Field(DEFAULT_DRIVE_EFFICIENCY, description="head drive efficiency, motor -> head, (0, 1]")
    head_speeds: list[float] = Field([], description="head speed(s), rpm > 0, one per gear")
    head_torque: float | None = Field(None, description="largest head torque, kN m > 0 (default: rated power at the "
                                                        "head at the lowest speed)")
    sleeve_thrust: float | None = Field(None, description="largest sleeve thrust along the boom, kN > 0")
    slew_force: float | None = Field(None, description="largest slew rack force, kN > 0")
    cylinder_pressure: float | None = Field(None, description="lift-cylinder pressure limit, MPa > 0")
    icr_k: float = Field(DEFAULT_ICR_K, description="energy-transfer ratio k of ICR = k P / SE_opt, (0, 1]")
    motor_slip: float = Field(DEFAULT_MOTOR_SLIP, description="head motor's rated slip, (0, 0.5]")
    motor_breakdown: float = Field(DEFAULT_MOTOR_BREAKDOWN, description="head motor's breakdown over rated torque, > 1")
    drive_inertia: float = Field(0.0, description="motor rotor and gears reflected to the head axis, kg m^2")


class _CylinderDriveFile(Strict):
    count: int | None = Field(None, description="identical cylinders the stroke stands for (default 1; lift: "
                                                "[dynamics] lift_cylinders)")
    bore: float | None = Field(None, description="cylinder bore, mm (lift: default [dynamics] cylinder_bore)")
    rod: float | None = Field(None, description="rod diameter, mm, < bore (lift: default [dynamics] cylinder_rod)")
    valve_flow: float = Field(description="L/min through one metering edge fully open at valve_dp")
    valve_dp: float = Field(3.5, description="MPa per metering edge at which valve_flow is rated")
    valve_bandwidth: float = Field(20.0, description="Hz, the spool's first-order lag")
    dead_volume_a: float = Field(description="L, hose and dead volume of the cap sides, all cylinders together")
    dead_volume_b: float = Field(description="L, hose and dead volume of the rod sides, all cylinders together")
    leakage: float = Field(0.0, description="L/min/MPa, internal leakage from cap to rod side")
    friction_coulomb: float = Field(0.0, description="N, all cylinders together")
    friction_viscous: float = Field(0.0, description="N s/mm, all cylinders together")
    counterbalance_a: float = Field(0.0, description="MPa, setting of a counterbalance valve in the cap-side line, "
                                                     "piloted by the rod side (0: none)")
    counterbalance_b: float = Field(0.0, description="MPa, setting of a counterbalance valve in the rod-side line, "
                                                     "piloted by the cap side (0: none)")
    pilot_ratio: float = Field(DEFAULT_PILOT_RATIO, description="the counterbalance valves' pilot ratio")
    counterbalance_band: float = Field(DEFAULT_COUNTERBALANCE_BAND, description="MPa over the setting at which a "
                                                                                "counterbalance valve is fully open")
    counterbalance_flow: float | None = Field(None, description="L/min a counterbalance valve fully open passes at "
                                                                "valve_dp (default valve_flow)")
    relief_pressure: float | None = Field(None, description="MPa, cracking pressure of shock reliefs at this "
                                                            "actuator's cylinders, beside the table's (default: none)")
    relief_override: float | None = Field(None, description="MPa above it at which a shock relief passes relief_flow "
                                                            "(default [hydraulics] relief_override)")
    relief_flow: float | None = Field(None, description="L/min a shock relief passes at its override (default "
                                                        "[hydraulics] relief_flow)")


class _HydraulicsFile(Strict):
    supply_pressure: float = Field(description="MPa, the pump's pressure setting (gauge)")
    pump: str = Field("constant-pressure", description='"constant-pressure" or "load-sensing"')
    margin: float = Field(2.0, description="MPa, a load-sensing pump's margin above the highest working port")
    tank_pressure: float = Field(0.3, description="MPa, the return line's pressure")
    bulk_modulus: float = Field(description="MPa, effective: oil with hose and entrained-air compliance")
    relief_pressure: float = Field(description="MPa, the relief valves' setting (supply and every chamber)")
    relief_override: float = Field(1.0, description="MPa above the setting at which a relief passes relief_flow")
    relief_flow: float | None = Field(None, description="L/min a relief passes at its override (default pump_flow)")
    pump_flow: float = Field(description="L/min, the pump's largest flow, shared by the valves")
    compensator_band: float = Field(0.5, description="MPa below the setting over which the pump's flow falls to 0")
    supply_volume: float = Field(2.0, description="L of oil between pump and valves")
    laminar_dp: float = Field(0.1, description="MPa, the orifices' laminar zone near zero pressure drop")
    friction_velocity: float = Field(1.0, description="mm/s over which the Coulomb friction changes sign")
    stop_stiffness: float = Field(1e6, description="N/mm, the end stops' stiffness past a stroke's limit")
    stop_damping: float = Field(1e4, description="N s/mm, the end stops' damping")
    slew: _CylinderDriveFile
    lift: _CylinderDriveFile
    sleeve: _CylinderDriveFile


class _MachineFile(Strict):
    name: str = Field(min_length=1, description="machine name")
    notes: list[str] = Field([], description="what the machine's values assume, one sentence each")
    geometry: _GeometryFile
    picks: list[_PickFile] = Field([], description="[[picks]] tables with r1 = [x, y, z] mm")
    cutting_head: CuttingHeadFile | None = None
    limits: _LimitsFile = _LimitsFile()
    dynamics: _DynamicsFile | None = None
    bodies: _BodiesFile | None = None
    drives: _DrivesFile | None = None
    hydraulics: _HydraulicsFile | None = None

    @model_validator(mode="after")
    def _some_picks(self):
        if not self.picks and self.cutting_head is None:
            raise ValueError("no picks: give [[picks]] tables (r1 = [x, y, z] mm) and/or a [cutting_head]")
        return self


def _explicit_picks(spec: _MachineFile, source: str) -> Picks:
    if not spec.picks:
        return Picks.none()
    names = [p.name if p.name is not None else str(i) for i, p in enumerate(spec.picks, start=1)]
    nan3 = [np.nan] * 3
    return build(lambda: Picks.explicit(
        names, [p.r1 for p in spec.picks], [p.axis if p.axis is not None else nan3 for p in spec.picks],
        [p.tip_angle if p.tip_angle is not None else DEFAULT_TIP_ANGLE for p in spec.picks],
        [p.width if p.width is not None else DEFAULT_PICK_WIDTH for p in spec.picks]), source, "picks")


def _dynamics(spec: _MachineFile, source: str) -> Dynamics | None:
    if spec.dynamics is None and spec.bodies is None:
        return None
    d = spec.dynamics or _DynamicsFile()
    bodies = {}
    for name in BODY_NAMES:
        b = getattr(spec.bodies, name) if spec.bodies is not None else None
        if b is not None:
            bodies[name] = build(lambda b=b: RigidBody(b.mass, b.com, b.inertia), source, f"bodies.{name}")
    return build(lambda: Dynamics.of(bodies, gravity=d.gravity), source, "dynamics")


def _actuators(spec: _MachineFile, source: str) -> Actuators:
    d = spec.dynamics or _DynamicsFile()
    lift = build(lambda: LiftCylinders(d.lift_cylinders, d.cylinder_bore, d.cylinder_rod), source, "dynamics")
    v = spec.drives or _DrivesFile()
    drives = build(lambda: Drives(v.head_power, v.efficiency, tuple(v.head_speeds), v.head_torque, v.sleeve_thrust,
                                  v.slew_force, v.cylinder_pressure, v.icr_k, v.motor_slip, v.motor_breakdown,
                                  v.drive_inertia), source, "drives")
    return Actuators(lift=lift, drives=drives, hydraulics=_hydraulics(spec, lift, source))


def _hydraulics(spec: _MachineFile, lift: LiftCylinders, source: str) -> Hydraulics | None:
    h = spec.hydraulics
    if h is None:
        return None
    drives = {}
    for name in HYDRAULIC:
        d = getattr(h, name)
        sizes = {"count": d.count, "bore": d.bore, "rod": d.rod}
        if name == "lift":   # the [dynamics] lift keys, unless given here too (then they must agree)
            for key, value, dkey in (("count", lift.count, "lift_cylinders"), ("bore", lift.bore, "cylinder_bore"),
                                     ("rod", lift.rod, "cylinder_rod")):
                if sizes[key] is None:
                    sizes[key] = value
                elif value is not None and spec.dynamics is not None and sizes[key] != value:
                    raise InputError(f"{source}: hydraulics.lift.{key} = {sizes[key]:g} disagrees with [dynamics] "
                                     f"{dkey} = {value:g}; give it in one place", key=f"hydraulics.lift.{key}")
        for key in ("bore", "rod"):
            if sizes[key] is None:
                raise InputError(f"{source}: hydraulics.{name}.{key}: missing; give the cylinders' {key} diameter (mm)"
                                 + (" here or in [dynamics] as cylinder_" + key if name == "lift" else ""),
                                 key=f"hydraulics.{name}.{key}")
        kw = d.model_dump(exclude={"count", "bore", "rod"})
        drives[name] = build(lambda kw=kw, sizes=sizes: CylinderDrive(count=sizes["count"] or 1, bore=sizes["bore"],
                                                                       rod=sizes["rod"], **kw),
                             source, f"hydraulics.{name}")
    top = h.model_dump(exclude=set(HYDRAULIC))
    return build(lambda: Hydraulics(**drives, **top), source, "hydraulics")


def machine_from_file_data(data: dict, source: str) -> Machine:
    """Build a :class:`Machine` from parsed TOML ``data``; ``source`` names it in errors.

    Its ``assumptions`` are the file's ``notes``, then a sentence for each default the file relies on.
    """
    spec = validate(_MachineFile, data, source)
    g = spec.geometry
    geometry = build(lambda: Geometry(l_Z=g.l_Z, l_J=g.l_J, r2=g.r2, r3=g.r3, r4=g.r4, pinion_radius=g.pinion_radius,
                                      theta2_guess=g.theta2_guess), source, "geometry")
    head = spec.cutting_head.build(source) if spec.cutting_head is not None else None
    picks = _explicit_picks(spec, source)
    limits = build(lambda: Limits(**spec.limits.model_dump()), source, "limits")
    notes = list(spec.notes)
    if "theta2_guess" not in data["geometry"]:
        notes.append("theta2_guess not given: 0 rad is used to select the assembly branch.")
    if head is not None and "tilt" not in data["cutting_head"] and "skew" not in data["cutting_head"]:
        notes.append("cutting_head tilt and skew not given: pick axes are radial (tilt = skew = 0).")
    if spec.drives is not None:
        given = data["drives"]
        if "efficiency" not in given and spec.drives.head_power is not None:
            notes.append(f"drives efficiency not given: {DEFAULT_DRIVE_EFFICIENCY:g} (motor to head) is assumed.")
        if "icr_k" not in given:
            notes.append(f"drives icr_k not given: k = {DEFAULT_ICR_K:g} of ICR = k P / SE_opt (Rostami et al. 1994: "
                         "0.45 to 0.55 for roadheaders).")
    if spec.hydraulics is not None:
        given = data["hydraulics"]
        defaults = [f"{k} = {v:g}" for k, v in spec.hydraulics.model_dump(exclude=set(HYDRAULIC)).items()
                    if k not in given and isinstance(v, float)]
        if defaults:
            notes.append("hydraulics defaults (assumed round values, not from a source): " + ", ".join(defaults) + ".")
    dynamics, actuators = _dynamics(spec, source), _actuators(spec, source)
    try:
        return Machine(spec.name, geometry, picks, head, limits, dynamics, actuators, source, tuple(notes))
    except InputError as exc:
        key = {"names": "picks"}.get(exc.key, exc.key)
        raise exc.located(f"{source}: {key + ': ' if key else ''}") from None
