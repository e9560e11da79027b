"""A run's outputs appear whole or not at all: a full disk, a signal mid-run and a killed run leave nothing
behind, the next run removes what a killed one left, and a rerun removes what the last run wrote and this one
did not (the user's own files stay)."""

import os
import signal
import subprocess
import sys
import time

import pytest

from test_cli import listing, run

#: How long a run may take to start writing on a loaded machine (it starts in ~2 s on an idle one).
START_TIMEOUT = 300.0


def writing(directory) -> bool:
    """Whether some file under ``directory`` has bytes in it: the run is past its start-up, writing rows."""
    for path in directory.rglob("*"):
        try:
            if path.is_file() and path.stat().st_size > 0:
                return True
        except FileNotFoundError:  # renamed or removed while we looked
            continue
    return False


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


@pytest.mark.slow
@pytest.mark.parametrize("sig, status, line, twice", [(signal.SIGTERM, 143, "error: terminated", False),
                                                      (signal.SIGINT, 130, "error: interrupted", False),
                                                      (signal.SIGINT, 130, "error: interrupted", True),
                                                      (signal.SIGTERM, 143, "error: terminated", True)])
def test_a_signal_mid_run_exits_with_its_status_and_leaves_nothing(tmp_path, sig, status, line, twice):
    """The contract of roadheader.cli: once main runs, the first SIGINT/SIGTERM is the exit status 130/143 after
    one error line, and a second one (a double Ctrl-C) does not cut the cleanup short or kill the process by
    the signal.  The signal is sent once the run writes rows (a 40 s run at dt = 0.001 s), however long the
    start-up takes on a loaded machine; the run leaves nothing."""
    out = tmp_path / "o"
    proc = subprocess.Popen([sys.executable, "-m", "roadheader", "simulate", "-m", "transverse-72", "--dt", "0.001",
                             "--no-figures", "--out", str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    try:
        deadline = time.monotonic() + START_TIMEOUT
        while not writing(tmp_path) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert proc.poll() is None, f"the run ended (status {proc.returncode}) before the signal could be sent"
        assert writing(tmp_path), f"the run wrote nothing in {START_TIMEOUT:.0f} s"
        proc.send_signal(sig)
        if twice:
            time.sleep(0.01)
            proc.send_signal(sig)
        _, err = proc.communicate(timeout=START_TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == status and err.strip().splitlines()[-1] == line, err
    assert "Traceback" not in err and list(tmp_path.iterdir()) == []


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


def test_a_rerun_removes_what_the_last_run_wrote_and_this_one_did_not(capsys, tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "mine.txt").write_text("the user's own file")
    run(capsys, "simulate", "--out", str(out))
    assert "fig4_boom_cylinder.png" in listing(out)
    run(capsys, "simulate", "--out", str(out), "--no-figures", "--format", "parquet")
    assert listing(out) == ["mine.txt", "pick_extremes.csv", "results.parquet"]
