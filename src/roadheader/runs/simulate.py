"""The simulate job: a scenario on a machine, streamed to ``results.csv|parquet``, ``pick_extremes.csv`` and the
run figures (after the paper's Figures 4-7), and the summary it prints.

Long runs stream chunk by chunk (:func:`~roadheader.motion.simulation.iter_chunks`), so memory stays bounded
whatever the duration; figures are drawn from at most :data:`PLOT_MAX_STATES` states of the run.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..io.loaders import load_machine, load_rock, load_scenario
from ..io.staging import Outputs
from ..model.machine import Machine
from ..motion.scenario import Scenario
from ..motion.simulation import RunSummary, decimated_times, iter_chunks, simulate
from .job import PROGRESS_MIN_ROWS, Outcome, Progress as ProgressChannel, effective_threads, threads_used
from .outputs import pick_extremes_table, require_finite, result_table

#: Output rows per chunk of a streamed run (states x picks); bounds memory whatever the duration.
ROWS_PER_CHUNK = 131_072
#: Figures draw at most this many states (every k-th); the files keep every state.
PLOT_MAX_STATES = 10_000

Progress = Callable[[int], None]


@dataclass
class RunReport:
    """What a run did: its ``summary``, the seconds spent computing and writing (``elapsed``, after the
    kernel was loaded), the loop ``solver``, the ``threads`` used and the ``files`` written (names)."""

    machine: Machine
    scenario: Scenario
    summary: RunSummary
    elapsed: float
    solver: str
    threads: int
    files: list[str] = field(default_factory=list)


def write_run(directory: Path, machine: Machine, scenario: Scenario, fmt: str, solver: str = "closed-form",
              threads: int = 1, extra: tuple[str, ...] = (), figures: bool = True,
              progress: Progress | None = None) -> RunReport:
    """Stream a run into ``directory`` (a staged directory): ``results.<fmt>``, ``pick_extremes.csv`` and, with
    ``figures``, the run figures.  ``progress(n)`` is told of every ``n`` states done."""
    from ..io.tables import TableWriter

    threads = effective_threads(threads)
    n, p = scenario.n_states, machine.n_picks
    chunk = max(1, ROWS_PER_CHUNK // p)
    next(iter_chunks(machine, scenario, t=scenario.times(0, 1), solver=solver))  # load the kernel: not timed
    start = time.perf_counter()
    summary = None
    results = f"results.{fmt}"
    with TableWriter(directory / results, fmt, shown=results) as writer:
        for part in iter_chunks(machine, scenario, chunk_states=chunk, solver=solver, threads=threads):
            columns = result_table({"t": part.t, **part.actuators}, part.result, extra)
            require_finite(columns, p, lambda i, t=part.t: f"{scenario.source}: at t = {t[i]:.10g} s: ")
            writer.write(columns)
            this = RunSummary.of(part)
            summary = this if summary is None else summary.merge(this)
            if progress is not None:
                progress(part.t.size)
    elapsed = time.perf_counter() - start
    from ..io.tables import write_table

    write_table(directory / "pick_extremes.csv", "csv", pick_extremes_table(machine, summary))
    files = [results, "pick_extremes.csv"]
    if figures:
        from ..viz.plots import save_run_figures

        shown = simulate(machine, scenario, t=decimated_times(n, scenario.dt, PLOT_MAX_STATES), solver=solver,
                         threads=threads)
        files += [f.name for f in save_run_figures(shown.t, shown.result, directory, decimated=shown.t.size < n)]
    return RunReport(machine, scenario, summary, elapsed, solver, threads, files)


def run_lines(report: RunReport) -> list[str]:
    """The summary ``simulate`` prints."""
    s, m = report.summary, report.machine
    n, p = s.n_states, m.n_picks
    deg = np.degrees
    lines = [f"machine {m.name} ({m.source}); scenario {report.scenario.name} ({report.scenario.source})",
             f"  {n} states x {p} pick(s) = {n * p} rows: t = {s.t[0]:g} .. {s.t[1]:g} s, "
             f"dt = {report.scenario.dt:g} s, loop solver {report.solver}, {report.threads} thread(s), "
             f"{report.elapsed:.2f} s"]
    for k in ("theta2", "theta4"):
        lo, hi = getattr(s, k)
        lines.append(f"  {k}: {deg(lo):.4f} .. {deg(hi):.4f} deg")
    j = int(np.argmax(s.speed_max))
    lines.append(f"  pick speed |v|: {s.speed_min.min():.4f} .. {s.speed_max.max():.4f} mm/s "
                 f"(max at pick {m.pick_names[j]}, t = {s.t_speed_max[j]:g} s)")
    return lines


def note_lines(machine: Machine, scenario: Scenario) -> list[str]:
    """The assumptions behind a run, one ``note:`` line each."""
    return [f"note: {note}" for note in scenario.notes + machine.assumptions]


@dataclass(frozen=True)
class SimulateRequest:
    """``roadheader simulate``: the machine and scenario (files or presets), where to write and how."""

    machine: str
    scenario: str
    out: Path
    fmt: str = "csv"
    dt: float | None = None
    figures: bool = True
    view: bool = False
    rock: str | None = None
    dynamics: bool = False
    solver: str = "closed-form"
    threads: int = 1
    with_speed: bool = False


def simulate_job(req: SimulateRequest, out: Outputs, progress: ProgressChannel) -> Outcome:
    """The run into ``req.out`` (staged through ``out``), with its loads, dynamics and view when asked."""
    machine, scenario = load_machine(req.machine), load_scenario(req.scenario)
    rock = load_rock(req.rock) if req.rock is not None else None
    if req.dt is not None:
        scenario = scenario.replace(dt=req.dt)
    done = Outcome()
    threads = threads_used(req.threads, done.warnings)
    extra = ("speed",) if req.with_speed else ()
    n = scenario.n_states
    tmp = out.directory(req.out)
    with progress(n, "simulating", n * machine.n_picks > PROGRESS_MIN_ROWS) as bar:
        report = write_run(tmp, machine, scenario, req.fmt, req.solver, threads, extra, req.figures, bar)
    done.lines += run_lines(report)
    if rock is not None or req.dynamics:
        from .dynamics import write_costs

        costs = write_costs(tmp, machine, scenario, rock, req.dynamics, req.fmt, figures=req.figures,
                            threads=threads, solver=req.solver)
        done.lines += costs.lines
        done.warnings += costs.warnings
        report.files += costs.files
    if req.view:
        from .view import scenario_page

        (tmp / "view.html").write_text(scenario_page(machine, scenario, None), encoding="utf-8")
        report.files.append("view.html")
    done.lines.append(f"  wrote {len(report.files)} files into {req.out}: " + ", ".join(report.files))
    done.lines += note_lines(machine, scenario)
    done.report = report
    return done
