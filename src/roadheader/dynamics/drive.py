"""An open-loop drive of the machine: valve commands in, motion, pressures, flows, powers and (with a rock) the
loads of cutting out, with the rock in the loop.

:func:`drive` steps :class:`~roadheader.dynamics.forward.ForwardModel` with the compiled SDIRK2 integrator
(:mod:`~roadheader.dynamics.hydraulic`) on a fixed grid of step ``dt``.  With a rock, the head motor is on and at
every state the cutting kernel (:class:`~roadheader.cutting.stepper.RockStepper`) takes the head link that the
dynamics produced, cuts the rock surface and returns the rock's wrench on the picks, which acts on the bodies
over the next step (held constant over it: a first-order explicit coupling, whose error falls with ``dt`` --
the depth of cut comes from the motion, the motion from the forces).  The kernel is fed exactly the states and
times of the table :func:`drive` writes, so ``roadheader loads --states drive.csv`` gives the same loads.

The table (:attr:`Drive.table`, one row per state; lengths mm, angles rad, pressures MPa gauge, flows L/min,
forces N, powers kW) has the state columns every other command reads (``t, H, H_dot, H_ddot, l_Y, ..., theta3,
omega3, alpha3``), the commands ``u_H, u_Y, u_S``, the spools ``spool_H, ...``, per actuator X = H, Y, S
``p_a_X, p_b_X, Q_X`` (into the cap side), ``F_X`` (the net hydraulic force on the rods, pressures times areas
less friction), ``F_stop_X`` (the end stop's), the supply ``p_s`` and ``P_pump``, the motor's ``T_motor``
(N m) and ``P_motor`` (kW), and with a rock ``T3_cut, P_cut, n_cutting, dV`` (mm^3), ``V`` (m^3).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .. import checks
from ..cutting.rock import Rock
from ..cutting.surface import DEFAULT_RESOLUTION, RockSurface
from ..errors import InputError
from ..kinematics.forward import HEAD_STATES, LIFT, SLEEVE, SLEW_RACK
from ..model.actuators import HYDRAULIC, LETTERS
from ..model.bounds import MAX_TIME
from ..model.machine import Machine
from ..model.units import MM
from . import hydraulic as hk
from .forward import MPA, Commands, ForwardModel
from .plant import DEFAULT_DT, Plant, stall_speed

#: The most steps one run may take.
MAX_STEPS = 10_000_000
#: The state columns, in the order of every table of states (as ``roadheader dynamics --states`` reads them).
STATE_COLUMNS = SLEW_RACK + LIFT + SLEEVE + HEAD_STATES


@dataclass
class Drive:
    """A drive's results (module docstring): ``table`` (a :class:`pandas.DataFrame`, one row per state),
    ``energy`` (per state, J: kinetic, potential, every term of :data:`~roadheader.dynamics.hydraulic.ENERGY`
    integrated from the start, and the ``residual`` of the balance), ``summary`` (figures by name, in the units
    their names say), ``x`` ``(n, N_X)`` the SI states, ``model`` the :class:`ForwardModel` stepped; with a rock,
    ``surface`` the rock as the run left it and ``wrench`` ``(n, 6)`` the rock's wrench at O3 at each state (N, N m,
    inertial; held over the step after it)."""

    table: object
    energy: object
    summary: dict[str, float]
    x: np.ndarray
    model: ForwardModel
    surface: RockSurface | None = None
    wrench: np.ndarray | None = None
    warnings: list[str] = field(default_factory=list)


def time_grid(commands: Commands, duration: float | None, dt: float) -> np.ndarray:
    """``0, dt, 2 dt, ...`` to ``duration`` (s; default the commands' last time), the last step shortened to end
    there."""
    dt = checks.real(dt, "dt", unit="s", lo=0.0, lo_open=True, hi=1.0)
    if duration is None:
        duration = float(commands.t[-1])
        if duration <= 0:
            raise InputError("the commands end at t = 0: give a duration (s)", key="duration")
    duration = checks.real(duration, "duration", unit="s", lo=0.0, lo_open=True, hi=MAX_TIME)
    n = int(np.ceil(duration / dt - 1e-9))
    if n > MAX_STEPS:
        raise InputError(f"duration {duration:g} s at dt = {dt:g} s is {n} steps; at most {MAX_STEPS}: give a larger dt "
                         "or a shorter run", key="dt")
    t = np.arange(n + 1) * dt
    t[-1] = duration
    return t


def drive(machine: Machine, commands: Commands | dict, rock: Rock | None = None, *, duration: float | None = None,
          dt: float = DEFAULT_DT, start: dict[str, float] | None = None, motor: bool | None = None,
          resolution: float = DEFAULT_RESOLUTION) -> Drive:
    """Drive ``machine`` open loop (module docstring) from ``start`` (strokes ``H``, ``l_Y``, ``l_S`` mm; default the
    middle of each; at rest, the chambers in equilibrium with gravity) under ``commands`` (:class:`Commands`, or
    columns ``t, u_H, u_Y, u_S``) for ``duration`` s in steps of ``dt`` s, against ``rock`` (None: no cutting).
    ``motor``: the head motor on (default: when a rock is given).  Stepped by :class:`~roadheader.dynamics.plant.
    Plant`; without a rock, each stretch of constant commands is one compiled call.
    """
    if not isinstance(commands, Commands):
        commands = Commands.of(commands)
    t = time_grid(commands, duration, dt)
    plant = Plant(machine, rock, dt=dt, start=start, motor=motor, resolution=resolution, capacity=t.size)
    cmd = commands.at(t)
    # the stretches of equal step and command: a change of command, or the last step shortened to end at duration
    h = np.diff(t)
    cut = np.flatnonzero((np.abs(np.diff(cmd[:-1], axis=0)) > 0).any(axis=1) | (np.abs(np.diff(h)) > 1e-9 * dt)) + 1
    edges = np.concatenate(([0], cut, [h.size]))
    started = time.perf_counter()
    for a, b in zip(edges[:-1], edges[1:]):
        if not plant.step(cmd[a], steps=int(b - a), final=b == h.size, to=float(t[b])):
            break
    elapsed = time.perf_counter() - started
    out = _results(plant, elapsed)
    if plant.stalled is not None:
        T_b = machine.actuators.drives.motor()[1]
        out.warnings.append(f"the head stalled at t = {plant.stalled:g} s: the cutting torque pulled the motor out "
                            f"(its breakdown torque is {T_b / 1e3:.4g} kN m at the head; the speed fell below "
                            f"{stall_speed(plant.model) * 30 / np.pi:.4g} rpm), so the run stops there, as the motor's "
                            "overload protection would stop the machine; feed slower")
    return out


def _results(plant: Plant, elapsed: float) -> Drive:
    import pandas as pd

    rec = plant.records.arrays()
    model, x0, stats = plant.model, plant.x0, plant.stats
    t, cmd, xs, accel, auxs, energies, clamps = (rec[k] for k in ("t", "cmd", "x", "accel", "aux", "energy", "clamps"))
    cuts = rec["cut"] if plant.stepper is not None else None

    cols = {"t": t}
    for k, name in enumerate(("H", "l_Y", "l_S")):
        cols[name], cols[f"{name}_dot"], cols[f"{name}_ddot"] = xs[:, hk.Q0 + k] / MM, xs[:, hk.V0 + k] / MM, \
            accel[:, k] / MM
    cols["theta3"], cols["omega3"], cols["alpha3"] = xs[:, hk.Q0 + 3], xs[:, hk.V0 + 3], accel[:, 3]
    for k, name in enumerate(HYDRAULIC):
        X = LETTERS[name]
        cols[f"u_{X}"] = cmd[:, k]
        cols[f"spool_{X}"] = xs[:, hk.U0 + k]
    for k, name in enumerate(HYDRAULIC):
        X = LETTERS[name]
        cols[f"p_a_{X}"], cols[f"p_b_{X}"] = xs[:, hk.P0 + 2 * k] / MPA, xs[:, hk.P0 + 2 * k + 1] / MPA
        cols[f"Q_{X}"] = auxs[:, hk.AUX_Q_A + k] * 6e4
        cols[f"F_{X}"] = auxs[:, hk.AUX_F + k]
        cols[f"F_stop_{X}"] = auxs[:, hk.AUX_F_STOP + k]
    cols["p_s"] = xs[:, hk.P0 + 6] / MPA
    cols["P_pump"] = auxs[:, hk.AUX_POWER + hk.E_PUMP] / 1e3
    cols["T_motor"] = auxs[:, hk.AUX_T_MOTOR]
    cols["P_motor"] = auxs[:, hk.AUX_POWER + hk.E_MOTOR] / 1e3
    if cuts is not None:
        cols["T3_cut"], cols["P_cut"] = cuts[:, 6], cuts[:, 7]
        cols["n_cutting"] = cuts[:, 8].astype(np.int64)
        cols["dV"] = cuts[:, 9]
        cols["V"] = np.cumsum(cuts[:, 9]) * 1e-9
    table = pd.DataFrame(cols)
    kp = np.empty((t.size, 2))
    hk.kinetic_potential(xs, model.geo, model.par, model.mass, model.com, model.inertia, model.gravity, kp)
    energy = pd.DataFrame({"t": t, "kinetic": kp[:, 0] - kp[0, 0], "potential": kp[:, 1] - kp[0, 1],
                           **{name: energies[:, k] for k, name in enumerate(hk.ENERGY)}})
    sources = energy["pump"] + energy["motor"]
    sinks = energy["kinetic"] + energy["potential"] + sum(energy[name] for name in hk.ENERGY[2:])
    energy["residual"] = sources - sinks
    relief = np.repeat([model.hydraulics.lowest_relief(name) for name in HYDRAULIC], 2)     # per chamber, MPa
    p = xs[:, hk.P0:hk.P0 + 6] / MPA
    dt = np.diff(t, prepend=t[0])
    summary = {"duration_s": float(t[-1] - t[0]), "steps": int(t.size - 1), "dt_s": float(dt[1:].max()),
               "run_time_s": elapsed, "real_time_factor": float((t[-1] - t[0]) / elapsed) if elapsed > 0 else np.inf,
               "newton_per_step": float(stats[hk.S_NEWTON] / max(stats[hk.S_STEPS], 1)),
               "rhs_per_step": float(stats[hk.S_RHS] / max(stats[hk.S_STEPS], 1)),
               "jacobian_renewals": int(stats[hk.S_RENEWALS]), "step_halvings": int(stats[hk.S_HALVINGS])}
    for k, name in enumerate(HYDRAULIC):
        X = LETTERS[name]
        summary[f"start_p_a_{X}_MPa"], summary[f"start_p_b_{X}_MPa"] = x0[hk.P0 + 2 * k] / MPA, x0[hk.P0 + 2 * k + 1] / MPA
    for k, name in enumerate(HYDRAULIC):
        X = LETTERS[name]
        summary[f"p_a_{X}_peak_MPa"], summary[f"p_b_{X}_peak_MPa"] = float(p[:, 2 * k].max()), float(p[:, 2 * k + 1].max())
    summary["p_peak_MPa"] = float(p.max())
    summary["time_at_relief_s"] = float(dt[(p >= relief).any(axis=1)].sum())
    summary["cavitation_count"] = int(clamps.sum())
    for name in hk.ENERGY:
        summary[f"{name}_energy_kJ"] = float(energies[-1, hk.ENERGY.index(name)]) / 1e3
    summary["balance_residual_kJ"] = float(energy["residual"].iloc[-1]) / 1e3
    if cuts is not None:
        summary["volume_m3"] = float(cuts[:, 9].sum()) * 1e-9
        summary["cutting_energy_kernel_kJ"] = float(np.dot(cuts[:, 7], dt))
    summary["stalled_at_s"] = plant.stalled
    return Drive(table, energy, summary, xs.copy(), model, None if cuts is None else plant.stepper.surface,
                 None if cuts is None else cuts[:, :6].copy())
