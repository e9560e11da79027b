"""The ``roadheader`` command: a thin shell over the library.

Every error roadheader raises on purpose, and every usage error, is printed as one
``error: ...`` line on stderr with exit status 2; nothing is written then.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
import time
from pathlib import Path

import click
import numpy as np
import pyarrow as pa

from . import __version__
from .errors import InputError, RoadheaderError, RowError
from .ik import COND_WARN, inverse, pick_point
from .io import (
    FORMATS, TableWriter, output_format, pick_extremes_table, picks_table, read_results_states, read_states_csv,
    read_table_csv, result_table, staged_directory, staged_file, write_table,
)
from .kinematics import forward
from .loop import SOLVERS
from .machine import describe_machine, load_machine
from .plan import plan_coverage, plan_section
from .plots import figure_face_view, figure_side_view, save_head_figures, save_run_figures
from .scenario import load_scenario
from .section import load_section
from .simulation import RunSummary, actuator_states, decimated_times, iter_chunks, simulate
from .view import frame_indices, view_html
from .workspace import envelope, head_centre_reach, section_coverage, side_view

TARGET_NAMES = ("x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az")

PRESET = "paper-2016"
#: Output rows per chunk of a streamed run (states x picks); bounds memory whatever the duration.
ROWS_PER_CHUNK = 131_072
#: Runs with more rows than this show a progress bar.
PROGRESS_MIN_ROWS = 2_000_000
#: Figures draw at most this many states (every k-th); the files keep every state.
PLOT_MAX_STATES = 10_000
solver_option = click.option(
    "--solver", type=click.Choice(SOLVERS), default="closed-form", show_default=True,
    help="How the lift-cylinder loop is solved for theta2.")


def _warn(message: str) -> None:
    click.echo(f"warning: {message}", err=True)


def _in_row(exc: RowError, path: Path) -> RowError:
    """The row-level error located in the CSV it came from (rows from 1 after the header, and the line)."""
    return exc.relocated(f"{path}: row {exc.index + 1} (line {exc.index + 2}): ", exc.index)


def _warn_bad_rows(path: Path, bad: np.ndarray, issues, what: str) -> None:
    """With --keep-going: count the bad rows and show the first one's error."""
    if bad.any():
        first = min((err for _, err in issues), key=lambda err: err.index)
        _warn(f"{path}: {int(bad.sum())} of {len(bad)} {what} (first: row {first.index + 1}: {first})")


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="roadheader")
def cli() -> None:
    """Kinematics of horizontal-axis roadheaders (Bai, Ma, Ge 2016, as reconstructed in MODEL.md).

    Lengths mm, angles rad, time s; inertial frame at the slew axis O1, x forward, y up, z lateral.
    """


def _progress(n: int, label: str, show: bool):
    """A progress bar with ETA on stderr when ``show``, else a stand-in that does nothing."""
    if show:
        return click.progressbar(length=n, label=label, file=sys.stderr, show_eta=True, show_percent=True)
    return contextlib.nullcontext(_Quiet())


class _Quiet:
    def update(self, n: int) -> None:
        pass


speed_option = click.option("--with-speed", is_flag=True,
                            help="Add a column 'speed': the tip speed |v| (mm/s), the cutting speed.")
threads_option = click.option("--threads", type=click.IntRange(1), default=os.cpu_count() or 1, show_default=True,
                              help="Threads for the compiled kernel.")


@cli.command("simulate")
@click.option("--machine", "-m", "machine_spec", default=PRESET, show_default=True, help="Machine TOML file or preset.")
@click.option("--scenario", "-s", "scenario_spec", default=PRESET, show_default=True,
              help="Scenario TOML file or preset (paper-2016, paper-2016-ends).")
@click.option("--out", "-o", "out_dir", default="roadheader-out", show_default=True, type=click.Path(path_type=Path),
              help="Directory for the results, the per-pick extremes and the figures.")
@click.option("--format", "fmt", type=click.Choice(FORMATS), default="csv", show_default=True,
              help="results.csv or results.parquet.")
@click.option("--dt", type=click.FloatRange(min=0, min_open=True), default=None,
              help="Time step (s) instead of the scenario's.")
@click.option("--figures/--no-figures", default=True, show_default=True, help="Draw the figures.")
@click.option("--view", "with_view", is_flag=True, help="Also write DIR/view.html, the interactive 3-D view.")
@solver_option
@threads_option
@speed_option
def simulate_cmd(machine_spec: str, scenario_spec: str, out_dir: Path, fmt: str, dt: float | None, figures: bool,
                 with_view: bool, solver: str, threads: int, with_speed: bool) -> None:
    """Run a scenario: DIR/results.csv (or .parquet), DIR/pick_extremes.csv and figures after the paper's Figs. 4-7."""
    machine, scenario = load_machine(machine_spec), load_scenario(scenario_spec)
    if dt is not None:
        scenario = dataclasses.replace(scenario, dt=dt)
    extra = ("speed",) if with_speed else ()
    with staged_directory(out_dir) as tmp:
        summary, elapsed, written = _write_run(tmp, machine, scenario, fmt, solver, threads, extra, figures)
        if with_view:
            (tmp / "view.html").write_text(_scenario_page(machine, scenario, None), encoding="utf-8")
    _print_run(machine, scenario, summary, elapsed, solver, threads)
    click.echo(f"  wrote {out_dir / f'results.{fmt}'}, {out_dir / 'pick_extremes.csv'}"
               + (f" and {len(written)} figures" if written else "") + (" and view.html" if with_view else ""))
    for note in scenario.notes + machine.assumptions:
        click.echo(f"note: {note}")


def _write_run(tmp: Path, machine, scenario, fmt: str, solver: str, threads: int, extra=(), figures: bool = True):
    """Stream a run into ``tmp``: results, pick extremes and (optionally) the run figures."""
    t = scenario.time_grid()
    n, p = t.size, machine.n_picks
    chunk = max(1, ROWS_PER_CHUNK // p)
    start = time.perf_counter()
    summary = None
    with TableWriter(tmp / f"results.{fmt}", fmt) as writer, \
            _progress(n, "simulating", show=n * p > PROGRESS_MIN_ROWS) as bar:
        for part in iter_chunks(machine, scenario, t=t, chunk_states=chunk, solver=solver, threads=threads):
            writer.write(result_table({"t": part.t, **part.actuators}, part.result, extra))
            this = RunSummary.of(part)
            summary = this if summary is None else summary.merge(this)
            bar.update(part.t.size)
    elapsed = time.perf_counter() - start
    with TableWriter(tmp / "pick_extremes.csv", "csv") as writer:
        writer.write(pick_extremes_table(machine, summary))
    written = []
    if figures:
        shown = simulate(machine, scenario, t=decimated_times(t, PLOT_MAX_STATES), solver=solver, threads=threads)
        written = save_run_figures(shown.t, shown.result, tmp, decimated=shown.t.size < n)
    return summary, elapsed, written


def _print_run(machine, scenario, summary, elapsed: float, solver: str, threads: int) -> None:
    n, p = summary.n_states, machine.n_picks
    deg = np.degrees
    click.echo(f"machine {machine.name} ({machine.source}); scenario {scenario.name} ({scenario.source})")
    click.echo(f"  {n} states x {p} pick(s) = {n * p} rows: t = {summary.t[0]:g} .. {summary.t[1]:g} s, "
               f"dt = {scenario.dt:g} s, loop solver {solver}, {threads} thread(s), {elapsed:.2f} s")
    for k in ("theta2", "theta4"):
        lo, hi = getattr(summary, k)
        click.echo(f"  {k}: {deg(lo):.4f} .. {deg(hi):.4f} deg")
    j = int(np.argmax(summary.speed_max))
    click.echo(f"  pick speed |v|: {summary.speed_min.min():.4f} .. {summary.speed_max.max():.4f} mm/s "
               f"(max at pick {machine.pick_names[j]}, t = {summary.t_speed_max[j]:g} s)")


@cli.command("fk")
@click.option("--machine", "-m", "machine_spec", required=True, help="Machine TOML file or preset.")
@click.option("--states", "states_path", required=True, type=click.Path(path_type=Path),
              help="CSV of actuator states (header row).")
@click.option("--out", "-o", "out_path", required=True, type=click.Path(path_type=Path),
              help="Output file: .csv or .parquet (or say --format).")
@click.option("--format", "fmt", type=click.Choice(FORMATS), default=None, help="Output format [default: by extension].")
@click.option("--keep-going", is_flag=True,
              help="Rows with bad values get NaN in their dependent columns instead of failing the run.")
@solver_option
@threads_option
@speed_option
def fk_cmd(machine_spec: str, states_path: Path, out_path: Path, fmt: str | None, keep_going: bool, solver: str,
           threads: int, with_speed: bool) -> None:
    """Forward kinematics of logged or planned actuator states: one output row per (state, pick)."""
    fmt = output_format(out_path, fmt)
    machine = load_machine(machine_spec)
    table = read_states_csv(states_path)
    for w in table.warnings:
        _warn(w)
    try:
        res = forward(machine, table.states, solver=solver, errors="nan" if keep_going else "raise", threads=threads)
    except RowError as exc:
        raise _in_row(exc, states_path) from None
    except InputError as exc:
        raise InputError(f"{states_path}: {exc}") from None
    _warn_bad_rows(states_path, res.bad, res.issues, "rows had errors; their dependent columns are NaN")
    # CSV keeps every input cell verbatim; Parquet stores the state columns as numbers.
    inputs = {name: (table.states[name] if fmt == "parquet" and name in table.states
                     else [row[k] for row in table.cells]) for k, name in enumerate(table.header)}
    try:
        columns = result_table(inputs, res, ("speed",) if with_speed else ())
    except InputError as exc:
        raise InputError(f"{states_path}: line 1: {exc}") from None
    write_table(out_path, fmt, columns)


@cli.command("ik")
@click.option("--machine", "-m", "machine_spec", required=True, help="Machine TOML file or preset.")
@click.option("--targets", "targets_path", required=True, type=click.Path(path_type=Path),
              help="CSV with columns x, y, z (mm, inertial frame) and optional vx, vy, vz, ax, ay, az.")
@click.option("--out", "-o", "out_path", required=True, type=click.Path(path_type=Path), help="Output .csv or .parquet.")
@click.option("--pick", default=None, help="Drive this pick (at --theta3) to the targets instead of the head centre O3.")
@click.option("--theta3", type=float, default=0.0, show_default=True, help="Head angle for --pick, rad.")
@click.option("--keep-going", is_flag=True, help="Unreachable targets give NaN rows instead of failing the run.")
def ik_cmd(machine_spec: str, targets_path: Path, out_path: Path, pick: str | None, theta3: float,
           keep_going: bool) -> None:
    """Inverse kinematics: actuator strokes (and rates) for target points; the output is fk's input."""
    fmt = output_format(out_path, None)
    machine = load_machine(machine_spec)
    table = read_table_csv(targets_path, required=("x", "y", "z"), numeric=TARGET_NAMES, what="target points x, y, z (mm)")
    point = pick_point(machine, pick, theta3) if pick is not None else None
    cols = table.states
    vel = np.stack([cols[k] for k in ("vx", "vy", "vz")], -1) if "vx" in cols else None
    acc = np.stack([cols[k] for k in ("ax", "ay", "az")], -1) if "ax" in cols else None
    try:
        res = inverse(machine, np.stack([cols["x"], cols["y"], cols["z"]], -1), vel, acc, point=point,
                      errors="nan" if keep_going else "raise")
    except RowError as exc:
        raise _in_row(exc, targets_path) from None
    _warn_bad_rows(targets_path, res.bad, res.issues, "targets are unreachable; their rows are NaN")
    if res.cond[np.isfinite(res.cond)].max(initial=0) > COND_WARN:
        i = int(np.nanargmax(res.cond))
        _warn(f"{targets_path}: row {i + 1}: near-singular pose (Jacobian condition number {res.cond[i]:.3g})")
    # Target columns are carried as target_*, so that the output chains into fk without name clashes.
    out = {(f"target_{k}" if k in TARGET_NAMES else k): [row[j] for row in table.cells]
           for j, k in enumerate(table.header)}
    out.update({k: v for k, v in res.states().items() if k != "theta3" or point is not None})
    out["cond"] = res.cond
    write_table(out_path, fmt, {k: pa.array(v) for k, v in out.items()})


@cli.command("coverage")
@click.option("--machine", "-m", "machine_spec", required=True, help="Machine TOML file or preset (with [limits]).")
@click.option("--section", "section_spec", required=True, help="Section TOML file or preset (rect-4.5x3.5, arch-5x4).")
@click.option("--out", "-o", "out_dir", required=True, type=click.Path(path_type=Path), help="Directory for figures.")
def coverage_cmd(machine_spec: str, section_spec: str, out_dir: Path) -> None:
    """What the machine can cut of a design section from where it stands: face and side views, areas."""
    machine, section = load_machine(machine_spec), load_section(section_spec)
    env = envelope(machine, heading=section.heading)
    cov = section_coverage(machine, section, env)
    side_env = envelope(machine, view=side_view, heading=section.heading)
    reach = head_centre_reach(machine, heading=section.heading)
    side_reach = head_centre_reach(machine, view=side_view, heading=section.heading)
    with staged_directory(out_dir) as tmp:
        figure_face_view(cov, f"{machine.name} in {section.name}: face view", reach=reach).savefig(
            tmp / "coverage_face.png", dpi=120)
        top = cov.floor + section.outline.bounds[3]
        figure_side_view(side_env, side_reach, (cov.floor, top), f"{machine.name}: side view").savefig(
            tmp / "coverage_side.png", dpi=120)
        write_table(tmp / "coverage.csv", "csv", {k: pa.array([v]) for k, v in cov.summary().items()})
    _print_coverage(cov, "envelope")
    click.echo(f"  wrote {out_dir / 'coverage_face.png'}, coverage_side.png, coverage.csv")


def _print_coverage(cov, what: str) -> None:
    s = cov.summary()
    click.echo(f"  section {s['section_m2']:.3f} m^2 (floor at y = {cov.floor:.1f} mm): the {what} covers "
               f"{100 * s['covered_fraction']:.3f}%, leaves {s['uncovered_m2']:.4f} m^2 uncut, "
               f"over-cuts {s['overcut_m2']:.4f} m^2")


@cli.command("plan")
@click.option("--machine", "-m", "machine_spec", required=True, help="Machine TOML file or preset (with [limits]).")
@click.option("--section", "section_spec", required=True, help="Section TOML file or preset; its [plan] sets options.")
@click.option("--out", "-o", "out_dir", required=True, type=click.Path(path_type=Path),
              help="Directory for setpoints.csv, waypoints.csv, the simulated results and the figures.")
@click.option("--format", "fmt", type=click.Choice(FORMATS), default="csv", show_default=True, help="Results format.")
@threads_option
def plan_cmd(machine_spec: str, section_spec: str, out_dir: Path, fmt: str, threads: int) -> None:
    """Plan the S-shaped sweep that cuts a section, write fk-compatible setpoints, simulate them, report coverage."""
    machine, section = load_machine(machine_spec), load_section(section_spec)
    plan = plan_section(machine, section)
    cut, full = plan_coverage(machine, plan)
    scenario = plan.scenario
    with staged_directory(out_dir) as tmp:
        t = scenario.time_grid()
        setpoints = {"t": t, **actuator_states(scenario, t)}
        write_table(tmp / "setpoints.csv", "csv", {k: pa.array(v) for k, v in setpoints.items()})
        write_table(tmp / "waypoints.csv", "csv", {
            "u": pa.array(plan.waypoints[:, 0]), "v": pa.array(plan.waypoints[:, 1]), "H": pa.array(plan.H),
            "l_Y": pa.array(plan.l_Y), "l_S": pa.array(np.full(len(plan.H), plan.l_S))})
        summary, elapsed, written = _write_run(tmp, machine, scenario, fmt, "closed-form", threads)
        figure_face_view(cut, f"{machine.name}: plan for {section.name}", path=plan.waypoints,
                         cut_label="cut by the plan", beyond_label="over-cut").savefig(tmp / "plan_face.png", dpi=120)
        write_table(tmp / "coverage.csv", "csv", {k: pa.array([v]) for k, v in cut.summary().items()})
    reachable = full.covered.area
    click.echo(f"plan for {section.name} ({section.source}) on {machine.name}: {len(plan.waypoints) // 2} passes, "
               f"sleeve at l_S = {plan.l_S:g} mm, margin {plan.options.margin:g} mm")
    click.echo(f"  cutting time {plan.duration:.1f} s; bound by " + ", ".join(
        f"{k} {v:.1f} s" for k, v in plan.binding().items()))
    _print_coverage(cut, "plan")
    click.echo(f"  of the reachable design area ({reachable / 1e6:.3f} m^2) the plan cuts "
               f"{100 * cut.covered.area / reachable:.3f}%")
    click.echo(f"  wrote {out_dir}/setpoints.csv (fk input), waypoints.csv, results.{fmt}, pick_extremes.csv, "
               f"coverage.csv, plan_face.png and {len(written)} run figures")


@cli.command("view")
@click.option("--machine", "-m", "machine_spec", default=PRESET, show_default=True, help="Machine TOML file or preset.")
@click.option("--scenario", "-s", "scenario_spec", default=None, help="Scenario TOML file or preset [default: paper-2016].")
@click.option("--results", "results_path", type=click.Path(path_type=Path), default=None,
              help="A results .csv/.parquet of simulate or fk (of this machine) instead of a scenario.")
@click.option("--section", "section_spec", default=None, help="Add the face view of this section (machine needs [limits]).")
@click.option("--out", "-o", "out_path", required=True, type=click.Path(path_type=Path), help="The .html file to write.")
def view_cmd(machine_spec: str, scenario_spec: str | None, results_path: Path | None, section_spec: str | None,
             out_path: Path) -> None:
    """Write one self-contained HTML page (works offline) with the machine in 3-D, animated through a run."""
    if scenario_spec is not None and results_path is not None:
        raise InputError("give --scenario or --results, not both")
    machine = load_machine(machine_spec)
    if results_path is not None:
        t, states = read_results_states(results_path, machine)
        idx = frame_indices(t.size)
        res = forward(machine, {k: v[idx] for k, v in states.items()})
        page = _view_page(machine, t[idx], res, t.size, f"{machine.name}: {results_path.name}", section_spec)
    else:
        scenario = load_scenario(scenario_spec or PRESET)
        page = _scenario_page(machine, scenario, section_spec)
    with staged_file(out_path) as tmp:
        tmp.write_text(page, encoding="utf-8")
    click.echo(f"wrote {out_path} ({out_path.stat().st_size / 1e6:.1f} MB); open it in a browser, no network needed")


def _scenario_page(machine, scenario, section_spec: str | None) -> str:
    t = scenario.time_grid()
    idx = frame_indices(t.size)
    shown = simulate(machine, scenario, t=t[idx])
    return _view_page(machine, shown.t, shown.result, t.size, f"{machine.name}: {scenario.name}", section_spec)


def _view_page(machine, t, res, n_states: int, title: str, section_spec: str | None) -> str:
    coverage, heading = None, 0.0
    if section_spec is not None:
        section = load_section(section_spec)
        coverage, heading = section_coverage(machine, section), section.heading
    return view_html(machine, t, res, n_states, title, coverage, heading)


@cli.group("machine")
def machine_group() -> None:
    """Inspect machine descriptions."""


@machine_group.command("show")
@click.argument("machine_spec", default=PRESET, required=False)
@click.option("--picks-csv", type=click.Path(path_type=Path), help="Write every pick (name, r1, axis, radius) as CSV.")
@click.option("--figures", "figures_dir", type=click.Path(path_type=Path),
              help="Write the head layout (unrolled) and the head in 3-D as PNGs into this directory.")
def machine_show(machine_spec: str, picks_csv: Path | None, figures_dir: Path | None) -> None:
    """Print a machine's geometry, reachable l_Y interval and theta2 range, branch, limits, picks and assumptions."""
    machine = load_machine(machine_spec)
    if picks_csv is not None:
        write_table(picks_csv, "csv", picks_table(machine))
    if figures_dir is not None:
        with staged_directory(figures_dir) as tmp:
            save_head_figures(machine, tmp)
    click.echo(describe_machine(machine))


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
