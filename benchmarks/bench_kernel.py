"""Throughput of the forward kinematics: compiled kernel vs the NumPy reference, 1 and 2 threads,
and the latency of one state through the Python API.

    python benchmarks/bench_kernel.py [--states N] [--picks P] [--chunk C]

Prints pick-states per second for position + velocity + acceleration of
N states x P picks (default 10^6 x 64), evaluated in chunks of C states into
reused output buffers (a 10^6 x 64 x 9 float64 result would be 4.6 GB), and the
median time of ``rh.forward`` on one state with P picks.
"""

import argparse
import os
import platform
import time

import numpy as np

import roadheader as rh
from roadheader.picks import PickMotion


def machine_with(picks: int):
    m = rh.load_machine("paper-2016")
    rng = np.random.default_rng(0)
    phi = rng.uniform(0, 2 * np.pi, picks)
    r1 = np.stack([600 * np.cos(phi), 600 * np.sin(phi), rng.uniform(100, 700, picks)], axis=-1)
    import dataclasses
    return dataclasses.replace(m, r1=r1, pick_names=tuple(f"p{j}" for j in range(picks)), pick_axes=None)


def states(n: int):
    t = np.linspace(0, 40, n)
    return {"H": 30 * t, "H_dot": np.full(n, 30.0), "l_Y": 2096 + 3 * t, "l_Y_dot": np.full(n, 3.0),
            "l_S": 1538 + 5 * t, "l_S_dot": np.full(n, 5.0), "theta3": 2.1 * t, "omega3": np.full(n, 2.1)}


def throughput(m, cols, chunk, **kw) -> float:
    n = len(cols["l_Y"])
    p = m.n_picks
    out = PickMotion(np.empty((chunk, p, 3)), np.empty((chunk, p, 3)), np.empty((chunk, p, 3)))
    start = time.perf_counter()
    for lo in range(0, n, chunk):
        part = {k: v[lo:lo + chunk] for k, v in cols.items()}
        size = len(part["l_Y"])
        buf = out if size == chunk else None
        rh.forward(m, part, out=buf, **kw)
    return n * p / (time.perf_counter() - start)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=1_000_000)
    ap.add_argument("--picks", type=int, default=64)
    ap.add_argument("--chunk", type=int, default=2048, help="states per call (outputs stay in cache)")
    ap.add_argument("--reference-states", type=int, default=100_000, help="states for the (slow) NumPy reference")
    args = ap.parse_args()
    m = machine_with(args.picks)
    cols = states(args.states)
    rh.forward(m, {k: v[:10] for k, v in cols.items()}, threads=2)  # compile / load the cached kernels
    rh.forward(m, {k: v[:args.chunk] for k, v in cols.items()}, threads=2)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, NumPy {np.__version__}")
    print(f"workload: {args.states} states x {args.picks} picks, position + velocity + acceleration, "
          f"chunks of {args.chunk} states")
    one = throughput(m, cols, args.chunk, threads=1)
    two = throughput(m, cols, args.chunk, threads=2)
    ref_cols = {k: v[:args.reference_states] for k, v in cols.items()}
    ref = throughput(m, ref_cols, args.chunk, backend="numpy")
    print(f"  compiled, 1 thread : {one / 1e6:8.1f} M pick-states/s")
    print(f"  compiled, 2 threads: {two / 1e6:8.1f} M pick-states/s  (speed-up {two / one:.2f}x)")
    print(f"  NumPy reference    : {ref / 1e6:8.1f} M pick-states/s  (compiled is {one / ref:.0f}x faster; "
          f"{args.reference_states} states)")
    single = {k: v[:1] for k, v in cols.items()}
    times = []
    for _ in range(7):
        k = 2000
        start = time.perf_counter()
        for _ in range(k):
            rh.forward(m, single)
        times.append((time.perf_counter() - start) / k)
    ref_times = []
    for _ in range(3):
        k = 200
        start = time.perf_counter()
        for _ in range(k):
            rh.forward(m, single, backend="numpy")
        ref_times.append((time.perf_counter() - start) / k)
    print(f"  one state, {args.picks} picks, rh.forward: {np.median(times) * 1e6:6.1f} us "
          f"(NumPy reference {np.median(ref_times) * 1e6:6.1f} us)")


if __name__ == "__main__":
    main()
