"""The cold compile of the cutting kernel beside the kinematics kernel's, and both loaded from the cache.

    python benchmarks/bench_compile.py [--reps N] [--detail] [--calls] [--against TREE] [--short]

Each repetition runs a fresh interpreter with an empty numba cache (``NUMBA_CACHE_DIR`` a new temporary
directory: a first run on a fresh install) that makes a loads run of 0.01 s of the cutting cycle (transverse-72,
``LoadsRun`` as ``roadheader loads`` makes it) in a relief-model rock (sandstone-60), its kinematics kernel's
first call (the rock grid is sized by a kinematics pass) timed apart from its cutting kernel's, and then the
same in a classic rock (Evans): what a user's first ``loads`` compiles.  Then a second
interpreter on the same cache makes the same calls (a second run: the kernels loaded from disk).  Figures:
CPU seconds (user + system of that process: a loaded machine changes them less than the wall clock) and wall
seconds, the median over the repetitions, with the load average.  ``--detail`` adds the CPU seconds of each
compiled function by itself (numba's compile events, nested compiles subtracted) and the functions compiled
more than once (each type signature is a compile of its own).  ``--calls`` counts the Python calls numba makes
in each compile (one more cold run, under cProfile): a figure that does not depend on the load, to compare
trees with on a busy machine.  ``--against TREE`` runs the same interpreters on
another checkout's ``src`` too (e.g. ``/work/main``), alternating with this one's, so that both see the same load.

Target (issue 28): the cutting kernel's cold compile at most 15 s on the 2-core VM.  ``--short`` is the quick
run CI makes so that the benchmark cannot silently break: one repetition, no warm run.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import roadheader
from bench_kernel import machine_info

#: What the child process runs: a tiny loads run (LoadsRun, the types ``roadheader loads`` passes), its kinematics
#: and its cutting timed apart, then the same in a classic rock; with DETAIL the compile events, with CALLS each
#: step under cProfile (its count of Python calls).
PROBE = r"""
import json, os, sys, time
from collections import defaultdict

def clocks():
    return time.process_time(), time.perf_counter()

import roadheader as rh
from roadheader.cutting.loads import LoadsRun
from roadheader.cutting.rock import Rock

events = defaultdict(lambda: [0.0, 0])      # dispatcher -> [CPU s by itself, compiles]
if os.environ.get("DETAIL"):
    from numba.core import event

    class Listener(event.Listener):
        stack = []

        def on_start(self, ev):
            self.stack.append([ev.data["dispatcher"], time.process_time(), 0.0])

        def on_end(self, ev):
            f, start, nested = self.stack.pop()
            took = time.process_time() - start
            if self.stack:
                self.stack[-1][2] += took
            e = events[f"{f.py_func.__module__}.{f.py_func.__qualname__}"]
            e[0] += took - nested
            e[1] += 1

    event.register("numba:compile", Listener())

def since(t):
    c, w = clocks()
    return [c - t[0], w - t[1]]

calls = {}
if os.environ.get("CALLS"):
    import cProfile, pstats

    def counted(name, f, *args):
        profile = cProfile.Profile()
        result = profile.runcall(f, *args)
        calls[name] = pstats.Stats(profile).total_calls
        return result
else:
    def counted(name, f, *args):
        return f(*args)

out = {}
machine = rh.load_machine("transverse-72")
scenario = rh.load_scenario("cutting-cycle").replace(duration=0.01)
sandstone = rh.load_rock("sandstone-60")
evans = Rock("evans", ucs=sandstone.ucs, bts=sandstone.bts, face_x=sandstone.face_x)
t = clocks()
# the rock grid is sized by a kinematics pass: the kinematics kernel's first call
run = counted("kinematics", LoadsRun, machine, scenario, sandstone)
out["kinematics"] = since(t)
for name, rock in (("cutting", sandstone), ("cutting, classic", evans)):
    if rock is not sandstone:
        run = LoadsRun(machine, scenario, rock)
    t = clocks()
    counted(name, list, run)       # the cutting kernel's first call (the kinematics now loaded)
    out[name] = since(t)
out["events"] = dict(events)
out["calls"] = calls
print(json.dumps(out))
"""

STEPS = ("kinematics", "cutting", "cutting, classic")


def probe(cache: str, detail: bool, src: str | None = None, calls: bool = False) -> dict:
    """One fresh interpreter's :data:`PROBE` with numba's cache at ``cache`` (``src``: another tree's package)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": cache, **({"DETAIL": "1"} if detail else {}),
           **({"CALLS": "1"} if calls else {}), **({"PYTHONPATH": src} if src else {})}
    done = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.splitlines()[-1])


def median(runs: list[dict], step: str) -> tuple[float, float]:
    return statistics.median(r[step][0] for r in runs), statistics.median(r[step][1] for r in runs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--detail", action="store_true", help="CPU seconds per compiled function")
    ap.add_argument("--calls", action="store_true", help="also count the Python calls of each compile")
    ap.add_argument("--against", metavar="TREE", help="another checkout, run alternately (its TREE/src)")
    ap.add_argument("--short", action="store_true", help="a quick run (CI): one cold run, no warm one")
    args = ap.parse_args()
    reps = 1 if args.short else args.reps
    print(f"machine: {machine_info()}")
    load = os.getloadavg()[0]
    # the roadheader this script imports (the children get its directory first on their path), and the other one
    here = str(Path(roadheader.__file__).resolve().parents[1])
    trees = {here: here, **({args.against: str(Path(args.against, "src"))} if args.against else {})}
    cold, warm, calls = ({t: [] for t in trees} for _ in range(3))
    for _ in range(reps):
        for tree, src in trees.items():
            with tempfile.TemporaryDirectory(prefix="rh-numba-") as cache:
                cold[tree].append(probe(cache, args.detail, src))
                if not args.short:
                    warm[tree].append(probe(cache, False, src))
    if args.calls:
        for tree, src in trees.items():
            with tempfile.TemporaryDirectory(prefix="rh-numba-") as cache:
                calls[tree] = probe(cache, False, src, calls=True)["calls"]
    print(f"load average {load:.2f} -> {os.getloadavg()[0]:.2f} (1 min) over {os.cpu_count()} cores; "
          f"median of {reps} fresh interpreters, seconds CPU (wall)" + (", trees alternated" if args.against else ""))
    for tree in trees:
        print(f" {tree}:")
        for step in STEPS:
            c, w = median(cold[tree], step)
            line = f"  {step:17s}: cold cache {c:6.2f} ({w:6.2f})"
            if warm[tree]:
                c, w = median(warm[tree], step)
                line += f", loaded from the cache {c:5.2f} ({w:5.2f})"
            if calls[tree]:
                line += f"; {calls[tree][step] / 1e6:5.2f} M Python calls" if step in calls[tree] else ""
            print(line)
        c_cut, c_kin = median(cold[tree], "cutting")[0], median(cold[tree], "kinematics")[0]
        print(f"  the cutting kernel's cold compile: {c_cut:.1f} CPU s (target 15), {c_cut / c_kin:.2f}x the "
              "kinematics kernel's")
    if args.detail:
        events = cold[here][0]["events"]
        print("  by function (first cold run), CPU s by itself, nested compiles subtracted:")
        for name, (cpu, count) in sorted(events.items(), key=lambda kv: -kv[1][0]):
            if cpu >= 0.1 or count > 1:
                print(f"    {name:60s} {cpu:6.2f}" + (f"  ({count} compiles)" if count > 1 else ""))


if __name__ == "__main__":
    main()
