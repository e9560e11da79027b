"""Every benchmark runs in its short mode (as CI does), prints the machine it ran on and its figures: a
benchmark cannot silently break.  The figures themselves are not asserted (speed is measured, not tested)."""


import shutil
import subprocess
import sys
from pathlib import Path
import pytest


BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


SCRIPTS = sorted(p.name for p in BENCHMARKS.glob("*.py"))


def test_every_benchmark_is_here():
    assert {"bench_kernel.py", "bench_loads.py", "bench_dynamics.py", "bench_sweep.py", "bench_stream.py",
            "bench_view.py", "bench_plan.py", "bench_startup.py", "bench_cuttest.py", "bench_guide.py",
            "bench_guide_opcua.py", "bench_asbuilt.py", "bench_loads_write.py", "fd_errors.py", "bench_cut.py", "bench_compile.py"} <= set(SCRIPTS)


@pytest.mark.slow
@pytest.mark.parametrize("script", SCRIPTS)
def test_benchmark_runs_in_short_mode(script):
    if script == "bench_view.py" and shutil.which("chromium") is None and not Path("/usr/bin/chromium").exists():
        pytest.skip("bench_view needs Chromium (apt-get install chromium)")
    done = subprocess.run([sys.executable, script, "--short"], cwd=BENCHMARKS, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    if script != "fd_errors.py":
        assert done.stdout.startswith("machine: "), done.stdout[:200]
    assert len(done.stdout.splitlines()) >= 3
