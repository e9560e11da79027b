"""The machine show job: a machine's geometry, loop, limits, picks, mass properties and assumptions as text,
its picks as a table, its head as figures."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import fmt
from ..io.loaders import load_machine
from ..io.staging import Outputs
from ..kinematics.loop import stroke_range
from ..model.actuators import HYDRAULIC, STROKES, Drives, Hydraulics, LiftCylinders
from ..model.bodies import BODY_NAMES, Dynamics
from ..model.machine import LIMIT_KEYS, Machine
from .job import Outcome, Progress


@dataclass(frozen=True)
class MachineShowRequest:
    """``roadheader machine show``: the machine (file or preset), and where to write its pick table (a CSV) and
    its head figures (a directory), if anywhere."""

    machine: str
    picks_csv: Path | None = None
    figures: Path | None = None


def machine_show_job(req: MachineShowRequest, out: Outputs, progress: Progress) -> Outcome:
    """The description of ``req.machine``; its pick table and head figures, staged through ``out`` together
    (both are written, or neither)."""
    machine = load_machine(req.machine)
    done = Outcome(lines=[describe_machine(machine)])
    if req.picks_csv is not None:
        from ..io.tables import write_table
        from .outputs import picks_table

        write_table(out.file(req.picks_csv), "csv", picks_table(machine), shown=req.picks_csv)
        done.lines.append(f"wrote {req.picks_csv}: {machine.n_picks} picks (name, r1, radius, angle, axis, tip angle)")
    if req.figures is not None:
        from ..viz.plots import save_head_figures

        names = [f.name for f in save_head_figures(machine, out.directory(req.figures))]
        done.lines.append(f"wrote {len(names)} files into {req.figures}: {', '.join(names)}")
    done.report = machine
    return done


def _dynamics_lines(d: Dynamics, lift: LiftCylinders) -> list[str]:
    lines = [f"dynamics: gravity {fmt(d.gravity)} m/s^2, {lift.count} lift cylinder(s)"
             + (f", bore {lift.bore:g} mm" if lift.bore else "")
             + (f", rod {lift.rod:g} mm" if lift.rod else "")]
    for name, b in zip(BODY_NAMES, d.bodies):
        lines.append(f"  {name}: " + ("massless" if b is None else
                                      f"{b.mass:g} kg, com {fmt(b.com)} mm, inertia {fmt(b.inertia)} kg m^2"))
    return lines


def _drives_lines(d: Drives) -> list[str]:
    given = [(k, getattr(d, k), unit) for k, unit in (("head_power", "kW"), ("head_torque", "kN m"),
                                                      ("sleeve_thrust", "kN"), ("slew_force", "kN"),
                                                      ("cylinder_pressure", "MPa")) if getattr(d, k) is not None]
    if not given and not d.head_speeds:
        return ["drives: none given (no power, torque or force checks)"]
    torque = d.torque_limit
    motor = []
    if d.head_power is not None and d.head_speeds:
        w_s, T_b, s_b = d.motor()
        motor = [f"  head motor (Kloss): rated slip {fmt(d.motor_slip)}, breakdown {fmt(d.motor_breakdown)} x rated = "
                 f"{fmt(T_b * 1e-3, 4)} kN m at the head at slip {fmt(s_b, 4)}, synchronous {fmt(w_s * 30 / np.pi, 5)} rpm; "
                 f"drive inertia at the head {fmt(d.drive_inertia)} kg m^2"]
    return (["drives"] + [f"  {k} = {fmt(v)} {unit}" for k, v, unit in given]
            + ([f"  head_speeds = {fmt(d.head_speeds)} rpm"] if d.head_speeds else [])
            + [f"  efficiency = {fmt(d.efficiency)}, icr_k = {fmt(d.icr_k)}"]
            + ([f"  head torque limit {fmt(torque * 1e-3, 4)} kN m"] if torque is not None else []) + motor)


def _hydraulics_lines(h: Hydraulics | None) -> list[str]:
    if h is None:
        return ["hydraulics: none given (no forward dynamics: roadheader drive needs [hydraulics])"]
    lines = ["hydraulics (pressures gauge)",
             f"  pump {h.pump}: supply_pressure {fmt(h.supply_pressure)} MPa"
             + (f" (load-sensing margin {fmt(h.margin)} MPa)" if h.pump == "load-sensing" else "")
             + f", pump_flow {fmt(h.pump_flow)} L/min, compensator_band {fmt(h.compensator_band)} MPa, supply_volume "
               f"{fmt(h.supply_volume)} L, tank_pressure {fmt(h.tank_pressure)} MPa",
             f"  bulk_modulus {fmt(h.bulk_modulus)} MPa; relief_pressure {fmt(h.relief_pressure)} MPa, passing "
             f"{fmt(h.relief_flow)} L/min at {fmt(h.relief_override)} MPa above it; laminar_dp {fmt(h.laminar_dp)} MPa, "
             f"friction_velocity {fmt(h.friction_velocity)} mm/s, end stops {fmt(h.stop_stiffness)} N/mm, "
             f"{fmt(h.stop_damping)} N s/mm"]
    for name in HYDRAULIC:
        c = h.drive(name)
        a, b = c.areas
        port = h.port_relief(name)
        lines.append(f"  {name} ({STROKES[name]}): {c.count} x {fmt(c.bore)}/{fmt(c.rod)} mm (A_a {fmt(a, 5)}, A_b "
                     f"{fmt(b, 5)} mm^2); valve {fmt(c.valve_flow)} L/min at {fmt(c.valve_dp)} MPa per edge, "
                     f"{fmt(c.valve_bandwidth)} Hz; dead volumes {fmt(c.dead_volume_a)} / {fmt(c.dead_volume_b)} L; "
                     f"leakage {fmt(c.leakage)} L/min/MPa; friction {fmt(c.friction_coulomb)} N + "
                     f"{fmt(c.friction_viscous)} N s/mm"
                     + (f"; counterbalance valves cap {fmt(c.counterbalance_a)} / rod {fmt(c.counterbalance_b)} MPa "
                        f"(0: none), pilot ratio {fmt(c.pilot_ratio)}, open over {fmt(c.counterbalance_band)} MPa, "
                        f"{fmt(c.counterbalance_flow)} L/min at {fmt(c.valve_dp)} MPa" if c.counterbalanced else "")
                     + (f"; shock reliefs at the cylinders {fmt(port[0])} MPa, passing {fmt(port[2])} L/min at "
                        f"{fmt(port[1])} MPa above it" if port else ""))
    return lines


#: machine show lists at most this many picks one by one.
LIST_MAX_PICKS = 12


def describe_machine(machine: Machine) -> str:
    """The text ``roadheader machine show`` prints: geometry, loop range, branch, limits, picks, mass properties,
    drives, assumptions."""
    g = machine.geometry
    c = g.loop
    rng = stroke_range(g)
    deg = np.degrees
    lines = [
        f"machine {machine.name}  ({machine.source})",
        "geometry (mm; frames of MODEL.md: x forward, y up, z lateral)",
        f"  l_Z = {g.l_Z:g}    O1 -> O2 along turntable x",
        f"  l_J = {g.l_J:g}    O2 -> O6 along boom x",
        f"  r2  = {fmt(g.r2)}    O3 (head centre) from O7, boom frame",
        f"  r3  = {fmt(g.r3)}    O5 (cylinder rod hinge) from O2, boom frame",
        f"  r4  = {fmt(g.r4)}    O4 (cylinder base hinge) from O1, turntable frame",
        f"  pinion_radius rho = {g.pinion_radius:g}    theta1 = H / rho",
        "lift-cylinder loop",
        f"  reachable l_Y: [{rng['l_Y'][0]:.6f}, {rng['l_Y'][1]:.6f}] mm (both ends singular: cylinder in line with the boom pivot)",
        f"  theta2 over it: {deg(rng['theta2'][0]):.4f} .. {deg(rng['theta2'][1]):.4f} deg"
        f"  ({rng['theta2'][0]:.6f} .. {rng['theta2'][1]:.6f} rad)",
        f"  theta4 over it: {deg(rng['theta4'][0]):.4f} .. {deg(rng['theta4'][1]):.4f} deg",
        f"  branch: theta2 = phi {'+' if c.branch > 0 else '-'} acos(K3 / A), phi = {deg(c.phi):.4f} deg: "
        f"the root nearest theta2_guess = {g.theta2_guess:g} rad",
        "limits",
    ]
    given = [(k, getattr(machine.limits, k)) for k in LIMIT_KEYS if getattr(machine.limits, k) is not None]
    lines += [f"  {k} = [{v[0]:g}, {v[1]:g}] {'rad' if k == 'theta1' else 'mm'}" for k, v in given] or ["  none given"]
    radius = np.hypot(machine.r1[:, 0], machine.r1[:, 1])
    lines.append(f"picks: {machine.n_picks}  (radius about the head axis {radius.min():g} .. {radius.max():g} mm, "
                 f"axial z {machine.r1[:, 2].min():g} .. {machine.r1[:, 2].max():g} mm)")
    if machine.head is not None:
        h = machine.head
        lines.append(f"  cutting head: {h.starts} lines x {h.picks_per_line} picks"
                     f"{' x 2 heads (mirrored)' if h.mirror else ''}, lead {h.lead:g} mm/turn, phase {h.phase:g} rad, "
                     f"axial {h.axial[0]:g} .. {h.axial[1]:g} mm, tilt {h.tilt:g} rad, skew {h.skew:g} rad, "
                     f"tip angle {np.degrees(h.tip_angle):g} deg")
        lines += [f"    {s.shape} z = [{s.z0:g}, {s.z1:g}] mm: " + (
            f"radius {s.r0:g} -> {s.r1:g}" if s.shape == "cone" else
            f"radius {s.r0:g}" + (f", centre z = {s.center:g}" if s.shape == "sphere" else "")) for s in h.sections]
    listed = machine.pick_names[:LIST_MAX_PICKS]
    lines += [f"  {name}: r1 = {fmt(r)}" for name, r in zip(listed, machine.r1)]
    if machine.n_picks > LIST_MAX_PICKS:
        lines.append(f"  ... and {machine.n_picks - LIST_MAX_PICKS} more (--picks-csv FILE lists them all)")
    if machine.dynamics is not None:
        lines += _dynamics_lines(machine.dynamics, machine.actuators.lift)
    lines += _drives_lines(machine.actuators.drives)
    lines += _hydraulics_lines(machine.actuators.hydraulics)
    lines.append("assumptions")
    lines += [f"  - {a}" for a in machine.assumptions] or ["  - none beyond MODEL.md"]
    return "\n".join(lines)
