"""``roadheader dynamics``: the forces, pressures and powers the actuators must supply."""

from __future__ import annotations

from pathlib import Path

import click

from ..io.loaders import load_machine, load_rock, load_scenario
from ..io.staging import Outputs
from ..io.tables import output_format, read_table_csv
from ..kinematics.forward import STATE_NAMES
from .app import cli, echo, solver_option, threads_option, threads_used, warn


@cli.command("dynamics")
@click.option("--machine", "-m", "machine_spec", required=True, help="Machine TOML file or preset (with [bodies.*]).")
@click.option("--scenario", "-s", "scenario_spec", default=None, help="Scenario TOML file or preset.")
@click.option("--states", "states_path", default=None, type=click.Path(path_type=Path),
              help="CSV of actuator states, one row per state (with t, s, for --rock).")
@click.option("--pick-forces", "forces_path", default=None, type=click.Path(path_type=Path),
              help="Pick forces (N, inertial): .csv or .parquet with pick, Fx, Fy, Fz per (state, pick), as "
                   "pick_loads.* of 'roadheader loads'.")
@click.option("--rock", "-r", "rock_spec", default=None,
              help="Compute the pick forces by cutting this rock (TOML file or preset), as 'roadheader loads'.")
@click.option("--out", "-o", "out_path", required=True, type=click.Path(path_type=Path),
              help="Output table: .csv or .parquet (or say --format); the figures go beside it.")
@click.option("--format", "fmt", type=click.Choice(("csv", "parquet")), default=None,
              help="Output format [default: by extension].")
@click.option("--figures/--no-figures", default=True, show_default=True,
              help="Draw the forces and power figures beside OUT (<stem>_forces.png, <stem>_power.png).")
@solver_option
@threads_option
def dynamics_cmd(machine_spec: str, scenario_spec: str | None, states_path: Path | None, forces_path: Path | None,
                 rock_spec: str | None, out_path: Path, fmt: str | None, figures: bool, solver: str,
                 threads: int) -> None:
    """Inverse dynamics: per state the slew torque and rack force, the lift-cylinder force and pressure, the
    sleeve force and the head torque, their powers, and each force's gravity, inertia and cutting parts."""
    from ..runs.dynamics import dynamics_lines, read_pick_forces, write_dynamics
    from ..runs.loads import table_inputs, table_states

    if (scenario_spec is None) == (states_path is None):
        raise click.UsageError("give one of --scenario or --states")
    if forces_path is not None and rock_spec is not None:
        raise click.UsageError("give --pick-forces or --rock, not both")
    fmt = output_format(out_path, fmt)
    machine = load_machine(machine_spec)
    rock = load_rock(rock_spec) if rock_spec is not None else None
    if states_path is not None:
        required = ("t",) if rock is not None else ()
        table = read_table_csv(states_path, required=required, numeric=STATE_NAMES + ("t",), what="actuator states")
        for w in table.warnings:
            warn(w)
        states = table_states(table, need_t=rock is not None)
        inputs, name, n = table_inputs(table, fmt), str(states_path), table.n_rows
    else:
        states, inputs = load_scenario(scenario_spec), None
        name, n = states.source, states.n_states
    forces = read_pick_forces(forces_path, machine, n) if forces_path is not None else None
    from ..runs.dynamics import FIGURES

    shown = {k: out_path.parent / f"{out_path.stem}_{k}.png" for k in FIGURES} if figures else {}
    with Outputs() as out:
        target = out.file(out_path)
        pictures = {k: out.file(path) for k, path in shown.items()} if figures else None
        report = write_dynamics(target, str(out_path), machine, states, fmt, pick_forces=forces, rock=rock,
                                inputs=inputs, name=name, figures=pictures, threads=threads_used(threads),
                                solver=solver)
    source = f"from cutting {rock.name}" if rock is not None else str(forces_path) if forces_path else "none"
    echo(f"machine {machine.name} ({machine.source}); states {name}; pick forces {source}")
    for line in dynamics_lines(report):
        echo(line)
    echo(f"  wrote {out_path}" + (f" and {', '.join(str(p) for p in shown.values())}" if shown else ""))
