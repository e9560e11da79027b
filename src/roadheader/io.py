"""Tables in and out: the state CSV that ``fk`` reads, the result CSV that ``fk`` and ``simulate`` write.

No kinematics here.  Every output file is written to a temporary name beside its
destination and renamed into place only when complete, so a failed run never
leaves a half-written file.  Floats are written with ``repr`` (shortest string
that round-trips), never rounded.
"""

from __future__ import annotations

import contextlib
import csv
import os
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InputError
from .kinematics import OUTPUT_NAMES, STATE_NAMES, ForwardResult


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
    """Read a state CSV (header row; columns in any order; extra columns kept as text).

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
        raise InputError(f"{source}: no such file; give a CSV of actuator states with a header row") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"{source}: cannot read as a CSV file: {exc}") from None
    rows = [r for r in rows if any(cell.strip() for cell in r)]
    if not rows:
        raise InputError(f"{source}: empty file; need a header row naming l_Y, l_S and theta1 or H, then data rows")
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
    states = {}
    for col, name in enumerate(header):
        if name not in STATE_NAMES:
            continue
        texts = [row[col].strip() for row in cells]
        try:
            states[name] = np.array([float(x) if x else np.nan for x in texts])
        except ValueError:
            i = next(i for i, x in enumerate(texts) if x and not _is_float(x))
            raise InputError(f"{source}: row {i + 1} (line {i + 2}), column {name}: {texts[i]!r} is not a number") from None
    known = {_loose(n): n for n in STATE_NAMES}
    warnings = tuple(
        f"{source}: column {h!r} is not a state name and is carried through unchanged; did you mean {known[_loose(h)]!r}?"
        for h in header if h not in STATE_NAMES and _loose(h) in known
    )
    return StateTable(source, header, cells, states, warnings)


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _text(values: np.ndarray) -> list[str]:
    return list(map(repr, np.asarray(values, dtype=float).ravel().tolist()))


def result_columns(
    input_names: Sequence[str], input_text: Sequence[Sequence[str]], result: ForwardResult
) -> tuple[list[str], list[list[str]]]:
    """The output table of ``fk``/``simulate``: one row per (state, pick), state-major, picks in machine order.

    ``input_text[k]`` holds the n_states cells of input column ``input_names[k]``.
    Returns ``(header, columns)`` of text: the input columns, then ``pick`` and
    the :data:`~roadheader.kinematics.OUTPUT_NAMES` (less the slew names given as
    inputs).  An extra input column named like an output is an :class:`InputError`.
    """
    n_picks = len(result.pick_names)
    n_states = result.n_states
    header = list(input_names)
    columns = [[cell for cell in col for _ in range(n_picks)] for col in input_text]
    # theta1, omega1, alpha1 given as inputs are the same quantity: written once, as given.
    derived = ["pick"] + [name for name in OUTPUT_NAMES if not (name in input_names and name in STATE_NAMES)]
    for name in derived:
        if name in header:
            raise InputError(
                f"input column {name!r} has the name of a computed output column; rename it (e.g. {name}_measured)")
        header.append(name)
        if name == "pick":
            columns.append(list(result.pick_names) * n_states)
            continue
        values = result[name]
        columns.append(_text(np.repeat(values, n_picks) if values.ndim == 1 else values))
    return header, columns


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


def write_csv(path: str | Path, header: Sequence[str], columns: Sequence[Sequence[str]]) -> None:
    """Write text columns as a CSV with a header row (to ``path`` directly; wrap in :func:`staged_file`)."""
    with open(path, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(zip(*columns))
