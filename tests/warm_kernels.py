"""Compile the numba kernels once, before the xdist workers run any test (tests/conftest.py starts it).

From a fresh clone every kernel compiles on its first call (about 145 CPU s in all on the 2-core VM, the hydraulic
integrator 80 of them) and numba writes the machine code to its cache only when done: each worker, and each
subprocess a test starts meanwhile (a command, a Dask worker, a twin), compiled the same kernels side by side.
Run here, two processes compile disjoint sets at once and every later process loads them from the cache.

    python3 tests/warm_kernels.py PART      # PART: "hydraulic" or "others"

The calls are tiny runs through the command line's own jobs, so the kernels get the signatures the tests use; a
kernel missed here only compiles where it is first called, as before.
"""

from __future__ import annotations

import sys
import tempfile
from importlib import resources
from pathlib import Path

from roadheader.cli import main


def _run(*argv: str) -> None:
    try:
        main(list(argv))
    except SystemExit as exc:
        if exc.code:
            raise RuntimeError(f"warm-up command failed ({exc.code}): roadheader {' '.join(argv)}") from None


def warm(part: str, out: Path) -> None:
    text = (resources.files("roadheader.io") / "presets" / "cutting-cycle.scenario.toml").read_text()
    # 1 s of the cycle: 500 states x 72 picks, enough for the kinematics' parallel driver (PARALLEL_MIN)
    scenario = out / "warm.scenario.toml"
    scenario.write_text(text.replace("duration = 60.0", "duration = 1.0"))
    base = ("-m", "transverse-72")
    drive = ("drive", *base, "--commands", "sump-and-shear", "--duration", "0.2", "--start",
             "H=0,l_Y=1900,l_S=1400", "--no-figures")
    if part == "hydraulic":            # the integrator alone, then with the rock (the cutting kernel from "others")
        _run(*drive, "-o", str(out / "drive0"))
        _run(*drive, "-r", "sandstone-60", "-o", str(out / "drive"))
    elif part == "others":             # kinematics (serial and parallel), cutting, inverse dynamics
        _run("simulate", *base, "-s", str(scenario), "--no-figures", "-o", str(out / "sim"))
        _run("dynamics", *base, "-s", str(scenario), "-r", "sandstone-60", "--no-figures", "-o",
             str(out / "dyn.csv"))
    else:
        raise SystemExit(f"usage: python3 {Path(__file__).name} hydraulic|others")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit(f"usage: python3 {Path(__file__).name} hydraulic|others")
    with tempfile.TemporaryDirectory(prefix="rh-warm-") as d:
        warm(sys.argv[1], Path(d))
