"""``roadheader simulate``: a scenario through the kinematics (and optionally the loads and dynamics)."""

from __future__ import annotations

from pathlib import Path

import click

from .app import (
    PRESET, FiniteFloat, cli, format_option, machine_option, perform, solver_option, speed_option, threads_option,
)


@cli.command("simulate")
@machine_option
@click.option("--scenario", "-s", "scenario_spec", default=PRESET, show_default=True,
              help="Scenario TOML file or preset (paper-2016, paper-2016-ends, ...).")
@click.option("--out", "-o", "out_dir", default="roadheader-out", show_default=True, type=click.Path(path_type=Path),
              help="Directory for the results, the per-pick extremes and the figures.")
@format_option
@click.option("--dt", type=FiniteFloat(positive=True), default=None, help="Time step (s) instead of the scenario's.")
@click.option("--figures/--no-figures", default=True, show_default=True, help="Draw the figures.")
@click.option("--view", "with_view", is_flag=True, help="Also write DIR/view.html, the interactive 3-D view.")
@click.option("--rock", "rock_spec", default=None,
              help="Also compute the cutting loads in this rock (TOML file or preset), as 'roadheader loads'.")
@click.option("--dynamics", "with_dynamics", is_flag=True,
              help="Also compute the actuator forces (DIR/dynamics.csv), as 'roadheader dynamics'.")
@solver_option
@threads_option
@speed_option
def simulate_cmd(machine_spec: str, scenario_spec: str, out_dir: Path, fmt: str, dt: float | None, figures: bool,
                 with_view: bool, rock_spec: str | None, with_dynamics: bool, solver: str, threads: int,
                 with_speed: bool) -> None:
    """Run a scenario: DIR/results.csv (or .parquet), DIR/pick_extremes.csv and figures after the paper's Figs. 4-7."""
    from ..runs.simulate import SimulateRequest, simulate_job

    perform(simulate_job, SimulateRequest(
        machine=machine_spec, scenario=scenario_spec, out=out_dir, fmt=fmt, dt=dt, figures=figures, view=with_view,
        rock=rock_spec, dynamics=with_dynamics, solver=solver, threads=threads, with_speed=with_speed))
