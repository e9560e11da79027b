"""The ``roadheader`` command: a thin shell over the library.

Every error roadheader raises on purpose, and every usage error, is printed as one
``error: ...`` line on stderr with exit status 2; nothing is written then.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import click
import numpy as np

from . import __version__
from .errors import InputError, RoadheaderError, RowError
from .io import read_states_csv, result_columns, staged_directory, staged_file, write_csv
from .kinematics import forward
from .loop import SOLVERS
from .machine import describe_machine, load_machine
from .plots import save_paper_figures
from .scenario import load_scenario
from .simulation import CHUNK_STATES, actuator_names, simulate

PRESET = "paper-2016"
solver_option = click.option(
    "--solver", type=click.Choice(SOLVERS), default="closed-form", show_default=True,
    help="How the lift-cylinder loop is solved for theta2.")


def _warn(message: str) -> None:
    click.echo(f"warning: {message}", err=True)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="roadheader")
def cli() -> None:
    """Kinematics of horizontal-axis roadheaders (Bai, Ma, Ge 2016, as reconstructed in MODEL.md).

    Lengths mm, angles rad, time s; inertial frame at the slew axis O1, x forward, y up, z lateral.
    """


@cli.command("simulate")
@click.option("--machine", "-m", "machine_spec", default=PRESET, show_default=True, help="Machine TOML file or preset.")
@click.option("--scenario", "-s", "scenario_spec", default=PRESET, show_default=True,
              help="Scenario TOML file or preset (paper-2016, paper-2016-ends).")
@click.option("--out", "-o", "out_dir", default="roadheader-out", show_default=True, type=click.Path(path_type=Path),
              help="Directory for results.csv and the figures.")
@click.option("--figures/--no-figures", default=True, show_default=True, help="Draw the paper's Figures 4-7.")
@solver_option
def simulate_cmd(machine_spec: str, scenario_spec: str, out_dir: Path, figures: bool, solver: str) -> None:
    """Run a scenario: write DIR/results.csv and PNG figures after the paper's Figures 4-7."""
    machine, scenario = load_machine(machine_spec), load_scenario(scenario_spec)
    n = scenario.time_grid().size
    start = time.perf_counter()
    if n > CHUNK_STATES:
        with click.progressbar(length=n, label="simulating", file=sys.stderr, show_eta=True) as bar:
            sim = simulate(machine, scenario, solver=solver, progress=bar.update)
    else:
        sim = simulate(machine, scenario, solver=solver)
    elapsed = time.perf_counter() - start
    names = ("t",) + actuator_names(scenario)
    values = {"t": sim.t, **sim.actuators}
    header, columns = result_columns(names, [list(map(repr, values[k].tolist())) for k in names], sim.result)
    with staged_directory(out_dir) as tmp:
        write_csv(tmp / "results.csv", header, columns)
        written = save_paper_figures(sim.t, sim.result, tmp) if figures else []
    res = sim.result
    deg = np.degrees
    speed = res["speed"]
    click.echo(f"machine {machine.name} ({machine.source}); scenario {scenario.name} ({scenario.source})")
    click.echo(f"  {n} states x {machine.n_picks} pick(s): t = {sim.t[0]:g} .. {sim.t[-1]:g} s, "
               f"dt = {scenario.dt:g} s, loop solver {solver}, kinematics {elapsed:.3f} s")
    for k in ("theta2", "theta4"):
        click.echo(f"  {k}: {deg(res[k].min()):.4f} .. {deg(res[k].max()):.4f} deg")
    j = int(np.unravel_index(np.argmax(speed), speed.shape)[1])
    click.echo(f"  pick speed |v|: {speed.min():.4f} .. {speed.max():.4f} mm/s (max at pick {res.pick_names[j]})")
    click.echo(f"  wrote {out_dir / 'results.csv'}" + (f" and {len(written)} figures" if written else ""))
    for note in scenario.notes + machine.assumptions:
        click.echo(f"note: {note}")


@cli.command("fk")
@click.option("--machine", "-m", "machine_spec", required=True, help="Machine TOML file or preset.")
@click.option("--states", "states_path", required=True, type=click.Path(path_type=Path),
              help="CSV of actuator states (header row).")
@click.option("--out", "-o", "out_path", required=True, type=click.Path(path_type=Path), help="Output CSV.")
@click.option("--keep-going", is_flag=True,
              help="Rows with bad values get NaN in their dependent columns instead of failing the run.")
@solver_option
def fk_cmd(machine_spec: str, states_path: Path, out_path: Path, keep_going: bool, solver: str) -> None:
    """Forward kinematics of logged or planned actuator states: one output row per (state, pick)."""
    machine = load_machine(machine_spec)
    table = read_states_csv(states_path)
    for w in table.warnings:
        _warn(w)
    try:
        res = forward(machine, table.states, solver=solver, errors="nan" if keep_going else "raise")
    except RowError as exc:
        raise exc.relocated(f"{states_path}: row {exc.index + 1} (line {exc.index + 2}): ", exc.index) from None
    except InputError as exc:
        raise InputError(f"{states_path}: {exc}") from None
    if res.bad.any():
        first = min((err for _, err in res.issues), key=lambda err: err.index)
        _warn(f"{states_path}: {int(res.bad.sum())} of {res.n_states} rows had errors; their dependent columns "
              f"are NaN (first: row {first.index + 1}: {first})")
    columns = [[row[k] for row in table.cells] for k in range(len(table.header))]
    try:
        header, out_columns = result_columns(table.header, columns, res)
    except InputError as exc:
        raise InputError(f"{states_path}: line 1: {exc}") from None
    with staged_file(out_path) as tmp:
        write_csv(tmp, header, out_columns)


@cli.group("machine")
def machine_group() -> None:
    """Inspect machine descriptions."""


@machine_group.command("show")
@click.argument("machine_spec", default=PRESET, required=False)
def machine_show(machine_spec: str) -> None:
    """Print a machine's geometry, reachable l_Y interval and theta2 range, branch, limits, picks and assumptions."""
    click.echo(describe_machine(load_machine(machine_spec)))


def main(argv: list[str] | None = None) -> None:
    """Console entry point: maps every expected error to one ``error:`` line and exit status 2."""
    try:
        status = cli.main(args=argv, prog_name="roadheader", standalone_mode=False)
    except click.UsageError as exc:
        hint = f"; see '{exc.ctx.command_path} --help'" if exc.ctx is not None else ""
        click.echo(f"error: {exc.format_message()}{hint}", err=True)
        sys.exit(2)
    except click.Abort:
        click.echo("error: aborted", err=True)
        sys.exit(130)
    except RoadheaderError as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(2)
    except OSError as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(2)
    sys.exit(status or 0)
