"""Start-up time of the command line: how long a command takes before it does its work, and what it loads.

    python benchmarks/bench_startup.py [--repeat N] [--short]

Each command runs N times in a fresh interpreter (``python -m roadheader ...``): the wall clock (median and
best) and the CPU time (user + system, which a loaded machine changes less); beside it the bare interpreter
(``python -c pass``: Python and the site packages' start-up, which no code of roadheader can shorten).
Targets (issue 19): ``--help`` <= 0.3 s, ``machine show`` <= 1 s.  The heavy packages each command loads are
listed from ``python -X importtime``: ``--help`` should load none, ``machine show`` only NumPy and pydantic.
``--short`` is the quick run CI makes (3 repetitions).
"""

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_kernel import machine_info  # noqa: E402

#: The packages whose import is start-up cost worth knowing.
HEAVY = ("numpy", "pydantic", "pyarrow", "scipy", "shapely", "numba", "matplotlib", "dask", "distributed", "plotly",
         "toppra")


def commands(scratch: Path) -> dict[str, list[str]]:
    module = [sys.executable, "-m", "roadheader"]
    return {
        "python -c pass": [sys.executable, "-c", "pass"],
        "roadheader --help": module + ["--help"],
        "roadheader --version": module + ["--version"],
        "roadheader plan --help": module + ["plan", "--help"],
        "roadheader machine show": module + ["machine", "show"],
        "roadheader fk (1 state, bad machine: up to the first error)": module + [
            "fk", "-m", str(scratch / "none.toml"), "--states", str(scratch / "none.csv"), "--out",
            str(scratch / "o.csv")],
    }


def timed(argv: list[str], repeat: int) -> tuple[list[float], list[float]]:
    """Wall-clock and CPU (user + system) seconds of each run: on a loaded machine the CPU time is the figure
    that does not depend on what else runs."""
    walls, cpus = [], []
    for _ in range(repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        subprocess.run(argv, capture_output=True, check=False)
        walls.append(time.perf_counter() - start)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return walls, cpus


def heavy_imports(argv: list[str]) -> list[str]:
    """The packages of :data:`HEAVY` that the command imports (top-level names from ``-X importtime``)."""
    done = subprocess.run([argv[0], "-X", "importtime", *argv[1:]], capture_output=True, text=True, check=False)
    loaded = {line.split("|")[-1].strip().split(".")[0] for line in done.stderr.splitlines() if "|" in line}
    return [name for name in HEAVY if name in loaded]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=11)
    ap.add_argument("--short", action="store_true", help="a quick run (CI): 3 repetitions")
    args = ap.parse_args()
    repeat = 3 if args.short else args.repeat
    print(f"machine: {machine_info()}")
    print(f"load average {os.getloadavg()[0]:.2f} (1 min) over {os.cpu_count()} cores; {repeat} runs each, "
          "seconds: wall clock median (best), CPU median")
    with tempfile.TemporaryDirectory(prefix="rh-startup-") as scratch:
        for name, argv in commands(Path(scratch)).items():
            t, cpu = timed(argv, repeat)
            loads = heavy_imports(argv) if argv[1] == "-m" else []
            print(f"  {name}: {statistics.median(t):.3f} ({min(t):.3f}), CPU {statistics.median(cpu):.3f}"
                  + (f"; loads {', '.join(loads)}" if loads else ("; loads none of the heavy packages"
                                                                   if argv[1] == "-m" else "")))


if __name__ == "__main__":
    main()
