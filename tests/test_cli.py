"""The command line end to end: simulate, fk, machine show, and every bad input (one line, status 2, no output)."""


import csv
import subprocess
import sys
import numpy as np
import pytest
import roadheader as rh
from roadheader.cli import main
from roadheader.kinematics.forward import OUTPUT_NAMES
from samples import MACHINE
import signal


def run(capsys, *argv):
    with pytest.raises(SystemExit) as info:
        main(list(argv))
    out, err = capsys.readouterr()
    return info.value.code, out, err


def read(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def listing(directory):
    """The files of an output directory as a user sees them (not roadheader's hidden manifest)."""
    return sorted(p.name for p in directory.iterdir() if not p.name.startswith("."))


def assert_clean_error(code, err, *parts):
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    for p in parts:
        assert p in lines[0], (p, lines[0])


def test_simulate_paper(capsys, tmp_path):
    out_dir = tmp_path / "out"
    code, out, err = run(capsys, "simulate", "--out", str(out_dir))
    assert code == 0, err
    assert listing(out_dir) == [
        "fig4_boom_cylinder.png", "fig5_pick_position_velocity.png", "fig6_pick_acceleration.png",
        "fig7_pick_path.png", "fig8_all_pick_paths.png", "pick_extremes.csv", "results.csv"]
    header, rows = read(out_dir / "results.csv")
    assert header == ["t", "H", "H_dot", "H_ddot", "l_Y", "l_Y_dot", "l_Y_ddot", "l_S", "l_S_dot", "l_S_ddot",
                      "theta3", "omega3", "alpha3", "pick", *OUTPUT_NAMES]
    assert len(rows) == 4001
    first = dict(zip(header, rows[0]))
    assert first["pick"] == "paper"
    np.testing.assert_allclose([float(first[k]) for k in "xyz"], [4399.457, 2066.147, 515.0], atol=5e-4)
    assert np.degrees(float(first["theta2"])) == pytest.approx(21.803, abs=5e-4)
    last = dict(zip(header, rows[-1]))
    assert float(last["t"]) == 40.0 and float(last["l_Y"]) == 2246.0 and last["l_Y"] == "2246.0"
    assert "theta2: 21.8033 .. 41.9781 deg" in out and "pick speed" in out and "note:" in out
    for p in out_dir.glob("*.png"):
        assert p.stat().st_size > 10_000


def test_simulate_csv_equals_the_api(capsys, tmp_path):
    run(capsys, "simulate", "--out", str(tmp_path), "--no-figures", "--solver", "newton")
    header, rows = read(tmp_path / "results.csv")
    sim = rh.simulate(rh.load_machine("paper-2016"), rh.load_scenario("paper-2016"))
    col = {k: np.array([float(r[i]) for r in rows]) for i, k in enumerate(header) if k != "pick"}
    np.testing.assert_array_equal(col["t"], sim.t)
    np.testing.assert_allclose(col["az"], sim.result["az"][:, 0], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(col["theta2"], sim.result["theta2"], rtol=0, atol=1e-12)


def test_simulate_failure_writes_nothing(capsys, tmp_path):
    machine = tmp_path / "m.toml"
    machine.write_text(MACHINE + "[limits]\nl_Y = [2000.0, 2200.0]\n")
    out_dir = tmp_path / "out"
    code, _, err = run(capsys, "simulate", "--machine", str(machine), "--out", str(out_dir))
    assert_clean_error(code, err, "at t = ", "limits.l_Y")
    assert not out_dir.exists()
    assert list(tmp_path.iterdir()) == [machine]


def test_simulate_bad_scenario(capsys, tmp_path):
    s = tmp_path / "s.toml"
    s.write_text('name = "s"\nduration = 1.0\ndt = 0.1\n[actuators.H]\nprofile = "trapezoid"\nstart = 0.0\n'
                 'accel = 1.0\nend = 5.0\nt_accel = 1.0\nt_cruise = 0.0\nt_decel = 1.0\n'
                 '[actuators.l_Y]\nprofile = "hold"\nvalue = 2100.0\n[actuators.l_S]\nprofile = "hold"\nvalue = 1.0\n')
    code, _, err = run(capsys, "simulate", "--scenario", str(s), "--out", str(tmp_path / "o"))
    assert_clean_error(code, err, str(s), "actuators.H", "implies end = 1")
    assert not (tmp_path / "o").exists()


def test_python_dash_m(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "roadheader", "machine", "show"], capture_output=True, text=True)
    assert proc.returncode == 0 and "reachable l_Y" in proc.stdout
    proc = subprocess.run([sys.executable, "-m", "roadheader", "fk", "--machine", "nope", "--states", "x.csv",
                           "--out", str(tmp_path / "o.csv")], capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stderr.startswith("error: nope: no such file or preset")


@pytest.fixture
def machine_file(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text(MACHINE)
    return path


def write_states(tmp_path, text, name="in.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_fk_columns_order_and_precision(capsys, tmp_path, machine_file):
    states = write_states(tmp_path, "note,l_S,H,l_Y,l_Y_dot,t,omega3\nfirst,1538,0,2096,1.5,0.0,2.1\nsecond,1600,300,2200,0,1.0,2.1\n")
    out = tmp_path / "out.csv"
    code, _, err = run(capsys, "fk", "--machine", str(machine_file), "--states", str(states), "--out", str(out))
    assert code == 0 and err == ""
    header, rows = read(out)
    assert header == ["note", "l_S", "H", "l_Y", "l_Y_dot", "t", "omega3", "pick", *OUTPUT_NAMES]
    assert [(r[0], r[7]) for r in rows] == [("first", "a"), ("first", "2"), ("second", "a"), ("second", "2")]
    assert rows[0][:7] == ["first", "1538", "0", "2096", "1.5", "0.0", "2.1"]  # inputs verbatim
    res = rh.forward(rh.load_machine(machine_file), {"l_S": [1538.0, 1600.0], "H": [0.0, 300.0],
                                                      "l_Y": [2096.0, 2200.0], "l_Y_dot": [1.5, 0.0], "omega3": 2.1})
    by_name = {k: [r[i] for r in rows] for i, k in enumerate(header)}
    assert float(by_name["vx"][3]) == float(res["vx"][1, 1])  # full precision: reads back to the same double
    assert by_name["theta2"][0] == by_name["theta2"][1] and float(by_name["theta2"][0]) == float(res["theta2"][0])


def test_fk_theta1_input_is_not_repeated(capsys, tmp_path):
    states = write_states(tmp_path, "theta1,l_Y,l_S\n0.1,2100,1538\n")
    out = tmp_path / "o.csv"
    assert run(capsys, "fk", "--machine", "paper-2016", "--states", str(states), "--out", str(out))[0] == 0
    header, rows = read(out)
    assert header.count("theta1") == 1 and header[:4] == ["theta1", "l_Y", "l_S", "pick"]
    assert "omega1" in header and rows[0][0] == "0.1"


@pytest.mark.parametrize("column, meant", [("l_y_dot", "l_Y_dot"), ("l_S_dott", "l_S_dot"), ("l_Y_ddt", "l_Y_ddot"),
                                           ("H_dt", "H_dot")])
def test_fk_refuses_a_near_miss_of_an_absent_state(capsys, tmp_path, column, meant):
    """Defect 10: a misspelt rate column is not silently taken as a zero rate."""
    states = write_states(tmp_path, f"H,l_Y,l_S,{column}\n0,2100,1538,5\n")
    code, err, _ = fk_error(capsys, tmp_path, states.read_text())
    assert_clean_error(code, err, f"column {column!r} looks like a misspelling of {meant!r}", "rename it")


def test_fk_warns_about_a_near_miss_of_a_present_state(capsys, tmp_path):
    states = write_states(tmp_path, "H,l_Y,l_S,l_Y_dot,l_y_dot\n0,2100,1538,5,5\n")
    code, _, err = run(capsys, "fk", "--machine", "paper-2016", "--states", str(states), "--out", str(tmp_path / "o.csv"))
    assert code == 0 and "warning:" in err and "'l_Y_dot'" in err


def test_fk_keep_going(capsys, tmp_path):
    lo, hi = rh.reachable_interval(rh.load_machine("paper-2016").geometry)
    states = write_states(tmp_path, f"H,l_Y,l_S,l_S_dot\n0,2100,1538,1\n0,{hi + 10},1538,1\n0,2100,,1\n0,2100,1538,nan\n")
    out = tmp_path / "o.csv"
    code, _, err = run(capsys, "fk", "--machine", "paper-2016", "--states", str(states), "--out", str(out), "--keep-going")
    assert code == 0
    assert "warning:" in err and "3 of 4 rows had errors" in err and "row 2" in err
    header, rows = read(out)
    col = {k: [r[i] for r in rows] for i, k in enumerate(header)}
    assert len(rows) == 4
    assert col["x"][0] != "nan" and col["theta2"][1] == "nan" and col["x"][1] == "nan"
    assert col["theta2"][2] != "nan" and col["x"][2] == "nan"
    assert col["x"][3] != "nan" and col["vx"][3] == "nan" and col["ax"][3] == "nan"
    assert float(col["theta1"][1]) == 0.0


def fk_error(capsys, tmp_path, states_text, *extra, machine="paper-2016"):
    states = write_states(tmp_path, states_text) if states_text is not None else tmp_path / "missing.csv"
    out = tmp_path / "out.csv"
    code, stdout, err = run(capsys, "fk", "--machine", str(machine), "--states", str(states), "--out", str(out), *extra)
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left behind
    return code, err, states


HI = rh.reachable_interval(rh.load_machine("paper-2016").geometry)[1]


FK_BAD = [
    (None, ["missing.csv", "no such file"]),
    ("", ["empty file"]),
    ("H,l_Y,l_S\n", ["no data rows"]),
    ("H,l_Y\n0,2100\n", ["missing required", "l_S"]),
    ("H,theta1,l_Y,l_S\n0,0,2100,1538\n", ["not both"]),
    ("H,l_Y,l_S\n0,2100,1538\n0,abc,1538\n", ["row 2 (line 3), column l_Y", "'abc' is not a number"]),
    ("H,l_Y,l_S\n0,2100,1538\n0,2100\n", ["row 2 (line 3) has 2 cells"]),
    ("H,l_Y,l_S\n0,2100,1538\n0,,1538\n", ["row 2 (line 3)", "l_Y is empty, NaN or infinite"]),
    ("H,l_Y,l_S\n0,nan,1538\n", ["row 1 (line 2)", "l_Y is empty"]),
    (f"H,l_Y,l_S\n0,2100,1538\n0,{HI + 10},1538\n", ["row 2 (line 3)", "unreachable", "[1433.075256", "2453.859269", "mm"]),
    (f"H,l_Y,l_S,l_Y_dot\n0,{HI},1538,1\n", ["row 1", "in line with the boom pivot"]),
    ("H,l_Y,l_S,l_Y\n0,2100,1538,2100\n", ["duplicate column(s) l_Y"]),
    ("H,l_Y,l_S,x\n0,2100,1538,5\n", ["input column 'x' has the name of a computed output column"]),
]


@pytest.mark.parametrize("text, parts", FK_BAD, ids=[p[-1] for _, p in FK_BAD])
def test_fk_bad_input(capsys, tmp_path, text, parts):
    code, err, states = fk_error(capsys, tmp_path, text)
    assert_clean_error(code, err, str(states) if text is not None else "missing.csv", *parts)


def test_fk_row_errors_are_file_errors_only_without_keep_going(capsys, tmp_path):
    code, err, _ = fk_error(capsys, tmp_path, "H,l_Y,l_S\n0,abc,1538\n", "--keep-going")
    assert_clean_error(code, err, "is not a number")  # unparsable text is a file-level error


def test_fk_limits(capsys, tmp_path, machine_file):
    machine_file.write_text(MACHINE + "[limits]\nl_S = [1500.0, 2000.0]\n")
    code, err, _ = fk_error(capsys, tmp_path, "H,l_Y,l_S\n0,2100,1538\n0,2100,2500\n", machine=machine_file)
    assert_clean_error(code, err, "row 2 (line 3)", "l_S = 2500 mm is outside", "[1500, 2000] mm")


def test_fk_bad_machine_and_output_dir(capsys, tmp_path, machine_file):
    machine_file.write_text(MACHINE.replace("l_Z = 1270.0", "l_Z = -1270.0"))
    code, err, _ = fk_error(capsys, tmp_path, "H,l_Y,l_S\n0,2100,1538\n", machine=machine_file)
    assert_clean_error(code, err, str(machine_file), "geometry.l_Z", "outside (0, 1e+06]")
    states = write_states(tmp_path, "H,l_Y,l_S\n0,2100,1538\n")
    code, _, err = run(capsys, "fk", "--machine", "paper-2016", "--states", str(states),
                       "--out", str(tmp_path / "no" / "such" / "o.csv"))
    assert_clean_error(code, err, "does not exist")


def test_fk_failure_keeps_an_existing_output(capsys, tmp_path):
    out = tmp_path / "out.csv"
    out.write_text("precious\n")
    states = write_states(tmp_path, "H,l_Y,l_S\n0,99999,1538\n")
    code, _, err = run(capsys, "fk", "--machine", "paper-2016", "--states", str(states), "--out", str(out))
    assert code == 2 and out.read_text() == "precious\n"


def test_machine_show(capsys, machine_file):
    code, out, _ = run(capsys, "machine", "show")
    assert code == 0
    for part in ("reachable l_Y: [1433.075256, 2453.859269] mm", "theta2 over it", "branch", "rho = 1500",
                 "minus signs", "pinion radius"):
        assert part in out
    code, out, _ = run(capsys, "machine", "show", str(machine_file))
    assert code == 0 and "two-picks" in out and "  2: r1 = [0, 600, -515]" in out


def test_usage_errors_are_one_line(capsys):
    code, _, err = run(capsys, "fk", "--machine", "paper-2016")
    assert_clean_error(code, err, "Missing option '--states'")
    code, _, err = run(capsys, "simulate", "--solver", "fsolve")
    assert_clean_error(code, err, "'fsolve' is not one of")
    code, _, err = run(capsys, "frobnicate")
    assert_clean_error(code, err, "No such command")


def test_help_and_version(capsys):
    code, out, _ = run(capsys, "--help")
    assert code == 0 and "simulate" in out and "fk" in out
    code, out, _ = run(capsys, "--version")
    assert code == 0 and rh.__version__ in out


def test_csv_floats_read_back_exactly(tmp_path):
    from roadheader.io.tables import write_table
    import pyarrow as pa
    rng = np.random.default_rng(1)
    values = np.concatenate([rng.standard_normal(500) * 10.0 ** rng.integers(-300, 300, 500),
                             [0.0, -0.0, 1.0, 0.1, 1 / 3, 2.0**-1074, 1.7976931348623157e308, np.nan]])
    write_table(tmp_path / "f.csv", "csv", {"x": pa.array(values), "s": pa.array(["a"] * len(values))})
    header, rows = read(tmp_path / "f.csv")
    assert header == ["x", "s"]
    back = np.array([float(r[0]) for r in rows])
    np.testing.assert_array_equal(back, values)  # NaN == NaN here


def test_simulate_parquet_equals_csv(capsys, tmp_path):
    import pyarrow.parquet as pq
    run(capsys, "simulate", "-m", "transverse-72", "--out", str(tmp_path / "c"), "--no-figures", "--dt", "0.5")
    run(capsys, "simulate", "-m", "transverse-72", "--out", str(tmp_path / "p"), "--no-figures", "--dt", "0.5",
        "--format", "parquet", "--threads", "2")
    header, rows = read(tmp_path / "c" / "results.csv")
    table = pq.read_table(tmp_path / "p" / "results.parquet")
    assert table.column_names == header and table.num_rows == len(rows) == 81 * 72
    assert table["pick"].to_pylist() == [r[header.index("pick")] for r in rows]
    for name in ("t", "theta2", "x", "az"):
        np.testing.assert_array_equal(table[name].to_numpy(), [float(r[header.index(name)]) for r in rows])
    ext_header, ext = read(tmp_path / "c" / "pick_extremes.csv")
    assert ext_header == ["pick", "speed_min", "speed_max", "t_speed_max", "accel_max", "t_accel_max"]
    assert len(ext) == 72 and ext[0][0] == "L1-P01-right"


def test_pick_extremes_are_the_run_extremes(capsys, tmp_path):
    run(capsys, "simulate", "-m", "transverse-72", "--out", str(tmp_path), "--no-figures", "--dt", "0.25")
    sim = rh.simulate(rh.load_machine("transverse-72"), dataclasses_replace_dt(rh.load_scenario("paper-2016"), 0.25))
    header, ext = read(tmp_path / "pick_extremes.csv")
    speed = sim.result["speed"]
    np.testing.assert_allclose([float(r[2]) for r in ext], speed.max(axis=0), rtol=1e-15)
    np.testing.assert_allclose([float(r[1]) for r in ext], speed.min(axis=0), rtol=1e-15)
    acc = np.linalg.norm(sim.result.picks.acceleration, axis=-1)
    np.testing.assert_allclose([float(r[4]) for r in ext], acc.max(axis=0), rtol=1e-15)
    np.testing.assert_array_equal([float(r[3]) for r in ext], sim.t[speed.argmax(axis=0)])


def dataclasses_replace_dt(scenario, dt):
    import dataclasses
    return dataclasses.replace(scenario, dt=dt)


def test_fk_parquet_and_format_errors(capsys, tmp_path):
    import pyarrow.parquet as pq
    states = write_states(tmp_path, "note,H,l_Y,l_S\nfirst,0,2100,1538\nsecond,10,2150,1600\n")
    out = tmp_path / "o.parquet"
    assert run(capsys, "fk", "--machine", "paper-2016", "--states", str(states), "--out", str(out))[0] == 0
    table = pq.read_table(out)
    assert table.column_names[:5] == ["note", "H", "l_Y", "l_S", "pick"]
    assert table["note"].to_pylist() == ["first", "second"] and table["l_Y"].to_pylist() == [2100.0, 2150.0]
    assert run(capsys, "fk", "--machine", "paper-2016", "--states", str(states), "--out", str(tmp_path / "s.csv"),
               "--with-speed")[0] == 0
    header, rows = read(tmp_path / "s.csv")
    res = rh.forward(rh.load_machine("paper-2016"), {"H": [0.0, 10.0], "l_Y": [2100.0, 2150.0], "l_S": [1538.0, 1600.0]})
    assert header[-1] == "speed" and float(rows[1][-1]) == float(res["speed"][1, 0])
    code, _, err = run(capsys, "fk", "--machine", "paper-2016", "--states", str(states), "--out", str(tmp_path / "o.dat"))
    assert_clean_error(code, err, "o.dat", "cannot tell the output format", "--format")
    assert run(capsys, "fk", "--machine", "paper-2016", "--states", str(states), "--out", str(tmp_path / "o.dat"),
               "--format", "csv")[0] == 0


def test_fk_quotes_only_what_needs_it(capsys, tmp_path):
    states = write_states(tmp_path, 'note,H,l_Y,l_S\n"a, b",0,2100,1538\nplain,0,2100,1538\n')
    out = tmp_path / "o.csv"
    assert run(capsys, "fk", "--machine", "paper-2016", "--states", str(states), "--out", str(out))[0] == 0
    header, rows = read(out)
    assert rows[0][0] == "a, b" and rows[1][0] == "plain"
    assert out.read_text().splitlines()[0].startswith("note,H,l_Y")


def test_machine_show_picks_csv_and_figures(capsys, tmp_path):
    code, out, _ = run(capsys, "machine", "show", "transverse-72", "--picks-csv", str(tmp_path / "p.csv"),
                       "--figures", str(tmp_path / "fig"))
    assert code == 0 and "picks: 72" in out and "3 lines x 12 picks x 2 heads" in out and "60 more" in out
    header, rows = read(tmp_path / "p.csv")
    assert header == ["pick", "r1_x", "r1_y", "r1_z", "radius", "angle", "axis_x", "axis_y", "axis_z", "tip_angle"]
    assert len(rows) == 72 and rows[0][0] == "L1-P01-right" and rows[-1][0] == "L3-P12-left"
    assert listing(tmp_path / "fig") == ["head_3d.png", "head_layout.png"]
    # It says what it wrote, after the description.
    assert out.splitlines()[-2:] == [
        f"wrote {tmp_path / 'p.csv'}: 72 picks (name, r1, radius, angle, axis, tip angle)",
        f"wrote 2 files into {tmp_path / 'fig'}: head_layout.png, head_3d.png"]


def test_ik_chains_into_fk(capsys, tmp_path):
    targets = write_states(tmp_path, "t,x,y,z,vx,vy,vz\n0,4300,1800,-900,20,-15,30\n1,4400,1700,-800,0,0,0\n",
                           name="targets.csv")
    ik_out = tmp_path / "ik.csv"
    code, _, err = run(capsys, "ik", "--machine", "transverse-72", "--targets", str(targets), "--out", str(ik_out))
    assert code == 0, err
    header, rows = read(ik_out)
    assert header[:4] == ["t", "target_x", "target_y", "target_z"] and "H" in header and header[-1] == "cond"
    fk_out = tmp_path / "fk.csv"
    o3 = tmp_path / "o3.toml"  # the sample machine with its one pick at O3
    o3.write_text(MACHINE.replace('name = "a"\nr1 = [79.0, 591.0, 515.0]', 'name = "O3"\nr1 = [0.0, 0.0, 0.0]\naxis = [1.0, 0.0, 0.0]')
                  .split("[[picks]]\nr1 = [0.0, 600.0, -515.0]")[0])
    assert run(capsys, "fk", "--machine", str(o3), "--states", str(ik_out), "--out", str(fk_out))[0] == 0
    fh, frows = read(fk_out)
    got = np.array([[float(r[fh.index(k)]) for k in ("x", "y", "z", "vx", "vy", "vz")] for r in frows])
    np.testing.assert_allclose(got, [[4300, 1800, -900, 20, -15, 30], [4400, 1700, -800, 0, 0, 0]], atol=1e-8)


def test_ik_unreachable_target(capsys, tmp_path):
    targets = write_states(tmp_path, "x,y,z\n4300,1800,-900\n9000,0,0\n", name="targets.csv")
    code, _, err = run(capsys, "ik", "--machine", "transverse-72", "--targets", str(targets),
                       "--out", str(tmp_path / "o.csv"))
    assert_clean_error(code, err, "row 2 (line 3)", "limits.l_S", "nearest reachable point")
    assert not (tmp_path / "o.csv").exists()
    targets = write_states(tmp_path, "x,y\n1,2\n", name="t2.csv")
    code, _, err = run(capsys, "ik", "--machine", "transverse-72", "--targets", str(targets),
                       "--out", str(tmp_path / "o.csv"))
    assert_clean_error(code, err, "missing required column(s) z")


@pytest.mark.parametrize("free, shown", [(15.5353 * (1 - 1e-9), "15.5353 m^2 (the same to 1 in 100 000)"),
                                         (15.5353, "15.5353 m^2 (the same to 1 in 100 000)"),
                                         (15.5353 * 1.0012, "15.5539 m^2 (+12.0 per 10 000)")])
def test_coverage_says_a_gain_that_rounds_to_nothing_in_words(free, shown):
    """The sleeve-free area a hair below the plan's printed "(-0.0 per 10 000)"."""
    from types import SimpleNamespace

    from roadheader.runs.coverage import coverage_lines

    summary = {"section_m2": 15.75, "achievable_m2": 15.5353, "achievable_free_sleeve_m2": free,
               "reached_fraction": 1.0, "beyond_m2": 1.2}
    lines = coverage_lines(SimpleNamespace(summary=lambda: summary, floor=-2489.2))
    assert lines[1] == f"  with the sleeve free over limits.l_S: {shown}" and "-0.0" not in "\n".join(lines)


@pytest.mark.slow
def test_coverage_and_plan_commands(capsys, tmp_path, shared_dir):
    """The plan guide's commands (docs/guides/plan.md: coverage, plan, fk of the plan's setpoints), as
    tests/test_readme.py runs them (once for both tests: ``shared_session``): what they print and write."""
    from test_readme import shared_session

    cwd, ran = shared_session(shared_dir)
    out, err = ran[("roadheader", "coverage", "-m", "transverse-72", "--section", "rect-4.5x3.5", "--out", "cov")]
    assert "reaches 100.000%" in out and "beyond the line (reach, not cut" in out and "over-cut" in out
    assert "over-cuts" not in out                   # reach beyond the line is not an over-cut
    assert listing(cwd / "cov") == ["coverage.csv", "coverage_face.png", "coverage_side.png"]
    lines = out.splitlines()
    assert lines[0].startswith("coverage of rect-4.5x3.5 (preset rect-4.5x3.5) by transverse-72")  # a header first
    assert lines[-1] == "  wrote 3 files into cov: coverage_face.png, coverage_side.png, coverage.csv"
    out, err = ran[("roadheader", "plan", "-m", "transverse-72", "--section", "rect-4.5x3.5", "--out", "plan")]
    assert "cutting time" in out and "plain S-sweep" in out and "over-cut 0.0000 m^2" in out
    names = [n for n in listing(cwd / "plan") if n != "check.parquet"]      # check.parquet: fk's, below
    # A run this large (6 500 states x 72 picks) is Parquet by default, and says so with its size.
    assert {"setpoints.csv", "waypoints.csv", "results.parquet", "plan_face.png", "coverage.csv"} <= set(names)
    wrote = out.splitlines()[-1]
    assert wrote.startswith(f"  wrote {len(names)} files into plan: setpoints.csv, ") and \
        "results.parquet" in wrote and " MB (Parquet: more than 100 000 rows; --format csv for CSV)" in wrote
    assert ("roadheader", "fk", "-m", "transverse-72", "--states", "plan/setpoints.csv", "--out",
            "plan/check.parquet") in ran and (cwd / "plan" / "check.parquet").is_file()   # run_session: exit 0
    code, _, err = run(capsys, "plan", "-m", "paper-2016", "--section", "rect-4.5x3.5", "--out", str(tmp_path / "q"))
    assert_clean_error(code, err, "planning needs the actuator strokes", "[limits]")
    assert not (tmp_path / "q").exists()


def test_view_from_results_and_bad_results(capsys, tmp_path):
    run(capsys, "simulate", "-m", "transverse-72", "--out", str(tmp_path / "r"), "--no-figures", "--dt", "0.5",
        "--format", "parquet")
    code, out, err = run(capsys, "view", "-m", "transverse-72", "--results", str(tmp_path / "r" / "results.parquet"),
                         "--out", str(tmp_path / "v.html"))
    assert code == 0, err
    page = (tmp_path / "v.html").read_text()
    assert page.startswith("<!DOCTYPE html>") and '"L1-P01-right"' in page and "all 81 states" in page
    assert "https://" not in page.split('id="rh-data"')[1]  # the data carries no addresses
    bad = write_states(tmp_path, "a,b\n1,2\n", name="bad.csv")
    code, _, err = run(capsys, "view", "--results", str(bad), "--out", str(tmp_path / "w.html"))
    assert_clean_error(code, err, "bad.csv", "not a results file", "missing column(s) pick, l_Y, l_S, H or theta1")
    code, _, err = run(capsys, "view", "-m", "paper-2016", "--results", str(tmp_path / "r" / "results.parquet"),
                       "--out", str(tmp_path / "w.html"))
    assert_clean_error(code, err, "has no rows of pick 'paper'")
    code, _, err = run(capsys, "view", "--scenario", "paper-2016", "--results", str(bad), "--out", str(tmp_path / "w.html"))
    assert_clean_error(code, err, "not both")
    assert not (tmp_path / "w.html").exists()


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_streamed_output_in_small_chunks_equals_one_chunk(capsys, tmp_path, monkeypatch, fmt):
    """The file a run streams chunk by chunk is the file of the unsplit run, byte for byte (CSV) or value for
    value (Parquet)."""
    import roadheader.runs.simulate as job
    args = ["simulate", "-m", "transverse-72", "--no-figures", "--dt", "0.25", "--format", fmt]
    run(capsys, *args, "--out", str(tmp_path / "one"))
    monkeypatch.setattr(job, "ROWS_PER_CHUNK", 72 * 7)  # 7 states a chunk: 161 states in 23 chunks
    run(capsys, *args, "--out", str(tmp_path / "many"))
    a, b = tmp_path / "one" / f"results.{fmt}", tmp_path / "many" / f"results.{fmt}"
    if fmt == "csv":
        assert a.read_bytes() == b.read_bytes()
    else:
        import pyarrow.parquet as pq
        assert pq.read_table(a).equals(pq.read_table(b))
    assert (tmp_path / "one" / "pick_extremes.csv").read_bytes() == (tmp_path / "many" / "pick_extremes.csv").read_bytes()


def test_no_arguments_prints_the_help(capsys):
    code, out, err = run(capsys)
    assert code == 0 and out.startswith("Usage: roadheader") and "simulate" in out and err == ""


def test_usage_messages_end_cleanly(capsys):
    code, _, err = run(capsys, "simulate", "--format", "xlsx")
    assert_clean_error(code, err, "'xlsx' is not one of 'csv', 'parquet' (see 'roadheader simulate --help')")
    assert ".;" not in err and ". (see" not in err


def test_control_characters_in_an_argument_stay_on_one_line(capsys):
    code, _, err = run(capsys, "simulate", "--machine", "bad\rname\nhere")
    assert_clean_error(code, err, "bad\\rname\\nhere")


def test_simulate_says_when_threads_exceed_the_cores(capsys, tmp_path):
    import os

    code, out, err = run(capsys, "simulate", "--out", str(tmp_path), "--no-figures", "--threads", "64")
    used = min(os.cpu_count(), 64)
    assert code == 0 and f"{used} thread(s)" in out and "--threads 64" in err


@pytest.mark.parametrize("dt, message", [("1e-9", "gives 4e+10 states"), ("5e-324", "states; at most"),
                                         ("1e308", "longer than duration"), ("nan", "must be a finite number")])
def test_simulate_refuses_absurd_time_steps(capsys, tmp_path, dt, message):
    code, _, err = run(capsys, "simulate", "--dt", dt, "--out", str(tmp_path / "o"))
    assert_clean_error(code, err, message)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("column, value", [("H_dot", "1e155"), ("omega3", "-1e308"), ("l_S_ddot", "1e200")])
def test_fk_huge_rates_are_row_errors_not_infinite_results(capsys, tmp_path, column, value):
    code, err, _ = fk_error(capsys, tmp_path, f"H,l_Y,l_S,{column}\n0,2100,1538,{value}\n")
    assert_clean_error(code, err, "row 1 (line 2)", f"{column} = ", "beyond any machine's")


def test_fk_on_a_results_file_says_how_to_feed_it_back(capsys, tmp_path):
    run(capsys, "simulate", "--out", str(tmp_path / "s"), "--no-figures")
    results = tmp_path / "s" / "results.csv"
    code, err, _ = fk_error(capsys, tmp_path, results.read_text())
    assert_clean_error(code, err, "results file of simulate or fk", "--from-results")
    again = tmp_path / "again.csv"
    assert run(capsys, "fk", "-m", "paper-2016", "--states", str(results), "--from-results", "--out", str(again))[0] == 0
    assert again.read_text() == results.read_text()


def test_machine_show_gives_theta4_its_range(capsys):
    code, out, _ = run(capsys, "machine", "show", "transverse-72")
    assert code == 0 and "theta4 over it: -1.5039 .. 13.7216 deg" in out


def test_failing_machine_show_writes_neither_output(capsys, tmp_path):
    picks = tmp_path / "p.csv"
    picks.write_text("old\n")
    blocker = tmp_path / "figures"
    blocker.write_text("a file where the directory should go")
    code, _, err = run(capsys, "machine", "show", "transverse-72", "--picks-csv", str(picks), "--figures", str(blocker))
    assert_clean_error(code, err, "not a directory")
    assert picks.read_text() == "old\n" and not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_every_command_says_what_it_wrote(capsys, tmp_path):
    """fk and ik name the file, its rows and its size; a command that writes nothing prints no 'wrote'."""
    states = write_states(tmp_path, "H,l_Y,l_S\n0,2100,1538\n10,2110,1540\n")
    code, out, err = run(capsys, "fk", "-m", "transverse-72", "--states", str(states), "--out", str(tmp_path / "o.csv"))
    assert code == 0, err
    size = (tmp_path / "o.csv").stat().st_size
    assert out == f"wrote {tmp_path / 'o.csv'}: 144 rows (2 states x 72 pick(s)), {size / 1e3:.3g} kB\n"
    targets = write_states(tmp_path, "x,y,z\n4300,1800,-900\n", name="targets.csv")
    code, out, err = run(capsys, "ik", "-m", "transverse-72", "--targets", str(targets), "--out", str(tmp_path / "i.csv"))
    assert code == 0, err
    assert out.startswith(f"wrote {tmp_path / 'i.csv'}: 1 rows of actuator states (fk input), ") and out.endswith(" B\n")
    code, out, _ = run(capsys, "machine", "show")
    assert code == 0 and "wrote" not in out


def test_help_texts_state_what_the_commands_do(capsys):
    """plan's help describes the planner as it is, and the defaults the help states are the code's."""
    from roadheader.cutting.surface import DEFAULT_RESOLUTION
    from roadheader.io.tables import PARQUET_ABOVE_ROWS

    code, out, _ = run(capsys, "plan", "--help")
    text = " ".join(out.split())
    assert code == 0 and "S-shaped" not in text and "no over-cut" in text and "TOPP-RA" in text
    assert f"more than {PARQUET_ABOVE_ROWS:,} rows".replace(",", " ") in text
    code, out, _ = run(capsys, "loads", "--help")
    text = " ".join(out.split())
    assert f"[default: {DEFAULT_RESOLUTION:g}]" in text and "[default: auto]" in text
    assert f"more than {PARQUET_ABOVE_ROWS:,} rows".replace(",", " ") in text


def test_no_progress_bar_off_a_terminal(capsys):
    """Off a terminal (a log, a pipe) the bar would be its label alone on a line of its own: nothing is shown."""
    from roadheader.cli.app import progress

    with progress(10, "cutting", True) as tick:
        tick(5)
        tick(5)
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("module, argv", [("numba", ["simulate", "--no-figures", "--out", "never"]),
                                          ("pydantic", ["machine", "show"])])
def test_ctrl_c_while_a_command_imports_is_one_line(tmp_path, module, argv):
    """A KeyboardInterrupt inside a command (while it imports ``module``) is the one line, status 130: click
    does not add its empty line, and nothing is written."""
    code = ("import builtins; real = builtins.__import__\n"
            "def imp(name, *a, **k):\n"
            f"    if name == {module!r}: raise KeyboardInterrupt\n"
            "    return real(name, *a, **k)\n"
            "builtins.__import__ = imp\n"
            f"from roadheader.cli import main; main({argv!r})\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 130 and proc.stderr == "error: interrupted\n" and proc.stdout == ""
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("sig, kind, status, line", [(signal.SIGINT, "interrupted", 130, "error: interrupted\n"),
                                                       (signal.SIGTERM, "terminated", 143, "error: terminated\n")],
                         ids=["SIGINT", "SIGTERM"])
def test_a_stop_swallowed_by_a_finalizer_is_raised_again(sig, kind, status, line):
    """The signal lands while a ``__del__`` runs (as a Dask future's did once, mid-study), where Python ignores
    the exception the handler raises: the command still stops, at once and quietly."""
    code = f"""
import os, signal, time
import roadheader.cli as cli, roadheader.cli.commands as commands

class Finalized:
    def __del__(self):
        os.kill(os.getpid(), {int(sig)})
        time.sleep(0.2)                 # the handler raises in here, and Python ignores it

def run(argv):
    Finalized()
    time.sleep(5)
    print("ran to its end")
    return 0

commands.run = run
cli.main([])
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert (proc.returncode, proc.stderr, proc.stdout) == (status, line, ""), kind


def test_main_gives_a_caller_its_signal_handlers_back(capsys):
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    assert run(capsys, "--version")[0] == 0
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before


def test_loads_keeps_the_input_cells_whatever_the_format(capsys, tmp_path):
    """head_loads.csv is CSV in every run: its input columns are the cells of the states file verbatim (``+5``
    stays ``+5``) whether the pick table is CSV or Parquet; Parquet holds the numbers as numbers."""
    import pyarrow.parquet as pq

    rows = [f"{0.01 * i:.2f},+5,{2096 + i},1.538e3,note {i},2.1" for i in range(30)]
    states = write_states(tmp_path, "t,H,l_Y,l_S,label,omega3\n" + "\n".join(rows) + "\n")
    for fmt in ("csv", "parquet"):
        code, _, err = run(capsys, "loads", "-m", "transverse-72", "--states", str(states), "-r", "sandstone-60",
                           "--no-figures", "--format", fmt, "-o", str(tmp_path / fmt))
        assert code == 0, err
    assert (tmp_path / "csv" / "head_loads.csv").read_bytes() == (tmp_path / "parquet" / "head_loads.csv").read_bytes()
    header, head = read(tmp_path / "csv" / "head_loads.csv")
    assert header[:6] == ["t", "H", "l_Y", "l_S", "label", "omega3"] and head[0][:6] == ["0.00", "+5", "2096", "1.538e3",
                                                                                       "note 0", "2.1"]
    _, picks = read(tmp_path / "csv" / "pick_loads.csv")
    assert picks[0][:6] == head[0][:6]
    table = pq.read_table(tmp_path / "parquet" / "pick_loads.parquet")
    assert table["H"][0].as_py() == 5.0 and table["l_S"][0].as_py() == 1538.0 and table["label"][0].as_py() == "note 0"
