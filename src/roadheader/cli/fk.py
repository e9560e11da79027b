"""``roadheader fk``: forward kinematics of logged or planned actuator states."""

from __future__ import annotations

from pathlib import Path

import click

from ..io.loaders import load_machine
from ..io.staging import Outputs
from ..io.tables import output_format, read_table_csv
from ..kinematics.forward import STATE_NAMES
from .app import cli, solver_option, speed_option, threads_option, threads_used, warn


@cli.command("fk")
@click.option("--machine", "-m", "machine_spec", required=True, help="Machine TOML file or preset.")
@click.option("--states", "states_path", required=True, type=click.Path(path_type=Path),
              help="CSV of actuator states (header row), one row per state.")
@click.option("--out", "-o", "out_path", required=True, type=click.Path(path_type=Path),
              help="Output file: .csv or .parquet (or say --format).")
@click.option("--format", "fmt", type=click.Choice(("csv", "parquet")), default=None,
              help="Output format [default: by extension].")
@click.option("--keep-going", is_flag=True,
              help="Rows with bad values get NaN in their dependent columns instead of failing the run.")
@click.option("--from-results", is_flag=True,
              help="The states file is a results file of simulate/fk: recompute it from the rows of its first pick.")
@solver_option
@threads_option
@speed_option
def fk_cmd(machine_spec: str, states_path: Path, out_path: Path, fmt: str | None, keep_going: bool,
           from_results: bool, solver: str, threads: int, with_speed: bool) -> None:
    """Forward kinematics of logged or planned actuator states: one output row per (state, pick)."""
    from ..runs.fk import check_not_results, fk_job, from_results as results_states

    fmt = output_format(out_path, fmt)
    machine = load_machine(machine_spec)
    table = read_table_csv(states_path, required=(), numeric=STATE_NAMES, what="actuator states")
    table = results_states(table) if from_results else table
    check_not_results(table)
    for w in table.warnings:
        warn(w)
    with Outputs() as out:
        report = fk_job(out_path, out.file(out_path), machine, table, fmt, keep_going, solver, threads_used(threads),
                        with_speed)
    if report.bad.any():
        warn(f"{states_path}: {int(report.bad.sum())} of {report.n_states} rows had errors; their dependent "
             f"columns are NaN (first: {report.first_error or 'a result overflowed'})")
