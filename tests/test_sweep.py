"""Design studies on a real Dask cluster: a LocalCluster of 2 workers, ``dask scheduler`` and ``dask worker``
processes, a worker killed mid-study, a command interrupted (SIGINT) and killed (SIGKILL) and resumed, and
designs that are invalid or fail while they run."""

import os
import signal
import subprocess
import sys
import time
from importlib import resources

import numpy as np
import pandas as pd
import pytest

import roadheader as rh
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

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c, Client(c) as cl:
        yield cl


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
    """A design whose rock is invalid and one that fails while it runs (the boom cannot reach its lift): both
    rows carry their error, the others are computed."""
    path = study_file(tmp_path, ucs="[60.0, -5.0]", extra='"scenario.actuators.l_Y.value" = [1900.0, 9000.0]')
    table = rh.sweep(path, cluster, out=tmp_path / "out")
    assert len(table) == 8 and list(table["design"]) == list(range(8))
    assert table["id"].is_unique
    by = {(r["rock.ucs"], r["scenario.actuators.l_Y.value"], r["machine.cutting_head.lead"]): r
          for _, r in table.iterrows()}
    ok = by[(60.0, 1900.0, 1800.0)]
    assert ok["status"] == "ok" and ok["specific_energy"] > 0 and ok["peak_F_Y"] > 1e5
    assert by[(-5.0, 1900.0, 1800.0)]["status"] == "invalid" and "ucs" in by[(-5.0, 1900.0, 1800.0)]["error"]
    failed = by[(60.0, 9000.0, 1800.0)]
    assert failed["status"] == "failed" and "l_Y" in failed["error"] and np.isnan(failed["specific_energy"])
    assert set(table["worker"]) <= {str(w) for w in range(2)} | set(cluster.scheduler_info()["workers"])
    assert (table["seconds"] > 0).all()
    on_disk = pd.read_parquet(tmp_path / "out" / "sweep.parquet")
    pd.testing.assert_frame_equal(stable(on_disk), stable(table))


@pytest.mark.slow
def test_cli_counts_the_designs_that_did_not_run(capsys, tmp_path):
    path = study_file(tmp_path, ucs="[60.0, -5.0]")
    code, out, err = run(capsys, "sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "2")
    assert code == 0
    assert "2 of 4 designs did not run" in err and "invalid" in err
    assert "best 2 by specific_energy" in out and (tmp_path / "out" / "sweep.png").is_file()
    # the same study again resumes (nothing left to run); another study is refused unless --force
    code, out, _ = run(capsys, "sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "1")
    assert code == 0 and "4 already done, 0 run now" in out
    path.write_text(path.read_text().replace("rock.ucs = [60.0, -5.0]", "rock.ucs = [50.0]"))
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
    procs = [subprocess.Popen(dask + ["--port", "0", "--no-dashboard", "--scheduler-file", str(sched)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(200):
            if sched.is_file():
                break
            time.sleep(0.05)
        for _ in range(2):
            procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file",
                                           str(sched), "--nthreads", "1", "--no-dashboard"],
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
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c, Client(c) as cl:
        pids = cl.run(os.getpid)

        def kill_one(row):
            if not killed:                        # the other designs are queued or running on both workers
                victim = sorted(pids.values())[0]
                os.kill(victim, signal.SIGKILL)
                killed.append(victim)
        table = rh.sweep(path, cl, out=tmp_path / "out", progress=kill_one)
    assert killed
    assert len(table) == 8 and table["id"].is_unique and (table["status"] == "ok").all()
    pd.testing.assert_frame_equal(stable(table), stable(reference))


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL])
def test_an_interrupted_study_resumes_to_the_same_table(tmp_path, sig):
    path = study_file(tmp_path, duration=8.0, lead="[1200.0, 1800.0, 2400.0, 3600.0]", ucs="[40.0, 60.0]")
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "roadheader", "sweep", str(path), "--out", str(out), "--workers", "2",
            "--no-figures"]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    designs = out / "designs"
    deadline = time.time() + 120
    while time.time() < deadline and not (designs.is_dir() and len(list(designs.glob("*.parquet"))) >= 2):
        time.sleep(0.05)
    assert proc.poll() is None, "the study finished before it could be interrupted"
    if sig == signal.SIGKILL:
        os.killpg(proc.pid, sig)                  # the command and its cluster, as a kill -9 of the job does
    else:
        proc.send_signal(sig)
    proc.communicate(timeout=120)
    assert proc.returncode == (130 if sig == signal.SIGINT else -9)
    partial = len(list(designs.glob("*.parquet")))
    assert 2 <= partial < 8
    again = subprocess.run(argv, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert f"{partial} already done, {8 - partial} run now" in again.stdout
    resumed = pd.read_parquet(out / "sweep.parquet")
    whole = rh.sweep(path, workers=1)
    pd.testing.assert_frame_equal(stable(resumed), stable(whole))
