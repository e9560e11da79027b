"""Throughput of the forward kinematics: the compiled kernel against a hand-written C version of the same
arithmetic (gcc -O3 -march=native) and the NumPy reference, 1 and 2 threads, and the latency of one state.

    python benchmarks/bench_kernel.py [--states N] [--picks P] [--chunk C] [--short]

Both the kernel and the C code evaluate N states x P picks (default 100 000 x 64): the loop, the six links and
position + velocity + acceleration of every pick, in chunks of C states written into reused buffers (the
outputs stay in cache).  Each figure is the best of several repetitions.  ``--short`` is the quick run CI makes
so that the benchmark cannot silently break.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import platform
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import roadheader as rh
from roadheader.kinematics import kernel
from roadheader.kinematics.forward import STATE_ORDER
from roadheader.kinematics.layout import BODIES, LINK, LOOP
from roadheader.kinematics.model import model_of

HERE = Path(__file__).resolve().parent


def machine_info() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numba

    return (f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, NumPy {np.__version__}, "
            f"numba {numba.__version__}")


def machine_with(picks: int):
    m = rh.load_machine("paper-2016")
    rng = np.random.default_rng(0)
    phi = rng.uniform(0, 2 * np.pi, picks)
    r1 = np.stack([600 * np.cos(phi), 600 * np.sin(phi), rng.uniform(100, 700, picks)], axis=-1)
    return m.replace(picks=rh.Picks.explicit(tuple(f"p{j}" for j in range(picks)), r1))


def state_values(machine, n: int) -> np.ndarray:
    t = np.linspace(0, 40, n)
    cols = {"H": 30 * t, "H_dot": np.full(n, 30.0), "H_ddot": np.full(n, 0.5), "l_Y": 2096 + 3 * t,
            "l_Y_dot": np.full(n, 3.0), "l_Y_ddot": np.full(n, 0.1), "l_S": 1538 + 5 * t, "l_S_dot": np.full(n, 5.0),
            "theta3": 2.1 * t, "omega3": np.full(n, 2.1), "alpha3": np.full(n, 0.01)}
    return np.ascontiguousarray(rh.make_states(machine, cols).values)


def build_c() -> ctypes.CDLL | None:
    """Compile benchmarks/c/forward.c into a shared library (None when no C compiler is found)."""
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        return None
    out = Path(tempfile.mkdtemp(prefix="rh-bench-")) / "forward.so"
    subprocess.run([cc, "-O3", "-march=native", "-shared", "-fPIC", "-o", str(out), str(HERE / "c" / "forward.c"),
                    "-lm"], check=True)
    lib = ctypes.CDLL(str(out))
    p = ctypes.POINTER(ctypes.c_double)
    lib.forward.argtypes = [p, p, ctypes.c_int64, p, ctypes.c_int64, p, p, p, p, p, ctypes.POINTER(ctypes.c_int8)]
    lib.forward.restype = ctypes.c_int64
    return lib


class Buffers:
    """Reused output buffers for chunks of ``chunk`` states."""

    def __init__(self, chunk: int, picks: int):
        self.links = np.empty((chunk, BODIES.size, LINK.size))
        self.pos, self.vel, self.acc = (np.empty((chunk, picks, 3)) for _ in range(3))
        self.loop = np.empty((LOOP.size, chunk))
        self.flags = np.empty(chunk, dtype=np.int8)


def chunks(values: np.ndarray, chunk: int) -> list[np.ndarray]:
    return [np.ascontiguousarray(values[:, lo:lo + chunk]) for lo in range(0, values.shape[1], chunk)]


def run_numba(model, parts, buf, threads: int) -> None:
    for s in parts:
        kernel.run(model.geo, s, model.r1, None, threads, buf.links, buf.pos, buf.vel, buf.acc, buf.loop, buf.flags)


def run_c(lib, model, parts, buf) -> None:
    ptr = lambda a: a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))  # noqa: E731
    geo, r1 = ptr(model.geo), ptr(model.r1)
    flags = buf.flags.ctypes.data_as(ctypes.POINTER(ctypes.c_int8))
    args = [ptr(buf.links), ptr(buf.pos), ptr(buf.vel), ptr(buf.acc), ptr(buf.loop), flags]
    for s in parts:
        lib.forward(geo, ptr(s), s.shape[1], r1, model.r1.shape[0], *args)


def best(f, reps: int) -> float:
    times = []
    for _ in range(reps):
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return min(times)


def latency(f, calls: int, reps: int) -> float:
    return best(lambda: [f() for _ in range(calls)], reps) / calls


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=100_000)
    ap.add_argument("--picks", type=int, default=64)
    ap.add_argument("--chunk", type=int, default=2048, help="states per call (outputs stay in cache)")
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--short", action="store_true", help="a quick run (CI)")
    args = ap.parse_args()
    if args.short:
        args.states, args.reps = 8192, 2
    m = machine_with(args.picks)
    model = model_of(m)
    values = state_values(m, args.states)
    parts = chunks(values, args.chunk)
    buf = Buffers(args.chunk, args.picks)
    run_numba(model, parts[:1], buf, 1)  # compile / load the cached kernels
    run_numba(model, parts[:1], buf, 2)
    n_ps = args.states * args.picks
    print(f"machine: {machine_info()}")
    print(f"workload: {args.states} states x {args.picks} picks: loop, 6 links, pick position + velocity + "
          f"acceleration, chunks of {args.chunk} states into reused buffers, best of {args.reps}")
    one = n_ps / best(lambda: run_numba(model, parts, buf, 1), args.reps)
    two = n_ps / best(lambda: run_numba(model, parts, buf, 2), args.reps)
    print(f"  compiled (numba), 1 thread : {one / 1e6:8.1f} M pick-states/s")
    print(f"  compiled (numba), 2 threads: {two / 1e6:8.1f} M pick-states/s  (speed-up {two / one:.2f}x)")
    lib = build_c()
    if lib is None:
        print("  C (gcc -O3 -march=native)  : no C compiler found")
    else:
        run_numba(model, parts[-1:], buf, 1)
        numba_last = [a.copy() for a in (buf.pos, buf.vel, buf.acc, buf.links)]
        run_c(lib, model, parts[-1:], buf)
        worst = max(float(np.max(np.abs(a - b)) / np.max(np.abs(b))) for a, b in
                    zip((buf.pos, buf.vel, buf.acc, buf.links), numba_last))
        c_rate = n_ps / best(lambda: run_c(lib, model, parts, buf), args.reps)
        print(f"  C (gcc -O3 -march=native)  : {c_rate / 1e6:8.1f} M pick-states/s  (numba / C = {one / c_rate:.2f}; "
              f"largest relative difference {worst:.1e})")
    ref_states = min(args.states, 20_000)
    ref_cols = dict(zip(STATE_ORDER, values[:, :ref_states]))
    ref = ref_states * args.picks / best(lambda: rh.forward(m, ref_cols, backend="numpy"), max(2, args.reps // 3))
    print(f"  NumPy reference (chain)    : {ref / 1e6:8.1f} M pick-states/s  (compiled is {one / ref:.0f}x faster; "
          f"{ref_states} states)")
    data = model.create_data(1)
    data.states[:, 0] = values[:, 5]
    fast = latency(lambda: rh.forward_kinematics(model, data), 2000, args.reps)
    single = {k: v[:1] for k, v in ref_cols.items()}
    general = latency(lambda: rh.forward(m, single), 500, args.reps)
    numpy_one = latency(lambda: rh.forward(m, single, backend="numpy"), 100, max(2, args.reps // 3))
    print(f"  one state x {args.picks} picks: rh.forward_kinematics(model, data) {fast * 1e6:6.1f} us; "
          f"rh.forward(machine, dict) {general * 1e6:6.1f} us; NumPy reference {numpy_one * 1e6:6.1f} us")


if __name__ == "__main__":
    main()
