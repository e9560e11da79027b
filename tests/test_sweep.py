"""Design studies on a real Dask cluster: a LocalCluster of 2 workers, ``dask scheduler`` and ``dask worker``
processes, a worker killed mid-study, a command interrupted (SIGINT) and killed (SIGKILL) and resumed, and
designs that are invalid or fail while they run."""

import itertools
import os
import signal
import subprocess
import sys
import time
from importlib import resources
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import roadheader as rh
from roadheader.sweeps.engine import RAN
from roadheader.errors import InputError
from roadheader.sweeps.study import set_key
from test_cli import assert_clean_error, run

#: The columns that depend only on the study, not on where or how fast a design ran.
STABLE = ["design", "id", "machine.cutting_head.lead", "rock.ucs", "specific_energy", "torque_peak",
          "peak_pick_force", "peak_F_Y", "status", "error"]


def study_file(tmp_path, duration=3.0, extra="", lead="[1800.0, 2400.0]", ucs="[40.0, 60.0]"):
    """A small study: transverse-72 on the cutting cycle cut short, two leads x two rock strengths."""
    text = (resources.files("roadheader.io") / "presets" / "cutting-cycle.scenario.toml").read_text()
    (tmp_path / "short.scenario.toml").write_text(text.replace("duration = 60.0", f"duration = {duration}"))
    path = tmp_path / "study.toml"
    path.write_text(f"""
name = "small"
machine = "transverse-72"
scenario = "short.scenario.toml"
rock = "sandstone-60"
metrics = ["specific_energy", "torque_peak", "peak_pick_force", "peak_F_Y"]
[vary]
"machine.cutting_head.lead" = {lead}
rock.ucs = {ucs}
{extra}
""")
    return path


@pytest.fixture(scope="module")
def cluster():
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address="127.0.0.1:0",
                      host="127.0.0.1") as c, Client(c) as cl:
        yield cl


def written(designs) -> int:
    """How many designs a study's ``designs/`` holds (those finished together share a file)."""
    n = 0
    for p in designs.glob("*.parquet") if designs.is_dir() else ():
        try:
            n += len(pd.read_parquet(p, columns=["id"]))
        except (OSError, ValueError):         # renamed or replaced while read
            pass
    return n


def stable(table):
    return table[STABLE].reset_index(drop=True)


def test_study_designs_and_ids(tmp_path):
    study = rh.load_study(study_file(tmp_path))
    assert study.n_designs == 4 and study.keys == ("machine.cutting_head.lead", "rock.ucs")
    designs = study.designs()
    assert designs[1] == {"machine.cutting_head.lead": 1800.0, "rock.ucs": 60.0}     # the first key varies slowest
    ids = [study.design_id(d) for d in designs]
    assert len(set(ids)) == 4 and ids == [rh.load_study(study_file(tmp_path)).design_id(d) for d in designs]
    files = study.files(designs[3])
    assert files["machine"][0]["cutting_head"]["lead"] == 2400.0 and files["rock"][0]["ucs"] == 60.0
    assert study.bases["machine"][0]["cutting_head"]["lead"] == 1800.0              # the base is left alone
    sampled = rh.load_study(study_file(tmp_path, extra='[sample]\nmethod = "latin-hypercube"\nn = 6\nseed = 3',
                                       lead="{from = 1200.0, to = 3600.0, num = 2}"))
    a, b = sampled.designs(), sampled.designs()
    assert len(a) == 6 and a == b
    leads = sorted(d["machine.cutting_head.lead"] for d in a)
    assert all(1200 <= x <= 3600 for x in leads) and len(set(leads)) == 6              # drawn, not gridded
    # one draw per sixth of the range: a Latin hypercube
    assert sorted(int((x - 1200) / 400) for x in leads) == [0, 1, 2, 3, 4, 5]


@pytest.mark.parametrize("extra, lead, parts", [
    ("", "[]", ["vary.machine.cutting_head.lead", "empty"]),
    ("", "{from = 1.0, to = 2.0}", ["vary.machine.cutting_head.lead", "from, to, num"]),
    ('"head.lead" = [1.0]', "[1800.0]", ["vary.head.lead", "machine.KEY"]),
    ('metrics = ["coverage"]', "[1800.0]", ["coverage", "section"]),
    ('"machine.cuting_head.lead" = [1.0]', "[1800.0]", ["vary.machine.cuting_head.lead", "no such table"]),
    ('"machine.cutting_head.leed" = [1.0]', "[1800.0]", ["vary.machine.cutting_head.leed", "unknown key", "lead"]),
])
def test_bad_study_files(capsys, tmp_path, extra, lead, parts):
    path = study_file(tmp_path, lead=lead)
    text = path.read_text()
    if extra.startswith("metrics"):
        text = text.replace('metrics = ["specific_energy", "torque_peak", "peak_pick_force", "peak_F_Y"]', extra)
    else:
        text += extra + "\n"
    path.write_text(text)
    code, _, err = run(capsys, "sweep", str(path), "--out", str(tmp_path / "out"))
    assert_clean_error(code, err, "study.toml", *parts)
    assert not (tmp_path / "out").exists()


def test_set_key_paths():
    data = {"a": {"b": [1.0, 2.0]}, "c": 3.0}
    set_key(data, "a.b[1]", 5.0)
    set_key(data, "a.new", 1.0)
    assert data == {"a": {"b": [1.0, 5.0], "new": 1.0}, "c": 3.0}
    for key in ("x.y", "a.b[7]", "c.d"):
        with pytest.raises(InputError):
            set_key(data, key, 0.0)


@pytest.mark.slow
def test_local_cluster_runs_a_study_with_invalid_and_failing_designs(cluster, tmp_path):
    """A design whose rock is invalid (ucs 4 MPa below the base bts: a value the file bounds allow, in a
    combination it refuses) and one that fails while it runs (the boom cannot reach its lift): both
    rows carry their error, the others are computed."""
    path = study_file(tmp_path, ucs="[60.0, 4.0]", extra='"scenario.actuators.l_Y.value" = [1900.0, 9000.0]')
    table = rh.sweep(path, cluster, out=tmp_path / "out")
    assert len(table) == 8 and list(table["design"]) == list(range(8))
    assert table["id"].is_unique
    by = {(r["rock.ucs"], r["scenario.actuators.l_Y.value"], r["machine.cutting_head.lead"]): r
          for _, r in table.iterrows()}
    ok = by[(60.0, 1900.0, 1800.0)]
    assert ok["status"] == "ok" and ok["specific_energy"] > 0 and ok["peak_F_Y"] > 1e5
    invalid = by[(4.0, 1900.0, 1800.0)]
    assert invalid["status"] == "invalid" and "smaller than ucs" in invalid["error"]
    failed = by[(60.0, 9000.0, 1800.0)]
    assert failed["status"] == "failed" and "l_Y" in failed["error"] and np.isnan(failed["specific_energy"])
    assert set(table["worker"]) <= {str(w) for w in range(2)} | set(cluster.scheduler_info()["workers"])
    assert (table["seconds"] > 0).all()
    on_disk = pd.read_parquet(tmp_path / "out" / "sweep.parquet")
    pd.testing.assert_frame_equal(stable(on_disk), stable(table))


@pytest.mark.slow
def test_cli_counts_the_designs_that_did_not_run(capsys, tmp_path):
    path = study_file(tmp_path, ucs="[60.0, 4.0]")
    code, out, err = run(capsys, "sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "2")
    assert code == 0
    assert "2 of 4 designs did not run" in err and "invalid" in err
    assert "best 2 by specific_energy" in out and (tmp_path / "out" / "sweep.png").is_file()
    # the same study again resumes (nothing left to run); another study is refused unless --force
    code, out, _ = run(capsys, "sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "1")
    assert code == 0 and "4 already done, 0 run now" in out
    path.write_text(path.read_text().replace("rock.ucs = [60.0, 4.0]", "rock.ucs = [50.0]"))
    code, _, err = run(capsys, "sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "1")
    assert_clean_error(code, err, "holds another study", "--force")
    code, out, _ = run(capsys, "sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "1", "--force")
    assert code == 0 and "2 run now" in out


@pytest.mark.slow
def test_dask_scheduler_and_worker_processes(cluster, tmp_path):
    """`dask scheduler` and two `dask worker` processes, the study through --scheduler-file: the same table."""
    path = study_file(tmp_path)
    local = rh.sweep(path, cluster)
    sched = tmp_path / "scheduler.json"
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    procs = [subprocess.Popen(dask + ["--host", "127.0.0.1", "--port", "0", "--no-dashboard",  # loopback only
                               "--scheduler-file", str(sched)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(200):
            if sched.is_file():
                break
            time.sleep(0.05)
        for _ in range(2):
            procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file",
                                           str(sched), "--host", "127.0.0.1", "--nthreads", "1", "--no-dashboard"],
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(scheduler_file=str(sched), timeout="30s") as c:
            c.wait_for_workers(2, timeout=60)
        out = subprocess.run([sys.executable, "-m", "roadheader", "sweep", str(path), "--out", str(tmp_path / "remote"),
                              "--scheduler-file", str(sched), "--no-figures"], capture_output=True, text=True,
                             timeout=300)
        assert out.returncode == 0, out.stderr
        assert "worker(s))" in out.stdout and "the cluster at tcp://" in out.stdout
    finally:
        for p in procs[::-1]:
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
    remote = pd.read_parquet(tmp_path / "remote" / "sweep.parquet")
    pd.testing.assert_frame_equal(stable(remote), stable(local))


@pytest.mark.slow
def test_a_worker_killed_mid_study_loses_nothing(tmp_path):
    from distributed import Client, LocalCluster

    path = study_file(tmp_path, duration=8.0, lead="[1200.0, 1800.0, 2400.0, 3600.0]", ucs="[40.0, 60.0]")
    reference = rh.sweep(path, workers=1)
    killed = []
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address="127.0.0.1:0",
                      host="127.0.0.1") as c, Client(c) as cl:
        pids = cl.run(os.getpid)

        def kill_one(row):
            if not killed:                        # the other designs are queued or running on both workers
                victim = sorted(pids.values())[0]
                os.kill(victim, signal.SIGKILL)
                killed.append(victim)
        table = rh.sweep(path, cl, out=tmp_path / "out", progress=kill_one)
    assert killed
    assert len(table) == 8 and table["id"].is_unique and table["status"].isin(RAN).all()   # every design ran
    pd.testing.assert_frame_equal(stable(table), stable(reference))


def long_study(tmp_path):
    """A study to interrupt: 16 designs of a 40 s cycle (about a second each on this VM, one a task), so that once
    the first designs are written seconds of work remain however fast the machine (8 designs of an 8 s cycle ran in
    chunks and were all done before the signal landed)."""
    return study_file(tmp_path, duration=40.0, lead="[1200.0, 1800.0, 2400.0, 3600.0]",
                      ucs="[30.0, 45.0, 60.0, 75.0]")


LONG_STUDY_DESIGNS = 16


@pytest.mark.slow
def test_an_interrupted_study_resumes_to_the_same_table(tmp_path):
    """Interrupted twice -- Ctrl-C of the command, then kill -9 of the command and its cluster during the first
    resume -- and resumed each time: the table is the uninterrupted run's.  (One study for both signals: each
    whole run of it costs a minute on two cores.)"""
    path = long_study(tmp_path)
    n = LONG_STUDY_DESIGNS
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "roadheader", "sweep", str(path), "--out", str(out), "--workers", "2",
            "--no-figures"]
    designs = out / "designs"
    partial = 0
    for sig in (signal.SIGINT, signal.SIGKILL):
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
        deadline = time.time() + 120
        while time.time() < deadline and written(designs) < partial + 2:
            time.sleep(0.05)
        assert proc.poll() is None, "the study finished before it could be interrupted"
        if sig == signal.SIGKILL:
            os.killpg(proc.pid, sig)              # the command and its cluster, as a kill -9 of the job does
        else:
            proc.send_signal(sig)
        proc.communicate(timeout=120)
        assert proc.returncode == (130 if sig == signal.SIGINT else -9)
        assert partial + 2 <= written(designs) < n
        partial = written(designs)
    again = subprocess.run(argv, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert f"{n} designs ({partial} already done, {n - partial} run now)" in again.stdout
    resumed = pd.read_parquet(out / "sweep.parquet")
    whole = rh.sweep(path, workers=1)
    assert len(whole) == n and whole["status"].isin(RAN).all()
    pd.testing.assert_frame_equal(stable(resumed), stable(whole))


def test_a_study_file_without_a_name_takes_its_file_name(tmp_path):
    path = study_file(tmp_path)
    path.write_text(path.read_text().replace('name = "small"\n', ""))
    assert rh.load_study(path).name == "study"
    named = tmp_path / "lacing.study.toml"
    named.write_text(path.read_text())
    assert rh.load_study(named).name == "lacing"


# ------------------------------------------------------------ refused studies and options write nothing

@pytest.mark.parametrize("options, content, parts", [
    (["--scheduler", "tcp://127.0.0.1:9", "--scheduler-file", "sched.json"], "", ["--scheduler or --scheduler-file"]),
    (["--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", "1"], "", ["cannot reach", "tcp://127.0.0.1:9", "1 s"]),
    (["--scheduler-file", "missing.json"], "", ["missing.json", "no such scheduler file"]),
    (["--scheduler-file", "sched.json"], '{"address": 5}', ["not a scheduler file", "address"]),
    (["--scheduler-file", "sched.json"], "", ["not a scheduler file", "address"]),
    (["--scheduler-file", "sched.json"], "[1, 2]", ["not a scheduler file", "address"]),
    (["--scheduler-file", "sched.json"], '{"address": "tcp://127.0.0.1:9"}', ["cannot reach", "sched.json"]),
])
def test_a_sweep_that_cannot_start_writes_nothing(capsys, tmp_path, monkeypatch, options, content, parts):
    """Bad engine options, a scheduler not there (bounded wait), a missing or malformed scheduler file: one line,
    exit 2, in a time bound, and --out untouched (also when --force would replace another study there)."""
    options = options + (["--connect-timeout", "2"] if "--connect-timeout" not in options else [])
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sched.json").write_text(content)
    path = study_file(tmp_path)
    start = time.perf_counter()
    code, _, err = run(capsys, "sweep", str(path), "--out", str(tmp_path / "out"), *options)
    assert_clean_error(code, err, *parts)
    assert time.perf_counter() - start < 30
    assert not (tmp_path / "out").exists()
    # another study's results in --out, --force: still there after the refusal
    other = tmp_path / "other"
    (other / "designs").mkdir(parents=True)
    (other / "study.json").write_text('{"name": "x", "source": "y", "identity": "z"}\n')
    (other / "designs" / "a.parquet").write_bytes(b"kept")
    code, _, err = run(capsys, "sweep", str(path), "--out", str(other), "--force", *options)
    assert_clean_error(code, err, *parts)
    assert sorted(p.name for p in other.rglob("*")) == ["a.parquet", "designs", "study.json"]
    assert (other / "study.json").read_text().startswith('{"name": "x"')


def test_a_sweep_without_dask_says_how_to_install_it_and_writes_nothing(capsys, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)          # import distributed -> ImportError
    code, _, err = run(capsys, "sweep", str(study_file(tmp_path)), "--out", str(tmp_path / "lacing"))
    assert_clean_error(code, err, "pip install 'roadheader[sweep]'")
    assert not (tmp_path / "lacing").exists()


def test_the_guide_shows_the_install_line_where_a_study_first_needs_it():
    text = (Path(__file__).resolve().parents[1] / "docs" / "guides" / "studies.md").read_text(encoding="utf-8")
    studies = text.index("# Design studies on Dask")
    first = text.index("roadheader sweep ", studies)
    assert "'.[sweep]'" in text[studies:first] or "'roadheader[sweep]'" in text[studies:first]


@pytest.mark.parametrize("kwargs, parts", [
    ({"workers": 1.5}, ["workers = 1.5", "whole number"]),
    ({"workers": 0}, ["workers = 0"]),
    ({"workers": True}, ["workers = True"]),
    ({"timeout": float("nan")}, ["timeout"]),
    ({"out": "FILE"}, ["is a file", "directory"]),
    ({"out": 5}, ["out = 5"]),
])
def test_sweep_arguments_are_checked_before_anything_starts(tmp_path, kwargs, parts):
    (tmp_path / "FILE").write_text("x")
    if kwargs.get("out") == "FILE":
        kwargs = {"out": tmp_path / "FILE"}
    with pytest.raises(InputError) as info:
        rh.sweep(study_file(tmp_path), **kwargs)
    for p in parts:
        assert p in str(info.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["FILE", "short.scenario.toml", "study.toml"]


# ------------------------------------------------------------ the study parser: every TOML value, any size

@pytest.mark.parametrize("vary, parts", [
    ("rock.ucs = [40.0, nan]", ["vary.rock.ucs", "nan", "finite"]),
    ("rock.ucs = [inf]", ["vary.rock.ucs", "inf"]),
    ("rock.ucs = [1979-05-27]", ["vary.rock.ucs", "date 1979-05-27"]),
    ("rock.ucs = 1979-05-27T07:32:00", ["vary.rock.ucs", "datetime"]),
    ("rock.ucs = {from = 40.0, to = nan, num = 3}", ["vary.rock.ucs", "finite"]),
    ("rock.ucs = {from = 40.0, to = 80.0, num = 9223372036854775807}", ["num = 9223372036854775807", "at most"]),
    ("rock.ucs = {from = 40.0, to = 80.0, num = 1000000000}", ["num = 1000000000", "at most"]),
    ("rock.ucs = {from = 40.0, to = 80.0, num = 1000}\nrock.bts = {from = 1.0, to = 4.0, num = 1001}",
     ["2002000 designs", "at most"]),
    ("rock.ucs = [40.0, 40.0]", ["vary.rock.ucs", "twice"]),
    ("rock.ucs = {from = 40.0, to = 40.0, num = 3}", ["vary.rock.ucs", "not all different"]),
    # values the file refuses (its bounds) or a range whose span overflows: inf/NaN designs and ids before
    ("rock.ucs = {from = -1e308, to = 1e308, num = 3}", ["vary.rock.ucs", "too far apart", "overflows"]),
    ("rock.ucs = {from = -1e300, to = 1e300, num = 3}",
     ["vary.rock.ucs: ", "ucs = -1e+300 is outside [0.001, 10000] MPa"]),
    ("rock.ucs = {from = 40.0, to = 1e5, num = 3}", ["vary.rock.ucs: ", "ucs = 100000 is outside [0.001, 10000] MPa"]),
    ("rock.ucs = [60.0, -5.0, 80.0]", ["vary.rock.ucs: ", "ucs = -5 is outside"]),
    ('"scenario.duration" = [3.0, 0.0]', ["vary.scenario.duration: ", "duration = 0 is outside"]),
])
def test_bad_vary_values_are_the_studys_error(tmp_path, vary, parts):
    path = study_file(tmp_path)
    path.write_text(path.read_text().replace("rock.ucs = [40.0, 60.0]", vary))
    start = time.perf_counter()
    with pytest.raises(InputError) as info:
        rh.load_study(path)
    assert time.perf_counter() - start < 5                 # counted, not allocated
    message = str(info.value)
    assert message.startswith(str(path)) and "\n" not in message
    for p in parts:
        assert p in message, (p, message)


def test_a_study_with_values_the_files_refuse_is_one_line_and_leaves_nothing(capsys, tmp_path):
    path = study_file(tmp_path, ucs="{from = -1e308, to = 1e308, num = 3}")
    code, _, err = run(capsys, "sweep", str(path), "-o", str(tmp_path / "out"))
    assert_clean_error(code, err, "vary.rock.ucs", "overflows")
    assert not (tmp_path / "out").exists()
    assert err.count("vary.rock.ucs") == 1                  # the key once, not "vary.rock.ucs: vary.rock.ucs:"


def test_a_local_cluster_that_cannot_start_is_one_line_and_leaves_nothing(tmp_path):
    """Dask's workers cannot make their directory (DASK_TEMPORARY_DIRECTORY under a file): was a RuntimeError
    traceback and exit 1."""
    (tmp_path / "file").write_text("x")
    env = {**os.environ, "DASK_TEMPORARY_DIRECTORY": str(tmp_path / "file" / "dask")}
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "roadheader", "sweep", str(study_file(tmp_path)), "-o", str(out),
                           "--workers", "1"], env=env, capture_output=True, text=True, timeout=120)
    assert_clean_error(proc.returncode, proc.stderr, "cannot start a local Dask cluster",
                       f"DASK_TEMPORARY_DIRECTORY={tmp_path / 'file' / 'dask'}")
    assert not out.exists()


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1979-05-27", "07:32:00", "1979-05-27T07:32:00Z"])
def test_a_base_file_with_any_toml_value_has_design_ids(tmp_path, value):
    """A base file's value that JSON has not (NaN, inf, dates): the study has its ids; a design that keeps the
    value is invalid (the file's own error), one that replaces it is not."""
    text = (resources.files("roadheader.io") / "presets" / "sandstone-60.rock.toml").read_text()
    (tmp_path / "odd.rock.toml").write_text(text.replace("bts = 5.0", f"bts = {value}"))
    path = study_file(tmp_path)
    path.write_text(path.read_text().replace('rock = "sandstone-60"', 'rock = "odd.rock.toml"')
                    .replace("rock.ucs = [40.0, 60.0]", "rock.bts = [4.0]"))
    study = rh.load_study(path)
    ids = [study.design_id(d) for d in study.designs()]
    assert len(set(ids)) == 2 and all(len(i) == 16 for i in ids) and len(study.identity) == 32
    from roadheader.sweeps.metrics import build_design

    assert build_design(study.files(study.designs()[0]))[2].bts == 4.0
    path.write_text(path.read_text().replace("rock.bts = [4.0]", "rock.ucs = [60.0]"))
    base_only = rh.load_study(path)
    with pytest.raises(InputError, match="bts"):
        build_design(base_only.files(base_only.designs()[0]))


def _toml_values():
    scalars = (st.floats() | st.integers(-2**63, 2**63 - 1) | st.booleans() | st.text(max_size=5)
               | st.dates() | st.times() | st.datetimes())
    return st.recursive(scalars, lambda inner: st.lists(inner, max_size=3)
                        | st.dictionaries(st.text(max_size=4), inner, max_size=3), max_leaves=6)


_KEYS = st.sampled_from(["rock.ucs", "rock.bts", "machine.cutting_head.lead", "scenario.duration",
                         "machine.geometry.r2[1]", "machine.nope", "section.x", "rock", "x.y", "rock.ucs[3]"])
_NUMBERS = (st.floats() | st.integers(-2**63, 2**63 - 1)
            | st.sampled_from([0, 1, 2, 3, 2**63 - 1, 10**9, 999, 1001]))
_RANGES = st.fixed_dictionaries({"from": _NUMBERS, "to": _NUMBERS, "num": _NUMBERS | _toml_values()})
_VARY = st.dictionaries(_KEYS, st.lists(_NUMBERS | _toml_values(), max_size=4) | _RANGES | _toml_values(),
                        min_size=1, max_size=3)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(vary=_VARY, sample=st.none() | st.fixed_dictionaries(
    {"method": st.sampled_from(["latin-hypercube", "random", "grid"]), "n": _NUMBERS, "seed": _NUMBERS}),
    name=st.none() | _toml_values())
def test_the_study_parser_takes_any_toml(vary, sample, name):
    """Any parsed TOML as a study file: a study whose designs have ids and files, or one InputError line;
    never another exception, and never a grid made before it is counted."""
    from roadheader.sweeps.study import MAX_DESIGNS, study_from_file_data

    data = {"machine": "transverse-72", "scenario": "cutting-cycle", "rock": "sandstone-60",
            "metrics": ["specific_energy"], "vary": vary}
    if sample is not None:
        data["sample"] = sample
    if name is not None:
        data["name"] = name
    try:
        study = study_from_file_data(data, "fuzz.study.toml")
    except InputError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("fuzz.study.toml")
        return
    assert 1 <= study.n_designs <= MAX_DESIGNS and study.name
    first = list(itertools.islice(study.iter_designs(), 3))
    assert all(len(study.design_id(p)) == 16 for p in first) and len(study.identity) == 32
    for p in first:
        try:
            study.files(p)
        except InputError as exc:
            assert "\n" not in str(exc)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(key=st.sampled_from(["ucs", "bts", "name", "face", "new"]), value=_toml_values(),
       varied=st.lists(_NUMBERS, min_size=1, max_size=3))
def test_any_base_file_value_gives_ids_or_the_studys_error(key, value, varied):
    """A base file holding any TOML value, a varied value of any number: ids for every design, or one line."""
    from roadheader.io.tomlfile import read_toml
    from roadheader.sweeps.study import Study

    bases = {kind: (read_toml(spec, kind)[0], f"preset {spec}", None) for kind, spec in
             (("machine", "transverse-72"), ("scenario", "cutting-cycle"), ("rock", "sandstone-60"))}
    bases["rock"][0][key] = value
    try:
        study = Study("fuzz", bases, ("specific_energy",), {"rock.ucs": varied})
    except InputError as exc:
        assert "\n" not in str(exc)
        return
    ids = [study.design_id(p) for p in study.designs()]
    assert len(set(ids)) == len(ids) == study.n_designs and len(study.identity) == 32


def test_a_study_of_100000_designs_starts_within_seconds(cluster, tmp_path):
    """316 x 317 rock strengths: the first designs are written within seconds, and the scheduler holds a window of
    tasks, not the study (the engine submits as designs finish)."""
    path = study_file(tmp_path, duration=0.5, lead="[1800.0]",
                      ucs="{from = 40.0, to = 80.0, num = 316}\nrock.bts = {from = 1.0, to = 4.0, num = 317}")

    class Enough(Exception):
        pass

    seen, held = [], []

    def stop(row):
        seen.append(time.perf_counter() - row["seconds"])        # when its computing began, at the latest
        held.append(cluster.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks)))
        if len(seen) >= 6:
            raise Enough

    start = time.perf_counter()
    study = rh.load_study(path)
    assert study.n_designs == 100_172
    with pytest.raises(Enough):
        rh.sweep(study, cluster, out=tmp_path / "out", progress=stop)
    # the engine's part: from the call to the first design's start (its computing, in a cold worker the
    # kernels' loading, is the design's own)
    print(f"first design started {seen[0] - start:.2f} s after the call; tasks on the scheduler {max(held)}")
    assert seen[0] - start < 10
    assert max(held) <= 64 + 4
    assert written(tmp_path / "out" / "designs") >= 6


def test_a_metric_that_cannot_be_computed_is_missing_not_zero(cluster, tmp_path, capsys):
    """A machine with mass properties but no cylinder bore: peak_p_Y is NaN with its reason, never 0; the
    forces are still there."""
    text = (resources.files("roadheader.io") / "presets" / "transverse-72.machine.toml").read_text()
    assert "cylinder_bore = 200.0\n" in text
    nobore = text.replace("cylinder_bore = 200.0\n", "").replace("cylinder_rod = 140.0\n", "")
    head, _, rest = nobore.partition("[hydraulics]")            # the hydraulics' cylinders need the bore
    (tmp_path / "nobore.machine.toml").write_text(head + "[bodies" + rest.partition("[bodies")[2])
    path = study_file(tmp_path, duration=1.0, lead="[1800.0]", ucs="[60.0]")
    path.write_text(path.read_text().replace('machine = "transverse-72"', 'machine = "nobore.machine.toml"')
                    .replace('"peak_F_Y"]', '"peak_F_Y", "peak_p_Y"]'))
    table = rh.sweep(path, cluster)
    row = table.iloc[0]
    assert row["status"] in RAN and row["peak_F_Y"] > 1e4
    assert np.isnan(row["peak_p_Y"]) and "missing peak_p_Y" in row["error"] and "cylinder_bore" in row["error"]
    from roadheader.runs.sweep import SweepReport, sweep_lines

    lines = sweep_lines(SweepReport(rh.load_study(path), table, 1, 0, 1.0, "here", None, []))
    assert "1 ok (1 with a metric missing: peak_p_Y)" in lines[1]
    # the printed table names its columns whole
    assert "peak_pick_force" in "\n".join(lines) and "specific_energy" in "\n".join(lines)


def test_ctrl_c_stops_a_local_sweep_quietly(tmp_path):
    """SIGINT to the whole process group, as a terminal's Ctrl-C sends it: the workers ignore it (the command
    stops them), and all that is printed after the progress is ``error: interrupted``, exit 130."""
    path = long_study(tmp_path)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "roadheader", "sweep", str(path), "--out", str(out),
                             "--workers", "2", "--no-figures"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    try:
        deadline = time.time() + 180
        while time.time() < deadline and written(out / "designs") < 1:
            time.sleep(0.05)
        assert proc.poll() is None, "the study finished before it could be interrupted"
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    lines = [line for line in err.splitlines() if line.strip() and not line.startswith("small:")]
    assert lines == ["error: interrupted"], err
    assert written(out / "designs") < LONG_STUDY_DESIGNS


def test_sweep_figure_axes_have_units_and_the_title_is_clear_of_the_panels():
    from roadheader.sweeps.metrics import METRICS
    from roadheader.viz.sweep import figure_pareto, figure_sweep

    n = 6
    table = pd.DataFrame({"id": [f"{i:016x}" for i in range(n)], "status": "ok",
                          "machine.cutting_head.lead": np.linspace(1200, 3600, n), "rock.ucs": [40.0, 60.0] * 3,
                          "peak_F_Y": np.linspace(7.1e5, 7.1e5 + 50, n), "peak_T3": np.linspace(2e4, 3e4, n),
                          "torque_fluctuation": np.linspace(1.0, 1.2, n), "specific_energy": np.linspace(4, 5, n)})
    metrics = ["peak_F_Y", "peak_T3", "torque_fluctuation", "specific_energy"]
    units = {m: METRICS[m].unit for m in metrics}
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = figure_sweep(table, ["machine.cutting_head.lead", "rock.ucs"], metrics, units=units)
    FigureCanvasAgg(fig).draw()
    axes = np.array(fig.axes).reshape(len(metrics), 2)
    assert [a.get_ylabel() for a in axes[:, 0]] == ["peak_F_Y (kN)", "peak_T3 (kN m)", "torque_fluctuation",
                                                    "specific_energy (MJ/m^3)"]
    for ax in axes.ravel():
        assert ax.yaxis.get_offset_text().get_text() == "" and ax.xaxis.get_offset_text().get_text() == ""
    ticks = [float(t.get_text().replace("\u2212", "-")) for t in axes[0, 0].get_yticklabels() if t.get_text()]
    assert 709 < min(ticks) and max(ticks) < 712                     # kN as they are, no offset or x1e6
    renderer = fig.canvas.get_renderer()
    title = fig._suptitle.get_window_extent(renderer)
    assert all(title.y0 >= ax.get_tightbbox(renderer).y1 - 0.5 for ax in axes[0])
    pareto = figure_pareto(table, "peak_F_Y", "torque_fluctuation", True, True, units=units)
    assert pareto.axes[0].get_xlabel().startswith("peak_F_Y (kN)")


# ------------------------------------------------------------ designs outside the model's validity: untrusted

def _summary(clearance=10.0, depths=(5.0, 8.0), volumes=(1.0, 1.0)):
    """What Trust reads of a LoadsSummary: the least clearance (deg) and the picks' mean depths (mm), volumes."""
    from types import SimpleNamespace

    n = len(depths)
    return SimpleNamespace(clearance_min=clearance, pick_cutting_fraction=np.full(n, 0.5),
                           pick_volume=np.array(volumes, float), pick_depth_mean=np.array(depths, float),
                           pick_names=tuple(f"p{i + 1}" for i in range(n)))


def test_trust_names_rubbing_backs_and_chips_outside_the_force_laws_depths():
    from roadheader.sweeps.metrics import Trust

    t = Trust()
    assert t.reasons(_summary()) == ()
    assert t.reasons(_summary(clearance=None)) == ()                  # nothing cut: no clearance to judge
    (why,) = t.reasons(_summary(clearance=-7.4))
    assert why.startswith("back clearance -7.4 deg < 0 deg") and "rub" in why
    (why,) = t.reasons(_summary(depths=(5.0, 31.0)))
    assert why.startswith("chips 31 mm deep on average at p2 > 20 mm")
    (why,) = t.reasons(_summary(depths=(1.0, 9.0), volumes=(10.0, 1.0)))   # volume-weighted: 1.7 mm
    assert why.startswith("chips 1.73 mm deep on average < 2 mm")
    assert Trust(clearance_min=-10.0).reasons(_summary(clearance=-7.4)) == ()
    with pytest.raises(InputError, match="trust.depth"):
        Trust(depth=(20.0, 2.0))


def test_a_design_whose_picks_rub_is_untrusted_with_its_reason(tmp_path):
    """Tilt 0.95 with 80 deg tips sets the picks' backs up to 7.4 deg below the groove floor: the design runs,
    its metrics are there, and its status says the model does not trust it (it said ok)."""
    from roadheader.sweeps.engine import run_design

    path = study_file(tmp_path, lead="[1800.0]", ucs="[60.0]", extra='"machine.cutting_head.tilt" = [0.5, 0.95]')
    study = rh.load_study(path)
    rows = {p["machine.cutting_head.tilt"]: run_design(i, study.design_id(p), p, study, None)
            for i, p in enumerate(study.designs())}
    assert rows[0.5]["status"] == "ok" and "untrusted" not in rows[0.5]["error"]
    bad = rows[0.95]
    assert bad["status"] == "untrusted" and bad["specific_energy"] > 0
    assert bad["error"].startswith("untrusted: back clearance -7.4 deg < 0 deg (the picks' backs rub")
    path.write_text(path.read_text() + "\n[trust]\nclearance_min = 25.0\n")
    strict = rh.load_study(path)
    assert strict.identity != study.identity                         # the statuses it decides are the study's
    assert run_design(0, "x", study.designs()[0], strict, None)["status"] == "untrusted"


def _untrusted_table():
    keys = ["machine.cutting_head.lead", "machine.cutting_head.tilt"]
    tilt = np.array([0.5, 0.65, 0.8, 0.95, 0.95, 0.8])
    return keys, pd.DataFrame({
        "design": range(6), "id": [f"{i:016x}" for i in range(6)], keys[0]: [1800.0] * 6, keys[1]: tilt,
        "rock.ucs": 60.0,
        "specific_energy": [20.0, 17.0, 14.7, 9.9, 10.5, 30.0], "torque_fluctuation": [0.8, 0.7, 0.75, 0.6, 0.9, 1.0],
        "torque_peak": 7e4, "peak_pick_force": 2e4, "peak_F_Y": 1.6e6,
        "status": ["ok", "ok", "ok", "untrusted", "untrusted", "failed"],
        "error": ["", "", "", "untrusted: back clearance -4.4 deg < 0 deg (the picks' backs rub)",
                  "untrusted: back clearance -7.4 deg < 0 deg (the picks' backs rub); warning: x", "boom"],
        "seconds": [1.0] * 6})


def test_the_best_designs_are_those_the_model_trusts_and_the_untrusted_are_listed_apart(tmp_path):
    from roadheader.runs.sweep import SweepReport, sweep_lines

    keys, table = _untrusted_table()
    study = rh.load_study(study_file(tmp_path, extra='"machine.cutting_head.tilt" = [0.5, 0.95]'))
    lines = sweep_lines(SweepReport(study, table, 6, 0, 1.0, "here", None, []))
    assert "3 ok, 2 untrusted (outside the model's validity), 0 invalid, 1 failed" in lines[1]
    text = "\n".join(lines)
    ranked = text.split("apart, not ranked")[0]
    assert "best 3 by specific_energy (lower is better), of the designs the model trusts" in ranked
    assert "0000000000000003" not in ranked and "0000000000000004" not in ranked
    assert ranked.index("0000000000000002") < ranked.index("0000000000000001") < ranked.index("0000000000000000")
    apart = text.split("apart, not ranked")[1]
    assert ": 2 untrusted design(s)" in apart and "why" in apart
    assert "back clearance -4.4 deg < 0 deg" in apart and "rub" not in apart   # the reason, short
    assert apart.index("0000000000000003") < apart.index("0000000000000004")
    from roadheader.runs.sweep import failure_warning

    assert failure_warning(table).startswith("1 of 6 designs did not run")   # untrusted ones ran


def test_the_figures_mark_the_untrusted_apart_and_their_parameter_axes_have_units():
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from roadheader.viz.sweep import figure_pareto, figure_sweep

    keys, table = _untrusted_table()
    units = {"specific_energy": "MJ/m^3", keys[0]: "mm", keys[1]: "rad"}
    fig = figure_sweep(table, keys, ["specific_energy", "torque_fluctuation"], units=units)
    FigureCanvasAgg(fig).draw()
    axes = np.array(fig.axes).reshape(2, 2)
    assert [a.get_xlabel() for a in axes[1]] == ["machine.cutting_head.lead (mm)", "machine.cutting_head.tilt (rad)"]
    drawn = [c.get_offsets() for c in axes[0, 1].collections]
    assert [len(d) for d in drawn] == [3, 2]                          # trusted, then the untrusted apart
    np.testing.assert_array_equal(np.asarray(drawn[1])[:, 1], [9.9, 10.5])
    assert any("untrusted" in t.get_text() for t in fig.legends[0].get_texts())
    pareto = figure_pareto(table, "specific_energy", "torque_fluctuation", True, True, units=units)
    ax = pareto.axes[0]
    front = next(line for line in ax.get_lines() if line.get_label() == "Pareto front")
    assert sorted(front.get_xdata()) == [14.7, 17.0]               # 9.9 (untrusted) beats both and is on no front
    assert any("untrusted" in t.get_text() for t in ax.get_legend().get_texts())


def test_a_parameters_unit_comes_from_its_files_schema():
    from roadheader.io.schemas import key_unit

    assert key_unit("machine", "cutting_head.lead") == "mm" and key_unit("machine", "cutting_head.tilt") == "rad"
    assert key_unit("rock", "ucs") == "MPa" and key_unit("machine", "geometry.r2[1]") == "mm"
    assert key_unit("scenario", "actuators.theta3.rate") == "rad/s"
    assert key_unit("scenario", "actuators.H.accel") == "mm/s^2" and key_unit("scenario", "duration") == "s"
    assert key_unit("rock", "normal_ratio") is None and key_unit("machine", "nope") is None
