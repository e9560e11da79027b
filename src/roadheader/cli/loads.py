"""``roadheader loads``: what cutting costs: every pick's depth and force, the head's torque and power."""

from __future__ import annotations

from pathlib import Path

import click

from ..io.loaders import load_machine, load_rock, load_scenario
from ..io.staging import Outputs
from ..io.tables import read_table_csv
from ..kinematics.forward import STATE_NAMES
from .app import (
    PROGRESS_MIN_ROWS, FiniteFloat, cli, echo, format_option, progress, solver_option, threads_option, threads_used,
    warn,
)

resolution_option = click.option("--resolution", type=FiniteFloat(positive=True), default=None,
                                 help="Cell size of the rock grid, mm [default: 2.5].")


@cli.command("loads")
@click.option("--machine", "-m", "machine_spec", required=True, help="Machine TOML file or preset.")
@click.option("--scenario", "-s", "scenario_spec", default=None, help="Scenario TOML file or preset (cutting-cycle).")
@click.option("--states", "states_path", default=None, type=click.Path(path_type=Path),
              help="CSV of actuator states with their times t (s, strictly increasing), one row per state.")
@click.option("--rock", "-r", "rock_spec", required=True, help="Rock TOML file or preset (sandstone-60, ...).")
@click.option("--out", "-o", "out_dir", required=True, type=click.Path(path_type=Path),
              help="Directory for the loads tables and figures.")
@format_option
@resolution_option
@click.option("--figures/--no-figures", default=True, show_default=True, help="Draw the figures.")
@solver_option
@threads_option
def loads_cmd(machine_spec: str, scenario_spec: str | None, states_path: Path | None, rock_spec: str, out_dir: Path,
              fmt: str, resolution: float | None, figures: bool, solver: str, threads: int) -> None:
    """Cut a rock: DIR/pick_loads.csv (or .parquet), head_loads.csv, loads_summary.csv, pick_summary.csv, figures.

    The machine runs through the scenario (or the logged states, in the order of their t) against the rock,
    whose face is the rock file's [face] x; the rock surface is updated by every pick at every state.
    """
    from ..cutting.surface import DEFAULT_RESOLUTION
    from ..runs.loads import loads_lines, table_inputs, table_states, write_loads

    if (scenario_spec is None) == (states_path is None):
        raise click.UsageError("give one of --scenario or --states")
    machine, rock = load_machine(machine_spec), load_rock(rock_spec)
    if states_path is not None:
        table = read_table_csv(states_path, required=("t",), numeric=STATE_NAMES + ("t",), what="actuator states")
        for w in table.warnings:
            warn(w)
        states, inputs, name = table_states(table), table_inputs(table, fmt), str(states_path)
    else:
        states, inputs = load_scenario(scenario_spec), None
        name = states.source
    n = states.n_states if inputs is None else table.n_rows
    with Outputs() as out:
        tmp = out.directory(out_dir)
        with progress(n, "cutting", show=n * machine.n_picks > PROGRESS_MIN_ROWS) as bar:
            report = write_loads(tmp, machine, states, rock, fmt, resolution=resolution or DEFAULT_RESOLUTION,
                                 inputs=inputs, name=name, figures=figures, threads=threads_used(threads),
                                 solver=solver, progress=bar)
    echo(f"machine {machine.name} ({machine.source}); states {name}")
    for line in loads_lines(report):
        echo(line)
    echo(f"  wrote {len(report.files)} files into {out_dir}: " + ", ".join(report.files))
    for w in report.summary.warnings:
        warn(w)
    for note in rock.notes:
        echo(f"note: {note}")
