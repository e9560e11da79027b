"""Peak memory and time of a long streamed run written to disk by the CLI.

    python benchmarks/bench_stream.py [--minutes 10] [--rate 1000] [--format parquet|csv|both] [--keep DIR] [--short]

Runs ``roadheader simulate`` in a child process on the transverse-72 preset
re-laced to 64 picks (2 heads x 4 lines x 8 picks), for the given duration at
the given sampling rate (Hz), without figures, and prints its wall time, rows
written per second, peak resident memory (from the kernel's accounting of the
child) and output size; ``--format both`` runs CSV and Parquet one after the
other, so their write speeds compare in one run.  The output is deleted
afterwards unless --keep is given.  ``--short``: 6 s at 1 kHz (CI).
"""

import argparse
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from importlib import resources
from pathlib import Path

from bench_kernel import machine_info


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--rate", type=float, default=1000.0, help="samples per second")
    ap.add_argument("--format", default="parquet", choices=["csv", "parquet", "both"])
    ap.add_argument("--keep", type=Path, default=None, help="keep the output in this directory")
    ap.add_argument("--short", action="store_true", help="a quick run (CI)")
    args = ap.parse_args()
    if args.short:
        args.minutes = 0.1
    work = Path(tempfile.mkdtemp(prefix="rh-bench-"))
    machine = work / "m64.toml"
    text = (resources.files("roadheader.io") / "presets" / "transverse-72.machine.toml").read_text()
    machine.write_text(text.replace("starts = 3", "starts = 4").replace("picks_per_line = 12", "picks_per_line = 8")
                       .replace('name = "transverse-72"', 'name = "transverse-64"'))
    duration = args.minutes * 60
    scenario = work / "long.toml"
    def trapezoid(actuator: str, start: float, end: float) -> str:
        return (f'[actuators.{actuator}]\nprofile = "trapezoid"\nstart = {start}\nend = {end}\n'
                f"t_accel = {duration / 4}\nt_cruise = {duration / 2}\nt_decel = {duration / 4}\n")

    scenario.write_text(f'name = "long"\nduration = {duration}\ndt = {1 / args.rate}\n'
                        + trapezoid("H", 0.0, 1125.0) + trapezoid("l_Y", 2096.0, 2246.0)
                        + '[actuators.l_S]\nprofile = "hold"\nvalue = 1538.0\n'
                        + '[actuators.theta3]\nprofile = "constant-rate"\nrate = 2.1\n')
    states = int(duration * args.rate) + 1
    print(f"machine: {machine_info()}")
    print(f"run: {args.minutes:g} min at {args.rate:g} Hz = {states} states x 64 picks = {states * 64} rows, "
          "no figures")
    for fmt in (["csv", "parquet"] if args.format == "both" else [args.format]):
        out = (args.keep or work) / f"out-{fmt}"
        cmd = [sys.executable, "-m", "roadheader", "simulate", "-m", str(machine), "-s", str(scenario),
               "--out", str(out), "--format", fmt, "--no-figures"]
        start = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - start
        if proc.returncode != 0:
            sys.exit(proc.stderr)
        peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024  # the largest child so far
        size = sum(p.stat().st_size for p in Path(out).iterdir())
        print(f"  {fmt:7}: wall time {wall:.1f} s ({states * 64 / wall / 1e6:.2f} M rows/s), peak memory "
              f"{peak_mb:.0f} MB, output {size / 1e9:.2f} GB")
        print("           " + proc.stdout.splitlines()[1].strip())
    if args.keep is None:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
