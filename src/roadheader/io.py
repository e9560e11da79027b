"""Tables in and out: the state CSV that ``fk`` reads, the result CSV that ``fk`` and ``simulate`` write.

No kinematics here.  Every output file is written to a temporary name beside its
destination and renamed into place only when complete, so a failed run never
leaves a half-written file.  Outputs are CSV or Parquet, streamed chunk by chunk
through pyarrow's writers (bounded memory, C++ speed); CSV floats are the
shortest text that reads back to the same double, never rounded.
"""

from __future__ import annotations

import contextlib
import csv
import os
import re
import shutil
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from .errors import InputError
from .kinematics import OUTPUT_NAMES, STATE_NAMES, ForwardResult
from .machine import Machine
from .simulation import RunSummary


@dataclass(frozen=True)
class StateTable:
    """A state CSV: its ``header``, the raw ``cells`` of each row (kept verbatim for the output),
    and the state columns parsed to float ``(n_rows,)`` arrays (empty cells are NaN)."""

    path: str
    header: tuple[str, ...]
    cells: list[list[str]]
    states: dict[str, np.ndarray]
    warnings: tuple[str, ...] = ()

    @property
    def n_rows(self) -> int:
        return len(self.cells)


def _loose(name: str) -> str:
    return name.replace("_", "").replace(" ", "").lower()


def read_states_csv(path: str | Path) -> StateTable:
    """Read a state CSV for ``fk``: :func:`read_table_csv` with the state names as the numeric columns."""
    return read_table_csv(path, required=(), numeric=STATE_NAMES, what="actuator states")


def read_table_csv(path: str | Path, required: Sequence[str], numeric: Sequence[str], what: str) -> StateTable:
    """Read a CSV (header row; columns in any order; columns not in ``numeric`` kept as text).

    ``numeric`` columns are parsed to float arrays in ``.states``; ``required`` ones must be present.

    Raises :class:`InputError` naming the file, and the row (1 = first data row,
    line numbers counted from the header as line 1) and column, for: a missing or
    unreadable file, no header, duplicate or empty column names, ragged rows, no
    data rows, or a state cell that is not a number.  Empty cells become NaN and are
    reported later, per row, by the kinematics.
    """
    source = str(path)
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            rows = list(csv.reader(f))
    except FileNotFoundError:
        raise InputError(f"{source}: no such file; give a CSV of {what} with a header row") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"{source}: cannot read as a CSV file: {exc}") from None
    rows = [r for r in rows if any(cell.strip() for cell in r)]
    if not rows:
        raise InputError(f"{source}: empty file; need a header row naming the columns, then data rows")
    header = tuple(name.strip() for name in rows[0])
    if "" in header:
        raise InputError(f"{source}: line 1: column {header.index('') + 1} has no name; every column needs one")
    dupes = sorted({h for h in header if header.count(h) > 1})
    if dupes:
        raise InputError(f"{source}: line 1: duplicate column(s) {', '.join(dupes)}; each name once")
    cells = rows[1:]
    if not cells:
        raise InputError(f"{source}: no data rows after the header")
    for i, row in enumerate(cells, start=1):
        if len(row) != len(header):
            raise InputError(f"{source}: row {i} (line {i + 1}) has {len(row)} cells; the header has {len(header)}")
    missing = [k for k in required if k not in header]
    if missing:
        raise InputError(f"{source}: line 1: missing required column(s) {', '.join(missing)}; have {', '.join(header)}")
    states = {}
    for col, name in enumerate(header):
        if name not in numeric:
            continue
        texts = [row[col].strip() for row in cells]
        try:
            states[name] = np.array([float(x) if x else np.nan for x in texts])
        except ValueError:
            i = next(i for i, x in enumerate(texts) if x and not _is_float(x))
            raise InputError(f"{source}: row {i + 1} (line {i + 2}), column {name}: {texts[i]!r} is not a number") from None
    known = {_loose(n): n for n in numeric}
    warnings = tuple(
        f"{source}: column {h!r} is not one of the numeric columns and is carried through unchanged; "
        f"did you mean {known[_loose(h)]!r}?" for h in header if h not in numeric and _loose(h) in known
    )
    return StateTable(source, header, cells, states, warnings)


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def result_table(inputs: Mapping[str, Sequence], result: ForwardResult, extra: Sequence[str] = ()) -> dict[str, pa.Array]:
    """The output rows of ``fk``/``simulate`` as columns: one row per (state, pick), state-major, picks in machine order.

    ``inputs`` maps each input column to its n_states values (floats, or text kept
    verbatim).  The columns are the inputs, then ``pick`` and the
    :data:`~roadheader.kinematics.OUTPUT_NAMES` (less the slew names given as
    inputs, which are the same quantity), then the ``extra`` result quantities
    (e.g. ``"speed"``, the tip speed |v|).  An extra input column named like an
    output is an :class:`InputError`.
    """
    n_picks = len(result.pick_names)
    n_states = result.n_states
    table: dict[str, pa.Array] = {}
    rows = None
    for name, values in inputs.items():
        if isinstance(values, np.ndarray):
            table[name] = pa.array(np.repeat(values, n_picks))
        else:  # text, kept verbatim
            rows = pa.array(np.repeat(np.arange(n_states), n_picks)) if rows is None else rows
            table[name] = pa.array(values, type=pa.string()).take(rows)
    derived = ["pick"] + [name for name in OUTPUT_NAMES if not (name in inputs and name in STATE_NAMES)] + list(extra)
    for name in derived:
        if name in table:
            raise InputError(
                f"input column {name!r} has the name of a computed output column; rename it (e.g. {name}_measured)")
        if name == "pick":
            indices = pa.array(np.tile(np.arange(n_picks, dtype=np.int32), n_states))
            table[name] = pa.DictionaryArray.from_arrays(indices, pa.array(result.pick_names))
            continue
        values = result[name]
        table[name] = pa.array(np.repeat(values, n_picks) if values.ndim == 1 else values.ravel())
    return table


FORMATS = ("csv", "parquet")
_SUFFIXES = {".csv": "csv", ".parquet": "parquet", ".pq": "parquet"}
_STRUCTURAL = re.compile(r'[,"\r\n]')


def output_format(path: str | Path, given: str | None) -> str:
    """``given`` if set, else the format named by ``path``'s extension; :class:`InputError` if neither says."""
    if given is not None:
        return given
    fmt = _SUFFIXES.get(Path(path).suffix.lower())
    if fmt is None:
        raise InputError(f"{path}: cannot tell the output format from the extension; "
                         f"use .csv or .parquet, or --format {'|'.join(FORMATS)}")
    return fmt


class TableWriter:
    """Streams tables of one schema to a CSV or Parquet file, chunk by chunk.

    CSV: a header row, then the rows; floats in the shortest form that reads back to
    the same double; text quoted only where it must be.  Parquet: the same columns
    and types (``pick`` dictionary-encoded).  Use :func:`staged_file` around it so
    that a failed run leaves no file.
    """

    def __init__(self, path: str | Path, fmt: str):
        if fmt not in FORMATS:
            raise InputError(f"format {fmt!r}; valid: {', '.join(FORMATS)}")
        self.path, self.fmt = Path(path), fmt
        self._writer = None

    def write(self, columns: Mapping[str, pa.Array]) -> None:
        table = pa.table(dict(columns))
        if self._writer is None:
            self._open(table)
        self._writer.write_table(table.cast(self._schema) if table.schema != self._schema else table)

    def _open(self, table: pa.Table) -> None:
        self._schema = table.schema
        if self.fmt == "parquet":
            self._writer = pq.ParquetWriter(self.path, table.schema)
            return
        text = [table[name] for name in table.column_names
                if pa.types.is_string(table[name].type) or pa.types.is_dictionary(table[name].type)]
        quote = any(_STRUCTURAL.search(str(v)) for column in text for v in _distinct(column)) or any(
            _STRUCTURAL.search(name) for name in table.column_names)
        with open(self.path, "w", newline="", encoding="utf-8") as f:
            csv.writer(f, lineterminator="\n").writerow(table.column_names)
        self._file = open(self.path, "ab")
        self._writer = pacsv.CSVWriter(self._file, table.schema, write_options=pacsv.WriteOptions(
            include_header=False, quoting_style="needed" if quote else "none"))

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            if self.fmt == "csv":
                self._file.close()

    def __enter__(self) -> TableWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _distinct(column: pa.ChunkedArray) -> list:
    chunk = column.combine_chunks()
    if pa.types.is_dictionary(chunk.type):
        return chunk.dictionary.to_pylist()
    return pc.unique(chunk).to_pylist()


def write_table(path: str | Path, fmt: str, columns: Mapping[str, pa.Array]) -> None:
    """Write one table to ``path`` atomically (staged)."""
    with staged_file(path) as tmp, TableWriter(tmp, fmt) as writer:
        writer.write(columns)


@contextlib.contextmanager
def staged_file(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path``, on failure it is removed."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{path}: is a directory; give a file name for the output")
    if not path.parent.is_dir():
        raise InputError(f"{path}: directory {path.parent} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes the file private; the output gets the usual mode
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


@contextlib.contextmanager
def staged_directory(path: str | Path) -> Iterator[Path]:
    """Yield a temporary directory; on success its files are moved into ``path`` (created if needed)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{path}: exists and is not a directory; give a directory for the outputs")
    parent = path.absolute().parent
    if not parent.is_dir():
        raise InputError(f"{path}: parent directory {parent} does not exist")
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".partial", dir=parent))
    try:
        yield tmp
        path.mkdir(exist_ok=True)
        for item in tmp.iterdir():
            os.replace(item, path / item.name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def picks_table(machine: Machine) -> dict[str, pa.Array]:
    """Every pick of ``machine``: name, tip ``r1_x, r1_y, r1_z`` (mm, head frame), ``radius`` from the head axis
    (mm), ``angle`` about it (rad, from x towards y) and unit ``axis_x, axis_y, axis_z`` (head frame)."""
    r1, axes = machine.r1, machine.axes
    return {
        "pick": pa.array(machine.pick_names),
        **{f"r1_{c}": pa.array(r1[:, k]) for k, c in enumerate("xyz")},
        "radius": pa.array(np.hypot(r1[:, 0], r1[:, 1])),
        "angle": pa.array(np.arctan2(r1[:, 1], r1[:, 0])),
        **{f"axis_{c}": pa.array(axes[:, k]) for k, c in enumerate("xyz")},
    }


def pick_extremes_table(machine: Machine, summary: RunSummary) -> dict[str, pa.Array]:
    """Per pick over a run: ``speed_min, speed_max`` (|v|, mm/s), ``t_speed_max`` (s), ``accel_max`` (|a|, mm/s^2),
    ``t_accel_max`` (s)."""
    return {"pick": pa.array(machine.pick_names),
            **{k: pa.array(getattr(summary, k)) for k in
               ("speed_min", "speed_max", "t_speed_max", "accel_max", "t_accel_max")}}


def read_results_states(path: str | Path, machine: Machine) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The times and actuator states of a results file (.csv or .parquet) written by ``simulate`` or ``fk``.

    Rows of the machine's first pick are taken (one per state); :class:`InputError` names the file and what
    is missing (a ``pick`` column with the machine's picks, ``t``, and fk's required state columns).
    """
    source = str(path)
    if not Path(path).is_file():
        raise InputError(f"{source}: no such file; give the results.csv or results.parquet of a simulate or fk run")
    try:
        table = pq.read_table(path) if output_format(path, None) == "parquet" else pacsv.read_csv(path)
    except (OSError, pa.ArrowInvalid) as exc:
        raise InputError(f"{source}: cannot read results: {exc}") from None
    names = table.column_names
    missing = [k for k in ("t", "pick", "l_Y", "l_S") if k not in names] + (
        [] if ("H" in names or "theta1" in names) else ["H or theta1"])
    if missing:
        raise InputError(f"{source}: not a results file of simulate/fk: missing column(s) {', '.join(missing)}")
    picks = table["pick"].cast(pa.string())
    first = pc.equal(picks, machine.pick_names[0])
    if not pc.any(first).as_py():
        raise InputError(f"{source}: has no rows of pick {machine.pick_names[0]!r}; is it a run of {machine.name}?")
    rows = table.filter(first)
    state_cols = [k for k in STATE_NAMES if k in names and not (k in ("theta1", "omega1", "alpha1") and "H" in names)]
    states = {k: rows[k].to_numpy().astype(float) for k in state_cols}
    return rows["t"].to_numpy().astype(float), states
