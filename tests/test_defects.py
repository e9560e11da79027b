"""Issue 8's defects, each with a test that failed before the fix (numbered as in the issue)."""

import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import roadheader as rh
from roadheader.kinematics.reference import PickMotion
from samples import MACHINE
from test_cli import assert_clean_error, fk_error, listing, read, run, write_states

PAPER = rh.load_machine("paper-2016")
T72 = rh.load_machine("transverse-72")


# 2 ------------------------------------------------------------- out= buffers are checked
@pytest.mark.parametrize("make, what", [
    (lambda n, p: PickMotion(*(np.empty((2, p, 3)) for _ in range(3))), "shape (1000, 1, 3)"),
    (lambda n, p: PickMotion(*(np.empty((n, p, 3), dtype=np.float32) for _ in range(3))), "float32"),
    (lambda n, p: PickMotion(*(np.empty((n, p, 3), order="F") for _ in range(3))), "C-contiguous"),
    (lambda n, p: (np.empty((n, p, 3)),) * 3, "PickMotion"),
])
def test_out_buffers_are_checked(make, what):
    n = 1000
    states = {"H": np.zeros(n), "l_Y": np.full(n, 2100.0), "l_S": np.full(n, 1538.0)}
    with pytest.raises(rh.InputError, match="out") as info:
        rh.forward(PAPER, states, out=make(n, PAPER.n_picks))
    assert what in str(info.value) or what == "C-contiguous"
    good = PickMotion(*(np.empty((n, 1, 3)) for _ in range(3)))
    assert rh.forward(PAPER, states, out=good).picks.position is good.position


# 3 ------------------------------------------------------------- theta4's range over the reachable interval
def test_machine_show_gives_theta4_its_range(capsys):
    code, out, _ = run(capsys, "machine", "show", "transverse-72")
    assert code == 0 and "theta4 over it: -1.5039 .. 13.7216 deg" in out


# 4 ------------------------------------------------------------- Parquet keeps numeric input columns numeric
def test_parquet_stores_numeric_input_columns_as_numbers(capsys, tmp_path):
    states = write_states(tmp_path, "t,H,l_Y,l_S,target_x,note,logged\n0.0,0,2100,1538,4300,a,\n1,10,2110,1540,4301.5,b,3\n")
    out = tmp_path / "o.parquet"
    assert run(capsys, "fk", "-m", "paper-2016", "--states", str(states), "--out", str(out))[0] == 0
    table = pq.read_table(out)
    for name in ("t", "target_x", "logged"):
        assert pa.types.is_floating(table[name].type), name
    assert table["note"].type == pa.string() and table["t"].to_pylist() == [0.0, 1.0]
    assert np.isnan(table["logged"].to_pylist()[0])


# 5 ------------------------------------------------------------- Newton at the singular ends
@pytest.mark.parametrize("end", [0, 1])
@pytest.mark.parametrize("solver", ["closed-form", "newton"])
@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_both_solvers_report_the_singular_ends(end, solver, backend):
    l_Y = rh.reachable_interval(PAPER.geometry)[end]
    with pytest.raises(rh.SingularPoseError):
        rh.forward(PAPER, {"H": 0.0, "l_Y": [l_Y], "l_Y_dot": 1.0, "l_S": 1538.0}, solver=solver, backend=backend)


# 6 ------------------------------------------------------------- view --results of fk output (no t)
def test_view_accepts_fk_output_without_t(capsys, tmp_path):
    states = write_states(tmp_path, "H,l_Y,l_S\n0,2100,1538\n100,2150,1600\n")
    res = tmp_path / "r.csv"
    assert run(capsys, "fk", "-m", "paper-2016", "--states", str(states), "--out", str(res))[0] == 0
    code, _, err = run(capsys, "view", "--results", str(res), "--out", str(tmp_path / "v.html"))
    assert code == 0, err
    assert "frames are numbered by state" in (tmp_path / "v.html").read_text()


# 7 ------------------------------------------------------------- names with placeholders stay text
def test_a_placeholder_in_a_name_does_not_break_the_page(capsys, tmp_path):
    machine = tmp_path / "m.toml"
    machine.write_text(MACHINE.replace('name = "two-picks"', 'name = "__SCRIPT__ __DATA__ </script>"')
                       .replace('name = "a"', 'name = "__PLOTLY__"'))
    out = tmp_path / "v.html"
    assert run(capsys, "view", "-m", str(machine), "--out", str(out))[0] == 0
    page = out.read_text()
    data = page.split('<script type="application/json" id="rh-data">')[1].split("</script>")[0]
    decoded = json.loads(data)
    assert decoded["pick_names"][0] == "__PLOTLY__" and "__SCRIPT__" in decoded["title"]
    assert page.count("window.rhView = view") == 1  # the page's script is in it once, where it belongs


# 8 ------------------------------------------------------------- CSV floats are floats; quoting per cell
def test_csv_whole_floats_read_back_as_floats(capsys, tmp_path):
    import csv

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
    from roadheader.io.tables import TableWriter

    with TableWriter(tmp_path / "q.csv", "csv") as w:
        w.write({"note": pa.array(["plain", "x"]), "v": np.array([1.0, 2.5])})
        w.write({"note": pa.array(['has, comma', 'quote "q"']), "v": np.array([3.0, 4.0])})
    assert (tmp_path / "q.csv").read_text() == 'note,v\nplain,1.0\nx,2.5\n"has, comma",3.0\n"quote ""q""",4.0\n'


# 9 ------------------------------------------------------------- a typo in a required key is named
@pytest.mark.parametrize("old, new, message", [
    ("l_J = 696.0", "l_j = 696.0", "geometry.l_j: unknown key; did you mean 'l_J'?"),
    ("[geometry]", "[geometri]", "geometri: unknown key; did you mean 'geometry'?"),
])
def test_a_typo_names_the_unknown_key_and_the_nearest(tmp_path, old, new, message):
    path = tmp_path / "m.toml"
    path.write_text(MACHINE.replace(old, new))
    with pytest.raises(rh.InputError, match=message.replace("?", r"\?")):
        rh.load_machine(path)


def test_a_typo_in_an_actuator_table_is_named(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "s"\nduration = 1.0\ndt = 0.1\n[actuators.H]\nprofile = "hold"\nvalue = 0.0\n'
                    '[actuators.l_Y]\nprofile = "hold"\nvalue = 2100.0\n[actuators.l_s]\nprofile = "hold"\nvalue = 1.0\n')
    with pytest.raises(rh.InputError, match=r"actuators.l_s: unknown key; did you mean 'l_S'\?"):
        rh.load_scenario(path)


# 11 ------------------------------------------------------------ usage messages
def test_no_arguments_prints_the_help(capsys):
    code, out, err = run(capsys)
    assert code == 0 and out.startswith("Usage: roadheader") and "simulate" in out and err == ""


def test_usage_messages_end_cleanly(capsys):
    code, _, err = run(capsys, "simulate", "--format", "xlsx")
    assert_clean_error(code, err, "'xlsx' is not one of 'csv', 'parquet' (see 'roadheader simulate --help')")
    assert ".;" not in err and ". (see" not in err


# 12 ------------------------------------------------------------ threads, stale outputs
def test_threads_beyond_the_cores_are_said(capsys, tmp_path):
    code, out, err = run(capsys, "simulate", "--out", str(tmp_path), "--no-figures", "--threads", "64")
    used = min(os.cpu_count(), 64)
    assert code == 0 and f"{used} thread(s)" in out and "--threads 64" in err


def test_a_rerun_removes_what_the_last_run_wrote_and_this_one_did_not(capsys, tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "mine.txt").write_text("the user's own file")
    run(capsys, "simulate", "--out", str(out))
    assert "fig4_boom_cylinder.png" in listing(out)
    run(capsys, "simulate", "--out", str(out), "--no-figures", "--format", "parquet")
    assert listing(out) == ["mine.txt", "pick_extremes.csv", "results.parquet"]


# 13 ------------------------------------------------------------ ik
def test_ik_keep_going_rows_are_nan_in_every_column(capsys, tmp_path):
    targets = write_states(tmp_path, "x,y,z,vx,vy,vz\n4300,1800,-900,1,2,3\n9000,0,0,1,2,3\n4300,1800,-900,,2,3\n",
                           name="t.csv")
    out = tmp_path / "o.csv"
    code, _, err = run(capsys, "ik", "-m", "transverse-72", "--targets", str(targets), "--out", str(out), "--keep-going")
    assert code == 0 and "2 of 3 targets" in err
    header, rows = read(out)
    for k in ("H", "H_dot", "l_Y_dot", "l_S_ddot", "cond"):
        col = [r[header.index(k)] for r in rows]
        assert col[0] != "nan" and col[1] == "nan" and col[2] == "nan", k


def test_ik_condition_number_without_velocities():
    res = rh.inverse(T72, [[4300.0, 1800.0, -900.0]])
    assert np.isfinite(res.cond).all() and res.cond[0] > 1


def test_face_inverse_keeps_to_the_branch():
    from roadheader.kinematics.inverse import face_inverse

    m = PAPER.replace(geometry=PAPER.geometry.replace(theta2_guess=3.0))  # the other assembly mode
    theta1, theta2, l_Y = face_inverse(m, [0.0], [1500.0], [1600.0])
    assert np.isnan(theta2).all() and np.isnan(l_Y).all()
    theta1, theta2, l_Y = face_inverse(PAPER, [0.0], [1500.0], [1600.0])
    assert np.isfinite(theta2).all()


def test_ik_singular_jacobian_is_a_row_error():
    from roadheader.kinematics.inverse import Point

    lo, hi = rh.reachable_interval(PAPER.geometry)
    state = {"H": [0.0], "l_Y": [hi], "l_S": [1600.0]}
    o3 = rh.forward(PAPER.replace(picks=rh.Picks.explicit(("O3",), [[0.0, 0.0, 0.0]])), state,
                    errors="nan").picks.position[0]
    with pytest.raises(rh.SingularPoseError, match="singular pose"):
        rh.inverse(PAPER, o3, [[1.0, 0.0, 0.0]], point=Point(np.zeros(3)))


# 14 ------------------------------------------------------------ view --out, fk on results
def test_view_needs_an_html_name(capsys, tmp_path):
    code, _, err = run(capsys, "view", "--out", str(tmp_path / "view.txt"))
    assert_clean_error(code, err, "view.txt", ".html")
    assert not (tmp_path / "view.txt").exists()


def test_fk_on_a_results_file_says_how_to_feed_it_back(capsys, tmp_path):
    run(capsys, "simulate", "--out", str(tmp_path / "s"), "--no-figures")
    results = tmp_path / "s" / "results.csv"
    code, err, _ = fk_error(capsys, tmp_path, results.read_text())
    assert_clean_error(code, err, "results file of simulate or fk", "--from-results")
    again = tmp_path / "again.csv"
    assert run(capsys, "fk", "-m", "paper-2016", "--states", str(results), "--from-results", "--out", str(again))[0] == 0
    assert again.read_text() == results.read_text()


# 16 ------------------------------------------------------------ what the fuzzing found (the fuzz tests are in test_fuzz)
def test_deeply_nested_toml(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(rh.InputError, match="nested too deeply|not valid TOML"):
        rh.load_machine(path)


@pytest.mark.parametrize("dt, message", [("1e-9", "gives 4e+10 states"), ("5e-324", "states; at most"),
                                         ("1e308", "longer than duration"), ("nan", "must be a finite number")])
def test_absurd_time_steps(capsys, tmp_path, dt, message):
    code, _, err = run(capsys, "simulate", "--dt", dt, "--out", str(tmp_path / "o"))
    assert_clean_error(code, err, message)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("plan, message", [({"dt": 5e-301}, "plan.dt: dt = 5e-301 is outside [0.0001"),
                                           ({"sample": 1e-9}, "plan.sample: sample = 1e-09 is outside [0.001")])
def test_absurd_plan_steps(plan, message):
    from roadheader.io.schemas.section import section_from_file_data

    with pytest.raises(rh.InputError, match=message.replace("[", r"\[").replace(".", r"\.")):
        section_from_file_data({"name": "s", "profile": {"shape": "rectangle", "width": 4500.0, "height": 3500.0},
                                "plan": plan}, "s.toml")


@pytest.mark.parametrize("old, new, key", [
    ("l_Z = 1270.0", "l_Z = 1e300", "geometry.l_Z"),
    ("r2 = [1360.0, 165.0, 0.0]", "r2 = [1e302, 165.0, 0.0]", "geometry.r2"),
    ("r1 = [79.0, 591.0, 515.0]", "r1 = [1e300, 591.0, 515.0]", "picks"),
])
def test_huge_geometry_is_an_error(tmp_path, old, new, key):
    path = tmp_path / "m.toml"
    path.write_text(MACHINE.replace(old, new))
    with pytest.raises(rh.InputError, match=key):
        rh.load_machine(path)


@pytest.mark.parametrize("column, value", [("H_dot", "1e155"), ("omega3", "-1e308"), ("l_S_ddot", "1e200")])
def test_huge_rates_are_row_errors_not_infinite_results(capsys, tmp_path, column, value):
    code, err, _ = fk_error(capsys, tmp_path, f"H,l_Y,l_S,{column}\n0,2100,1538,{value}\n")
    assert_clean_error(code, err, "row 1 (line 2)", f"{column} = ", "beyond any machine's")


def test_huge_target_rates_and_empty_target_cells(capsys, tmp_path):
    for text in ("x,y,z,vx,vy,vz\n4300,1800,-900,0,Infinity,0\n", "x,y,z\n4300,,-900\n"):
        targets = write_states(tmp_path, text, name="t.csv")
        code, _, err = run(capsys, "ik", "-m", "transverse-72", "--targets", str(targets), "--out", str(tmp_path / "o.csv"))
        assert_clean_error(code, err, "row 1 (line 2)")
        assert not (tmp_path / "o.csv").exists()


def test_partial_target_triples_are_an_error(capsys, tmp_path):
    targets = write_states(tmp_path, "x,y,z,ax,ay\n4300,1800,-900,0,0\n", name="t.csv")
    code, _, err = run(capsys, "ik", "-m", "transverse-72", "--targets", str(targets), "--out", str(tmp_path / "o.csv"))
    assert_clean_error(code, err, "columns ax, ay given without az")


def test_duplicated_results_column_and_text_numbers(capsys, tmp_path):
    dup = write_states(tmp_path, "t,pick,l_Y,l_S,H,l_Y\n0,paper,2100,1538,0,2100\n", name="dup.csv")
    code, _, err = run(capsys, "view", "--results", str(dup), "--out", str(tmp_path / "v.html"))
    assert_clean_error(code, err, "dup.csv", "duplicate column(s) l_Y")
    text = write_states(tmp_path, 't,pick,l_Y,l_S,H\n0,paper,"2,096",1538,0\n', name="text.csv")
    code, _, err = run(capsys, "view", "--results", str(text), "--out", str(tmp_path / "v.html"))
    assert_clean_error(code, err, "text.csv", "column l_Y holds")


def test_latin1_polygon_file(tmp_path):
    (tmp_path / "o.csv").write_bytes("u,v\n0,0\n1000,0\n0,1000\n# caf\xe9\n".encode("latin-1"))
    (tmp_path / "s.toml").write_text('name = "p"\n[profile]\nshape = "polygon"\nfile = "o.csv"\n')
    with pytest.raises(rh.InputError, match="cannot read"):
        rh.load_section(tmp_path / "s.toml")


def test_failing_machine_show_writes_neither_output(capsys, tmp_path):
    picks = tmp_path / "p.csv"
    picks.write_text("old\n")
    blocker = tmp_path / "figures"
    blocker.write_text("a file where the directory should go")
    code, _, err = run(capsys, "machine", "show", "transverse-72", "--picks-csv", str(picks), "--figures", str(blocker))
    assert_clean_error(code, err, "not a directory")
    assert picks.read_text() == "old\n" and not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_output_path_with_a_trailing_slash(capsys, tmp_path):
    targets = write_states(tmp_path, "x,y,z\n4300,1800,-900\n", name="t.csv")
    code, _, err = run(capsys, "ik", "-m", "transverse-72", "--targets", str(targets), "--out", str(tmp_path) + "/sub/")
    assert code == 2 and err.startswith("error: ")


def test_control_characters_stay_on_one_line(capsys, tmp_path):
    code, _, err = run(capsys, "simulate", "--machine", "bad\rname\nhere")
    assert_clean_error(code, err, "bad\\rname\\nhere")


def test_l_Y_zero_is_unreachable_in_the_kernel():
    for l_Y in (0.0, -0.0):
        with pytest.raises(rh.UnreachableError):
            rh.forward(PAPER, {"H": [0.0], "l_Y": [l_Y], "l_S": [1538.0], "l_Y_dot": [1.0]})


def test_a_tiny_axis_is_a_direction(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text(MACHINE.replace("r1 = [79.0, 591.0, 515.0]", "r1 = [79.0, 591.0, 515.0]\naxis = [0.0, 1e-200, 0.0]"))
    np.testing.assert_array_equal(rh.load_machine(path).axes[0], [0.0, 1.0, 0.0])


def test_a_full_disk_names_the_file(tmp_path):
    """SIGXFSZ ignored and a 64 kB file-size limit: the write fails with EFBIG, reported with the file's name."""
    code = ("import resource, signal, sys; signal.signal(signal.SIGXFSZ, signal.SIG_IGN); "
            "resource.setrlimit(resource.RLIMIT_FSIZE, (65536, 65536)); "
            "from roadheader.cli import main; main(sys.argv[1:])")
    proc = subprocess.run([sys.executable, "-c", code, "simulate", "--no-figures", "--out", str(tmp_path / "o")],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stderr.startswith("error: results.csv: cannot be written"), proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "o").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".partial")]


def test_ctrl_c_while_importing_is_one_line():
    code = ("import builtins; real = builtins.__import__\n"
            "def imp(name, *a, **k):\n"
            "    if name == 'numba': raise KeyboardInterrupt\n"
            "    return real(name, *a, **k)\n"
            "builtins.__import__ = imp\n"
            "from roadheader.cli import main; main(['machine', 'show'])\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 130 and proc.stderr == "error: interrupted\n"


@pytest.mark.parametrize("sig, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_mid_run_leaves_nothing(tmp_path, sig, status):
    out = tmp_path / "o"
    proc = subprocess.Popen([sys.executable, "-m", "roadheader", "simulate", "-m", "transverse-72", "--dt", "0.001",
                             "--no-figures", "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    deadline = time.time() + 60
    while not [p for p in tmp_path.iterdir() if p.name.endswith(".partial")] and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == status and err.strip().endswith(("error: terminated", "error: interrupted")), err
    assert list(tmp_path.iterdir()) == []


def test_what_a_killed_run_left_is_removed_by_the_next(capsys, tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale_dir = tmp_path / f".o.{dead.pid}.abcd.partial"
    stale_dir.mkdir()
    (stale_dir / "results.csv").write_text("half")
    stale_file = tmp_path / f".x.csv.{dead.pid}.efgh.partial"
    stale_file.write_text("half")
    alive = tmp_path / f".y.csv.{os.getpid()}.ijkl.partial"
    alive.write_text("a run in progress")
    assert run(capsys, "simulate", "--no-figures", "--out", str(tmp_path / "o"))[0] == 0
    assert not stale_dir.exists() and not stale_file.exists() and alive.exists()


def test_numba_without_a_writable_cache_compiles_without_it(monkeypatch):
    import numba

    from roadheader import compiled

    calls = []
    real = numba.njit

    def njit(*args, cache=False, **kw):
        calls.append(cache)
        if cache:
            raise RuntimeError("cannot cache function 'f': no locator available for file '/ro/kernel.py'")
        return real(*args, **kw)

    monkeypatch.setattr(numba, "njit", njit)
    f = compiled.jit()(lambda x: x + 1)
    assert calls == [True, False] and f(1) == 2


# 17 ------------------------------------------------------------ the Python API checks its arguments
STATE = {"H": [0.0], "l_Y": [2100.0], "l_S": [1538.0]}


@pytest.mark.parametrize("call, key", [
    (lambda: rh.forward(PAPER, STATE, errors="bogus"), "errors"),
    (lambda: rh.forward(PAPER, STATE, solver="fsolve"), "solver"),
    (lambda: rh.forward(PAPER, STATE, backend="gpu"), "backend"),
    (lambda: rh.forward(PAPER, STATE, threads=0), "threads"),
    (lambda: rh.forward(PAPER, {**STATE, "l_Y": []}), "states"),
    (lambda: rh.forward(PAPER, {**STATE, "l_Y": [1.0, 2.0], "l_S": [1.0, 2.0, 3.0]}), "states"),
    (lambda: rh.forward(PAPER, {**STATE, "l_Y": [[2100.0]]}), "l_Y"),
    (lambda: rh.forward(PAPER, {**STATE, "l_Y": "2100"}), "l_Y"),
    (lambda: rh.forward(PAPER, {**STATE, "l_Y": b"2100"}), "l_Y"),
    (lambda: rh.forward(PAPER, {**STATE, "l_Y": None}), "l_Y"),
    (lambda: rh.forward(PAPER, [1, 2, 3]), "states"),
    (lambda: rh.forward("paper-2016", STATE), "machine"),
    (lambda: rh.make_states(PAPER, {"l_Y": 1.0}), "states"),
    (lambda: rh.solve_loop(PAPER.geometry, [], solver="x"), "solver"),
    (lambda: rh.solve_loop(PAPER.geometry, "abc"), "l_Y"),
    (lambda: rh.simulate(PAPER, rh.load_scenario("paper-2016"), t=[]), "t"),
    (lambda: rh.simulate(PAPER, "paper-2016"), "scenario"),
    (lambda: rh.inverse(PAPER, [[1.0, 2.0]]), "targets"),
    (lambda: rh.inverse(PAPER, [[4300.0, 1800.0, 0.0]], errors="ignore"), "errors"),
    (lambda: rh.inverse(PAPER, [[4300.0, 1800.0, 0.0]], velocities=[[1.0, 2.0, 3.0]] * 2), "velocities"),
    (lambda: rh.Geometry(1270.0, 696.0, [1, 2], [20, -510, 0], [-618, -461, 0], 1500.0), "r2"),
    (lambda: rh.Geometry(1270.0, 696.0, [1360, 165, 0], [20, -510, 0], [-618, -461, 5], 1500.0), "r3"),
    (lambda: rh.Machine("m", PAPER.geometry), "picks"),
    (lambda: rh.Machine("m", PAPER.geometry, rh.Picks.explicit(["a", "a"], [[0, 0, 1], [0, 1, 0]])), "names"),
    (lambda: rh.load_machine(None), None),
])
def test_public_functions_check_their_arguments(call, key):
    with pytest.raises(rh.InputError) as info:
        call()
    assert isinstance(info.value, ValueError) and "\n" not in str(info.value)
    if key is not None:
        assert info.value.key == key or key in str(info.value)


def test_models_compare_and_hash():
    a, b = rh.load_machine("transverse-72"), rh.load_machine("transverse-72")
    assert a == b and hash(a) == hash(b) and a.geometry == b.geometry and len({a, b, PAPER}) == 2
    assert a.replace(limits=rh.Limits()) != a


def test_two_threads_call_forward_at_once():
    """Concurrent calls (as Dask's threads make them) give the results of sequential ones."""
    n = 4000
    t = np.linspace(0, 40, n)
    states = [{"H": 20 * t + k, "l_Y": 2100 + 3 * t, "l_S": np.full(n, 1600.0), "theta3": 2.1 * t,
               "omega3": np.full(n, 2.1), "H_dot": np.full(n, 30.0)} for k in range(2)]
    expected = [rh.forward(T72, s).picks.acceleration for s in states]
    results, errors = [None, None], []

    def work(k):
        try:
            for _ in range(5):
                results[k] = rh.forward(T72, states[k], threads=2).picks.acceleration
        except Exception as exc:  # noqa: BLE001 -- reported below
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors
    for k in range(2):
        np.testing.assert_array_equal(results[k], expected[k])
