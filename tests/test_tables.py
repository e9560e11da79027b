"""Output tables: CSV floats read back as floats, CSV quoting decided cell by cell, Parquet keeping the numeric
input columns of a states file numeric."""

import csv

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from roadheader.io.tables import TableWriter
from test_cli import run, write_states


def test_parquet_stores_numeric_input_columns_as_numbers(capsys, tmp_path):
    states = write_states(tmp_path, "t,H,l_Y,l_S,target_x,note,logged\n0.0,0,2100,1538,4300,a,\n1,10,2110,1540,4301.5,b,3\n")
    out = tmp_path / "o.parquet"
    assert run(capsys, "fk", "-m", "paper-2016", "--states", str(states), "--out", str(out))[0] == 0
    table = pq.read_table(out)
    for name in ("t", "target_x", "logged"):
        assert pa.types.is_floating(table[name].type), name
    assert table["note"].type == pa.string() and table["t"].to_pylist() == [0.0, 1.0]
    assert np.isnan(table["logged"].to_pylist()[0])


def test_csv_whole_floats_read_back_as_floats(capsys, tmp_path):
    run(capsys, "simulate", "--out", str(tmp_path / "s"), "--no-figures")
    with open(tmp_path / "s" / "results.csv") as f:
        first = dict(zip(*list(csv.reader(f))[:2]))
    assert first["t"] == "0.0" and first["H"] == "0.0" and first["l_Y"] == "2096.0"
    try:
        import pandas as pd
    except ImportError:
        return
    frame = pd.read_csv(tmp_path / "s" / "results.csv")
    assert all(frame[c].dtype == np.float64 for c in frame.columns if c != "pick")


def test_csv_quoting_is_decided_cell_by_cell_in_every_chunk(tmp_path):
    with TableWriter(tmp_path / "q.csv", "csv") as w:
        w.write({"note": pa.array(["plain", "x"]), "v": np.array([1.0, 2.5])})
        w.write({"note": pa.array(['has, comma', 'quote "q"']), "v": np.array([3.0, 4.0])})
    assert (tmp_path / "q.csv").read_text() == 'note,v\nplain,1.0\nx,2.5\n"has, comma",3.0\n"quote ""q""",4.0\n'
