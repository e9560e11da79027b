"""How long a ``loads`` run takes to write beside how long it takes to cut, in CSV and Parquet.

    python benchmarks/bench_loads_write.py [--reps N] [--short]

Workload: the cutting-cycle preset (transverse-72, 72 picks, 60 s at 500 Hz: 2.16 M rows of pick loads) in
the sandstone-60 rock, written by the loads job itself (``write_loads``, one thread) as CSV and as Parquet.
Figures, each the best of ``--reps`` runs: the seconds cutting (kinematics and cutting kernel, the line's "cut
in") and writing (``pick_loads``, ``head_loads.csv`` and their assembly, the line's "written in"), their ratio
(the target: writing at most twice the cutting in the default format, ``--format auto``: Parquet here), and the
write rate of ``pick_loads`` in MB/s and rows/s.

The kernels' cold compile, which a user's first ``loads`` also pays, is benchmarks/bench_compile.py's.

``--short`` (CI) cuts 6 s of the cycle, once: it proves the benchmark runs; its rates are not the ones to quote.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from bench_kernel import machine_info
from bench_loads import cycle_workload
from roadheader.io.tables import auto_format
from roadheader.runs.loads import write_loads

def write_run(machine, scenario, rock, fmt: str, reps: int) -> tuple[float, float, int]:
    """The best cut and write seconds of ``reps`` runs, and the size of pick_loads (bytes)."""
    cut = write = float("inf")
    size = 0
    for _ in range(reps):
        with tempfile.TemporaryDirectory(prefix="rh-bench-") as d:
            report = write_loads(Path(d), machine, scenario, rock, fmt, figures=False)
            cut = min(cut, report.computing)
            write = min(write, report.elapsed - report.computing)
            size = (Path(d) / f"pick_loads.{fmt}").stat().st_size
    return cut, write, size


def main() -> None:
    args, machine, rock, scenario = cycle_workload(__doc__)
    if args.short:
        scenario, args.reps = scenario.replace(duration=6.0), 1
    rows = scenario.n_states * machine.n_picks
    with tempfile.TemporaryDirectory(prefix="rh-bench-") as d:                # load the compiled kernels
        write_loads(Path(d), machine, scenario.replace(duration=0.1), rock, "csv", figures=False)
    print(f"machine: {machine_info()}")
    print(f"load average {os.getloadavg()[0]:.2f} (1 min) over {os.cpu_count()} cores")
    print(f"workload: loads of {scenario.name} on {machine.name} in {rock.name}, {scenario.n_states} states x "
          f"{machine.n_picks} picks = {rows} rows of pick loads, one thread, best of {args.reps}")
    default = auto_format("auto", rows)
    for fmt in ("csv", "parquet"):
        cut, write, size = write_run(machine, scenario, rock, fmt, args.reps)
        print(f"  {fmt:7}{' (default)' if fmt == default else '          '}: cut in {cut:.2f} s, written in "
              f"{write:.2f} s ({write / cut:.2f} x the cutting); pick_loads {size / 1e6:.0f} MB at "
              f"{size / 1e6 / write:.0f} MB/s, {rows / write / 1e6:.2f} M rows/s")

if __name__ == "__main__":
    main()
