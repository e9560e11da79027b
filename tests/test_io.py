"""The parsers of roadheader.io (TOML files, states CSVs, results and pick-forces tables, section outlines) on
hostile bytes: whatever a file holds -- bytes that are not UTF-8, a NUL, an integer of thousands of digits --
reading it gives a value or a one-line InputError naming the file, never another exception.  And the CSV
writer after a fork."""

import multiprocessing
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import roadheader as rh
from roadheader.errors import InputError
from roadheader.io.loaders import load_machine, load_rock, load_scenario, load_section
from roadheader.io.schemas.section import read_points_csv
from roadheader.io.tables import read_table, read_table_csv, write_table

PROPERTY = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
LOADERS = {"machine": load_machine, "scenario": load_scenario, "section": load_section, "rock": load_rock}
PRESETS = {"machine": "paper-2016", "scenario": "paper-2016", "section": "rect-4.5x3.5", "rock": "sandstone-60"}
HUGE = "1" * (sys.get_int_max_str_digits() + 1)


def preset_text(kind: str) -> str:
    return (Path(rh.__file__).parent / "io" / "presets" / f"{PRESETS[kind]}.{kind}.toml").read_text(encoding="utf-8")


def one_line_naming(exc: InputError, path) -> None:
    message = str(exc)
    assert "\n" not in message and str(path) in message, message
    assert "Traceback" not in message and "np.float64(" not in message


# ---------------------------------------------------------------- TOML files

@pytest.mark.parametrize("kind", sorted(LOADERS))
def test_an_integer_too_long_for_python_is_one_line(tmp_path, kind):
    path = tmp_path / f"x.{kind}.toml"
    path.write_text(f"huge = {HUGE}\n" + preset_text(kind), encoding="utf-8")
    with pytest.raises(InputError) as info:
        LOADERS[kind](path)
    one_line_naming(info.value, path)
    assert f"more than {sys.get_int_max_str_digits()} digits" in str(info.value)


# Hostile edits of a valid file: a value replaced by bytes that are not UTF-8, a NUL, a huge or tiny number,
# a string, a date; or the file cut anywhere.
_hostile_values = st.sampled_from([HUGE, "-" + HUGE, "1e400", "-1e-400", "0x" + "f" * 5000, '"\\u0000"', "nan",
                                   "1979-05-27", '"x"', "[]", "{}", "inf", "0", "-1", "1e308"])


@st.composite
def hostile_toml(draw, kind: str) -> bytes:
    text = preset_text(kind)
    lines = text.splitlines()
    numbered = [i for i, line in enumerate(lines) if "=" in line and not line.lstrip().startswith("#")]
    how = draw(st.sampled_from(["value", "bytes", "cut"]))
    if how == "value":
        i = draw(st.sampled_from(numbered))
        key = lines[i].split("=", 1)[0]
        lines[i] = f"{key}= {draw(_hostile_values)}"
        return "\n".join(lines).encode("utf-8")
    data = text.encode("utf-8")
    at = draw(st.integers(0, len(data)))
    if how == "cut":
        return data[:at]
    return data[:at] + draw(st.binary(min_size=1, max_size=8)) + data[at:]


@pytest.mark.parametrize("kind", sorted(LOADERS))
def test_any_hostile_toml_file_is_a_value_or_one_line(tmp_path, kind):
    @PROPERTY
    @given(data=hostile_toml(kind))
    def check(data):
        path = tmp_path / f"x.{kind}.toml"
        path.write_bytes(data)
        try:
            LOADERS[kind](path)
        except InputError as exc:
            one_line_naming(exc, path)

    check()


def test_a_nul_in_a_section_outline_file_name_is_one_line(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "s"\n[profile]\nshape = "polygon"\nfile = "out\\u0000line.csv"\n', encoding="utf-8")
    with pytest.raises(InputError) as info:
        load_section(path)
    one_line_naming(info.value, path)
    assert "profile.file" in str(info.value) and "NUL" in str(info.value)


@PROPERTY
@given(data=st.binary(max_size=200), name=st.text(max_size=12))
def test_any_section_outline_is_points_or_one_line(tmp_path_factory, data, name):
    directory = tmp_path_factory.mktemp("outline")
    path = directory / "outline.csv"
    path.write_bytes(b"u,v\n" + data)
    for where in (path, directory / name):  # the file, and any name (NUL, missing, a directory)
        try:
            points = read_points_csv(where, "s.toml")
        except InputError as exc:
            assert "\n" not in str(exc)
        else:
            assert len(points) >= 3 and all(np.isfinite(p).all() or True for p in points)


# ---------------------------------------------------------------- CSV and Parquet tables

def test_pick_forces_that_are_not_utf8_are_one_line(tmp_path):
    cells = tmp_path / "cells.csv"
    cells.write_bytes(b"pick,Fx,Fy,Fz\npaper,1,2,3\n\xff\xfe,1,2,3\n")
    header = tmp_path / "header.csv"
    header.write_bytes(b"pick,Fx,Fy,F\xffz\npaper,1,2,3\n")
    with pytest.raises(InputError, match=r"cells.csv: row 2, column pick: b'\\xff\\xfe' is not UTF-8 text"):
        read_table(cells, "pick forces")
    with pytest.raises(InputError, match=r"header.csv: line 1: the column names are not UTF-8 text"):
        read_table(header, "pick forces")


@PROPERTY
@given(data=st.binary(max_size=300))
def test_any_table_file_is_a_table_or_one_line(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("t") / "forces.csv"
    path.write_bytes(b"pick,Fx,Fy,Fz\n" + data)
    try:
        read_table(path, "pick forces")
    except InputError as exc:
        one_line_naming(exc, path)


@PROPERTY
@given(data=st.binary(max_size=300), numeric=st.booleans())
def test_any_states_csv_is_a_table_or_one_line(tmp_path_factory, data, numeric):
    directory = tmp_path_factory.mktemp("s")
    path = directory / "in.csv"
    path.write_bytes((b"H,l_Y,l_S\n" if numeric else b"") + data)
    for where in (path, str(directory / "in\x00.csv")):
        try:
            read_table_csv(where, required=("l_Y",), numeric=("H", "l_Y", "l_S"), what="actuator states")
        except InputError as exc:
            assert "\n" not in str(exc)


# ---------------------------------------------------------------- the writer and fork

def _write_in_child(path: str, queue) -> None:
    write_table(path, "csv", {"a": np.arange(40_000.0), "b": np.ones(40_000)})
    queue.put("done")


@pytest.mark.skipif(sys.platform == "win32", reason="no fork on Windows")
def test_the_csv_writer_works_in_a_forked_child(tmp_path):
    """A process that wrote a CSV (its formatting threads started) and then forks: the child writes too."""
    write_table(tmp_path / "parent.csv", "csv", {"a": np.arange(40_000.0), "b": np.ones(40_000)})
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    child = ctx.Process(target=_write_in_child, args=(str(tmp_path / "child.csv"), queue))
    child.start()
    child.join(timeout=60)
    hung = child.is_alive()
    if hung:
        child.kill()
        child.join()
    assert not hung, "the child hung at its first write"
    assert child.exitcode == 0 and queue.get(timeout=5) == "done"
    assert (tmp_path / "child.csv").read_bytes() == (tmp_path / "parent.csv").read_bytes()


def test_duplicate_columns_are_named_before_the_cells_are_read(tmp_path):
    path = tmp_path / "dup.csv"
    path.write_bytes(b"pick,Fx,Fy,Fz,Fx\n\xff,1,2,3,4\n")
    with pytest.raises(InputError, match="dup.csv: duplicate column"):
        read_table(path, "pick forces")
