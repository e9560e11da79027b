"""``roadheader dynamics``: the forces, pressures and powers the actuators must supply."""

from __future__ import annotations

from pathlib import Path

import click

from .app import cli, perform, solver_option, threads_option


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
    from ..runs.dynamics import DynamicsRequest, dynamics_job

    perform(dynamics_job, DynamicsRequest(machine=machine_spec, out=out_path, scenario=scenario_spec,
                                          states=states_path, pick_forces=forces_path, rock=rock_spec, fmt=fmt,
                                          figures=figures, solver=solver, threads=threads))
