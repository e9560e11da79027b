"""The fk job: forward kinematics of the states in a CSV, one output row per (state, pick)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError, RowError
from ..io.loaders import load_machine
from ..io.staging import Outputs
from ..io.tables import CsvTable, output_format, read_table_csv, write_table
from ..kinematics.forward import OUTPUT_NAMES, SLEW_ANGLE, STATE_NAMES, forward
from ..model.machine import Machine
from .job import Outcome, Progress, size_text, threads_used
from .outputs import result_table


@dataclass(frozen=True)
class FkRequest:
    """``roadheader fk``: the machine (file or preset), the states CSV, the output file and the options."""

    machine: str
    states: Path
    out: Path
    fmt: str | None = None
    keep_going: bool = False
    from_results: bool = False
    solver: str = "closed-form"
    threads: int = 1
    with_speed: bool = False


@dataclass
class FkReport:
    """Rows in and out, and the bad rows kept as NaN (``--keep-going``): their mask and first error."""

    n_states: int
    n_rows: int
    bad: np.ndarray
    first_error: str | None


def check_not_results(table: CsvTable) -> None:
    """A results file given as states: say how to feed it back instead of a column-name clash."""
    outputs = [h for h in table.header if h in OUTPUT_NAMES and h not in STATE_NAMES]
    if "pick" in table.header and outputs:
        raise InputError(f"{table.path}: this is a results file of simulate or fk (one row per state and pick, with "
                         f"computed columns {', '.join(outputs[:4])}...); fk reads actuator states, one row per "
                         "state: give --from-results to recompute it from its state columns, or keep only the "
                         "rows of one pick and the state columns (t, H or theta1, l_Y, l_S, ... and their rates)")


def from_results(table: CsvTable) -> CsvTable:
    """The rows of the first pick of a results file, without its computed columns: fk's input again."""
    if "pick" not in table.header:
        raise InputError(f"{table.path}: --from-results needs a results file with a 'pick' column")
    picks = table.column("pick")
    first = picks[0]
    # The computed columns go; theta1, omega1, alpha1 stay when they were the input slew (no H).
    keep = [k for k, h in enumerate(table.header) if h not in ("pick", "speed")
            and (h not in OUTPUT_NAMES or (h in SLEW_ANGLE and "H" not in table.header))]
    rows = [[row[k] for k in keep] for row, p in zip(table.cells, picks) if p == first]
    header = tuple(table.header[k] for k in keep)
    numeric = {h: np.array([float(r[i]) if r[i].strip() else np.nan for r in rows])
               for i, h in enumerate(header) if h in table.numeric}
    return CsvTable(table.path, header, rows, numeric, table.warnings)


def fk_job(req: FkRequest, out: Outputs, progress: Progress) -> Outcome:
    """The results of the states in ``req.states``, written to ``req.out`` (staged through ``out``)."""
    fmt = output_format(req.out, req.fmt)
    machine = load_machine(req.machine)
    table = read_table_csv(req.states, required=(), numeric=STATE_NAMES, what="actuator states")
    table = from_results(table) if req.from_results else table
    check_not_results(table)
    done = Outcome(warnings=list(table.warnings))
    threads = threads_used(req.threads, done.warnings)
    tmp = out.file(req.out)
    report = write_fk(req.out, tmp, machine, table, fmt, req.keep_going, req.solver, threads, req.with_speed)
    done.lines.append(f"wrote {req.out}: {report.n_rows} rows ({report.n_states} states x {machine.n_picks} "
                      f"pick(s)), {size_text(tmp.stat().st_size)}")
    if report.bad.any():
        done.warnings.append(f"{req.states}: {int(report.bad.sum())} of {report.n_states} rows had errors; their "
                             f"dependent columns are NaN (first: {report.first_error or 'a result overflowed'})")
    done.report = report
    return done


def write_fk(out_path: Path, tmp: Path, machine: Machine, table: CsvTable, fmt: str, keep_going: bool,
             solver: str = "closed-form", threads: int = 1, with_speed: bool = False) -> FkReport:
    """Write the results of the states in ``table`` to ``tmp`` (the staged ``out_path``)."""
    try:
        res = forward(machine, table.numeric, solver=solver, errors="nan" if keep_going else "raise", threads=threads)
    except RowError as exc:
        raise exc.relocated(f"{table.path}: row {exc.index + 1} (line {exc.index + 2}): ", exc.index) from None
    except InputError as exc:
        raise exc.located(f"{table.path}: ") from None
    # CSV keeps every input cell verbatim; Parquet stores the numeric ones (states or not) as numbers.
    inputs = {}
    for name in table.header:
        numbers = table.as_numbers(name) if fmt == "parquet" else None
        inputs[name] = numbers if numbers is not None else table.column(name)
    try:
        columns = result_table(inputs, res, ("speed",) if with_speed else ())
    except InputError as exc:
        raise exc.located(f"{table.path}: line 1: ") from None
    p = machine.n_picks
    computed = [columns[k].to_numpy(zero_copy_only=False) for k in columns if k not in table.header and k != "pick"]
    overflow = np.logical_or.reduce([~np.isfinite(a.reshape(-1, p)).all(axis=1) for a in computed]) & ~res.bad
    if overflow.any() and not keep_going:
        i = int(np.argmax(overflow))
        raise InputError(f"{table.path}: row {i + 1} (line {i + 2}): a result is NaN or infinite (the computation "
                         "overflowed); nothing was written")
    bad = res.bad | overflow
    first = min((err for _, err in res.issues), key=lambda e: e.index) if res.issues else None
    write_table(tmp, fmt, columns, shown=out_path)
    return FkReport(res.n_states, res.n_states * p, bad, None if first is None else f"row {first.index + 1}: {first}")
