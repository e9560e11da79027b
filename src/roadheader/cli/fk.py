"""``roadheader fk``: forward kinematics of logged or planned actuator states."""

from __future__ import annotations

from pathlib import Path

import click

from .app import cli, perform, solver_option, speed_option, threads_option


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
    from ..runs.fk import FkRequest, fk_job

    perform(fk_job, FkRequest(machine=machine_spec, states=states_path, out=out_path, fmt=fmt, keep_going=keep_going,
                              from_results=from_results, solver=solver, threads=threads, with_speed=with_speed))
