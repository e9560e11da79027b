"""Throughput of the inverse dynamics against Pinocchio's recursive Newton-Euler, in the same run.

    python benchmarks/bench_dynamics.py [--states N] [--short]

Workload: transverse-72 (six bodies, its illustrative mass properties) through a motion with every actuator
moving, with 72 pick forces per state, in chunks of 4096 states; one thread.  Figures:

- the dynamics kernel (the six bodies' generalized forces, split into gravity, inertia and cutting, on
  precomputed link motion), with the 72 pick forces as the wrench at O3 that the cutting kernel sums as it
  computes them (how ``--rock`` runs feed the dynamics);
- the reduction of the 72 pick forces to that wrench, with the forces in cache (a chunk as the cutting kernel
  leaves them) and streamed from memory (a whole pick-forces file: memory-bound);
- both together: the dynamics of the six bodies from 72 raw pick forces (forces in cache; how a pick-forces
  file feeds it);
- ``rh.inverse_dynamics`` whole (its kinematics included) and the NumPy Newton-Euler reference;
- Pinocchio's ``rnea`` called per state from Python on the same open tree, with the pick wrench as an external
  force (``rnea_actuator_forces``), and the largest relative difference from it.

``--short`` is the quick run CI makes so that the benchmark cannot silently break.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import roadheader as rh
from bench_kernel import best, machine_info
from roadheader.dynamics import inverse_dynamics, kernel
from roadheader.kinematics.layout import HEAD
from roadheader.model.machine import centre_machine

CHUNK = 1024


def motion(machine, n: int):
    """``n`` states over 40 s with every actuator moving (sines about mid-strokes) and 72 pick forces."""
    t = np.linspace(0.0, 40.0, n)
    w = 2 * np.pi / 20
    s = {"H": 300 * np.sin(w * t), "H_dot": 300 * w * np.cos(w * t), "H_ddot": -300 * w * w * np.sin(w * t),
         "l_Y": 1950 + 150 * np.sin(w * t), "l_Y_dot": 150 * w * np.cos(w * t),
         "l_Y_ddot": -150 * w * w * np.sin(w * t), "l_S": 1700 + 200 * np.cos(w * t),
         "l_S_dot": -200 * w * np.sin(w * t), "l_S_ddot": -200 * w * w * np.cos(w * t), "theta3": 4.2 * t,
         "omega3": np.full(n, 4.2), "alpha3": np.zeros(n)}
    F = np.random.default_rng(0).normal(0.0, 1500.0, (n, machine.n_picks, 3))
    return s, F


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=400_000)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--short", action="store_true", help="a quick run (CI)")
    args = ap.parse_args()
    if args.short:
        args.states, args.reps = 8192, 1
    machine = rh.load_machine("transverse-72")
    s, F = motion(machine, args.states)
    res = rh.forward(centre_machine(machine), s)
    links = res.links.pack()
    head = np.ascontiguousarray(links[:, HEAD])
    k2, k4 = np.ascontiguousarray(res.loop.dtheta2), np.ascontiguousarray(res.loop.dtheta4)
    bodies = kernel.pack_bodies(machine.dynamics)
    g = np.asarray(machine.dynamics.gravity, dtype=float)
    n = args.states
    r1 = np.ascontiguousarray(machine.r1)
    wrench, Q = np.empty((CHUNK, 6)), np.empty((CHUNK, 3, 4))
    spans = [(lo, min(lo + CHUNK, n)) for lo in range(0, n, CHUNK)]

    # One chunk of link motion and of pick forces, reused: in cache, as the kinematics and the cutting kernels
    # leave them chunk by chunk in a run (a whole run's arrays streamed from memory would measure the memory).
    hot = np.ascontiguousarray(F[:CHUNK])
    hot_links, hot_head = np.ascontiguousarray(links[:CHUNK]), np.ascontiguousarray(head[:CHUNK])

    def reduce(forces):
        def run():
            for lo, hi in spans:
                kernel.pick_wrench(hot_head[:hi - lo], r1, forces(lo, hi), wrench[:hi - lo])
        return run

    def dynamics():
        for lo, hi in spans:
            m = hi - lo
            kernel.generalized_forces(hot_links[:m], k2[lo:hi], k4[lo:hi], *bodies, g, wrench[:m], True, Q[:m])

    def both():
        for lo, hi in spans:
            m = hi - lo
            kernel.pick_wrench(hot_head[:m], r1, hot[:m], wrench[:m])
            kernel.generalized_forces(hot_links[:m], k2[lo:hi], k4[lo:hi], *bodies, g, wrench[:m], True, Q[:m])

    both()                                                       # load the compiled kernels
    reduce(lambda lo, hi: F[lo:hi])()
    print(f"machine: {machine_info()}")
    print(f"workload: {machine.name}, 6 bodies, {machine.n_picks} pick forces per state, {n} states with every "
          f"actuator moving, chunks of {CHUNK}, one thread, best of {args.reps}")
    rate = {name: n / best(f, args.reps) for name, f in (
        ("dyn", dynamics), ("hot", reduce(lambda lo, hi: hot[:hi - lo])), ("ram", reduce(lambda lo, hi: F[lo:hi])),
        ("both", both))}
    print(f"  dynamics kernel: 6 bodies, the {machine.n_picks} pick forces as the cutting kernel's wrench at O3: "
          f"{rate['dyn'] / 1e6:7.2f} M states/s")
    print(f"  {machine.n_picks} pick forces -> wrench at O3, forces in cache       : {rate['hot'] / 1e6:7.2f} M states/s")
    print(f"  {machine.n_picks} pick forces -> wrench at O3, forces from memory    : {rate['ram'] / 1e6:7.2f} M states/s "
          f"({rate['ram'] * F[0].nbytes / 1e9:.1f} GB/s)")
    print(f"  both: 6 bodies and {machine.n_picks} raw pick forces reduced (in cache): {rate['both'] / 1e6:7.2f} M states/s")
    m = min(n, 50_000)
    part = {k: v[:m] for k, v in s.items()}
    api = m / best(lambda: inverse_dynamics(machine, part, F[:m]), max(1, args.reps // 2))
    ref = m / best(lambda: inverse_dynamics(machine, part, F[:m], backend="numpy"), max(1, args.reps // 2))
    print(f"  rh.inverse_dynamics (kinematics included), {m} states   : {api / 1e6:7.2f} M states/s")
    print(f"  NumPy Newton-Euler reference, {m} states                : {ref / 1e6:7.3f} M states/s")
    try:
        from roadheader.dynamics.pinocchio import rnea_actuator_forces
        from roadheader.dynamics.reference import pick_wrench
    except ImportError:
        print("  Pinocchio: not installed (pip install pin)")
        return
    k = min(n, 2000 if args.short else 20_000)
    sub = {key: v[:k] for key, v in s.items()}
    full = rh.forward(machine, sub, backend="numpy")
    sub = {**sub, "theta1": sub["H"] / machine.geometry.pinion_radius,
           "omega1": sub["H_dot"] / machine.geometry.pinion_radius,
           "alpha1": sub["H_ddot"] / machine.geometry.pinion_radius}
    w = pick_wrench(full.links, r1, F[:k])
    start = time.perf_counter()
    theirs = rnea_actuator_forces(machine, sub, full.loop, w, full.links.rotation[:, HEAD])
    pin_rate = k / (time.perf_counter() - start)
    ours = inverse_dynamics(machine, {key: v[:k] for key, v in s.items()}, F[:k]).Q.sum(axis=1)
    diff = float(np.max(np.abs(ours - theirs) / np.maximum(np.abs(theirs).max(axis=0), 1e-300)))
    print(f"  Pinocchio rnea per state from Python, {k} states        : {pin_rate / 1e6:7.4f} M states/s "
          f"(the kernel with {machine.n_picks} pick forces is {rate['both'] / pin_rate:.0f}x faster; largest "
          f"relative difference {diff:.1e})")


if __name__ == "__main__":
    main()
