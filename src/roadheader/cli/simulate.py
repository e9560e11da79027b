"""``roadheader simulate``: a scenario through the kinematics (and optionally the loads and dynamics)."""

from __future__ import annotations

from pathlib import Path

import click

from ..io.loaders import load_machine, load_rock, load_scenario
from ..io.staging import Outputs
from .app import (
    PRESET, PROGRESS_MIN_ROWS, FiniteFloat, cli, echo, format_option, machine_option, progress, solver_option,
    speed_option, threads_option, threads_used, warn,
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
    from ..runs.simulate import note_lines, run_lines, write_run

    machine, scenario = load_machine(machine_spec), load_scenario(scenario_spec)
    rock = load_rock(rock_spec) if rock_spec is not None else None
    if dt is not None:
        scenario = scenario.replace(dt=dt)
    threads = threads_used(threads)
    extra = ("speed",) if with_speed else ()
    n = scenario.n_states
    lines = []
    costs = None
    with Outputs() as out:
        tmp = out.directory(out_dir)
        with progress(n, "simulating", show=n * machine.n_picks > PROGRESS_MIN_ROWS) as bar:
            report = write_run(tmp, machine, scenario, fmt, solver, threads, extra, figures, bar)
        lines += run_lines(report)
        if rock is not None or with_dynamics:
            from ..runs.dynamics import write_costs

            costs = write_costs(tmp, machine, scenario, rock, with_dynamics, fmt, figures=figures, threads=threads,
                                solver=solver)
            lines += costs.lines
            report.files += costs.files
        if with_view:
            from ..runs.view import scenario_page

            (tmp / "view.html").write_text(scenario_page(machine, scenario, None), encoding="utf-8")
            report.files.append("view.html")
    for line in lines:
        echo(line)
    echo(f"  wrote {len(report.files)} files into {out_dir}: " + ", ".join(report.files))
    for w in costs.warnings if costs is not None else ():
        warn(w)
    for line in note_lines(machine, scenario):
        echo(line)
