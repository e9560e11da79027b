"""Throughput of the cutting loads beside the pure kinematics kernel, the rock grid's convergence and size, and
the memory of a long run.

    python benchmarks/bench_loads.py [--short]

Workload: the cutting-cycle preset (transverse-72, 72 picks, 60 s at 500 Hz) in the sandstone-60 rock (the
relief model), and the same rock with the classic Evans force (the full-band footprint, no relief scan).
Figures, each the best of several repetitions on one thread, as a wall-clock rate and as CPU time per
pick-state (this shared machine's other processes slow the wall clock; the CPU time is the steadier figure
under load, and the load average is printed before and after):

- the kinematics kernel alone on the same states and picks (loop, links, pick position, velocity and
  acceleration) -- the reference the cutting is compared with;
- the cutting kernel alone (depth of cut, forces, head loads and the rock update) on precomputed head links;
- a whole run (``LoadsRun``: head kinematics, cutting, per-run sums), at 500 Hz and at 1 kHz;
- specific energy and peak torque at 5, 2.5 (the default) and 1.25 mm cells, for the cycle and its lifting
  variant: the change from the default to half of it must stay below 2 %;
- the peak memory of a 10-minute run at 1 kHz (the rock grid is fixed by the head's reach, not the duration).

``--short`` is the quick run CI makes so that the benchmark cannot silently break.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import numpy as np

import roadheader as rh
from bench_kernel import machine_info
from roadheader.cutting import kernel as cut_kernel
from roadheader.cutting import layout as cut_layout
from roadheader.cutting.loads import CutPicks, LoadsRun, cutting_loads, head_range
from roadheader.cutting.rock import Rock
from roadheader.cutting.surface import BYTES_PER_CELL, DEFAULT_RESOLUTION, RockSurface
from roadheader.kinematics import kernel
from roadheader.kinematics.layout import BODIES, HEAD, LINK, LOOP
from roadheader.kinematics.model import model_of
from roadheader.model.machine import centre_machine
from roadheader.motion.source import StateSource, actuator_states

CHUNK = 4096


def head_links(machine, scenario) -> tuple[np.ndarray, np.ndarray]:
    t = scenario.times(0, scenario.n_states)
    res = rh.forward(centre_machine(machine), actuator_states(scenario, t))
    return np.ascontiguousarray(res.links.pack()[:, HEAD]), np.diff(t, prepend=t[0])


def least(runs) -> tuple[float, float]:
    """The least wall-clock and the least CPU seconds of runs timed as (wall, CPU)."""
    runs = list(runs)
    return min(w for w, _ in runs), min(c for _, c in runs)


def timed(f) -> tuple[float, float]:
    """The wall-clock and CPU seconds of a call of ``f``."""
    wall, cpu = time.perf_counter(), time.process_time()
    f()
    return time.perf_counter() - wall, time.process_time() - cpu


def cut_only(machine, scenario, rock, head, dt, resolution=DEFAULT_RESOLUTION) -> tuple[float, float]:
    """Seconds the cutting kernel takes over the whole run (fresh rock, chunks of CHUNK states; the kernel's
    calls only, not the grid's set-up): wall clock and the process's CPU."""
    cp = CutPicks.of(machine, rock)
    z, y, _ = head_range(machine, StateSource(scenario))
    r = cp.reach
    s = RockSurface.covering((z[0] - r, z[1] + r), (y[0] - r, y[1] + r), resolution, rock.face_x)
    p = machine.n_picks
    frame = cut_layout.Frame(s.z0, s.y0, s.h, s.face_x)
    run, carry = np.zeros(1, dtype=cut_layout.RUN), cp.carry()
    out = [np.empty((CHUNK, p)), np.empty((CHUNK, p)), np.empty((CHUNK, p)), np.empty((CHUNK, p)),
           np.empty((CHUNK, p)), np.empty((CHUNK, p, 3))]
    # (STATE.size, k) C-contiguous, as LoadsRun passes it: a strided slice would be a compile of its own
    states = {k: np.empty((cut_layout.STATE.size, k)) for k in {CHUNK, (head.shape[0] - 1) % CHUNK + 1}}
    start, cpu = time.perf_counter(), time.process_time()
    for lo in range(0, head.shape[0], CHUNK):
        h, d = head[lo:lo + CHUNK], dt[lo:lo + CHUNK]
        k = h.shape[0]
        depth, relief, area, Fc, Fn, F = out
        cut_kernel.cut(h, d, cp.records, s.cells, s.before, frame, run, carry, depth[:k], relief[:k], area[:k],
                       Fc[:k], Fn[:k], F[:k], states[k], lo + CHUNK >= head.shape[0])
    return time.perf_counter() - start, time.process_time() - cpu


def kinematics_only(machine, scenario):
    """A function that runs the kinematics kernel over the whole run (states made beforehand, reused buffers)."""
    model = model_of(machine)
    t = scenario.times(0, scenario.n_states)
    values = np.ascontiguousarray(rh.make_states(machine, actuator_states(scenario, t)).values)
    p = machine.n_picks
    links, loop = np.empty((CHUNK, BODIES.size, LINK.size)), np.empty((LOOP.size, CHUNK))
    pos, vel, acc = (np.empty((CHUNK, p, 3)) for _ in range(3))
    flags = np.empty(CHUNK, dtype=np.int8)
    parts = [np.ascontiguousarray(values[:, lo:lo + CHUNK]) for lo in range(0, values.shape[1], CHUNK)]

    def run():
        for s in parts:
            k = s.shape[1]
            kernel.run(model.geo, s, model.r1, None, 1, links[:k], pos[:k], vel[:k], acc[:k], loop[:, :k], flags[:k])

    return run


def whole_run(machine, scenario, rock) -> None:
    for _ in LoadsRun(machine, scenario, rock):
        pass


def long_run_memory(minutes: float) -> str:
    """Peak resident memory (VmHWM: unlike ru_maxrss it does not carry the parent's over exec) of a separate
    process cutting the cycle extended to ``minutes`` at 1 kHz, streamed."""
    code = f"""
import time, roadheader as rh
from roadheader.cutting.loads import LoadsRun
m, r = rh.load_machine("transverse-72"), rh.load_rock("sandstone-60")
s = rh.load_scenario("cutting-cycle").replace(dt=0.001, duration={minutes * 60.0})
start = time.perf_counter()
run = LoadsRun(m, s, r)
for _ in run:
    pass
hwm = [l for l in open("/proc/self/status") if l.startswith("VmHWM")][0].split()[1]
print(run.n_states, time.perf_counter() - start, int(hwm) / 1024)
"""
    n, el, rss = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    return (f"{minutes:g} min at 1 kHz = {int(n)} states x 72 picks streamed in {float(el):.1f} s, "
            f"peak memory {float(rss):.0f} MB")


def cycle_workload(doc: str):
    """The options of a benchmark on the cutting cycle (``--reps``, ``--short``) and its workload:
    ``(args, machine, rock, scenario)``, transverse-72 in sandstone-60."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--short", action="store_true", help="a quick run (CI)")
    args = ap.parse_args()
    return args, rh.load_machine("transverse-72"), rh.load_rock("sandstone-60"), rh.load_scenario("cutting-cycle")


def main() -> None:
    args, machine, rock, scenario = cycle_workload(__doc__)
    # the short run (CI) keeps every line of the report on a few seconds of the cycle: it proves the benchmark
    # runs, its figures are not the ones to quote
    short_s = 6.0 if args.short else None
    if args.short:
        scenario, args.reps = scenario.replace(duration=short_s), 1
    head, dt = head_links(machine, scenario)
    cut_only(machine, scenario.replace(duration=0.1), rock, head[:50], dt[:50])      # load the compiled kernels
    kinematics_only(machine, scenario.replace(duration=0.1))()
    n_ps = scenario.n_states * machine.n_picks
    print(f"machine: {machine_info()}")
    print(f"workload: {scenario.name} on {machine.name} ({machine.n_picks} picks) in {rock.name}, "
          f"{scenario.n_states} states ({scenario.duration:g} s at {1 / scenario.dt:g} Hz), one thread, "
          f"best of {args.reps}")
    print(f"  load average before: {os.getloadavg()[0]:.2f}")

    def line(what, seconds, ref=None, n=n_ps):
        wall, cpu = seconds
        against = "" if ref is None else f" ({cpu / ref:.1f}x the kinematics' CPU time)"
        print(f"  {what:59s}: {n / wall / 1e6:7.1f} M pick-states/s, {1e9 * cpu / n:6.1f} ns CPU each{against}")

    kinematics = kinematics_only(machine, scenario)
    kin = least(timed(kinematics) for _ in range(args.reps))
    line("kinematics kernel (picks' position, velocity, acceleration)", kin)
    line("cutting kernel (depth, forces, head loads, rock update)",
         least(cut_only(machine, scenario, rock, head, dt) for _ in range(args.reps)), kin[1])
    evans = Rock(rock.name + " (evans)", ucs=rock.ucs, bts=rock.bts, face_x=rock.face_x)
    cut_only(machine, scenario.replace(duration=0.1), evans, head[:50], dt[:50])
    line("cutting kernel, classic Evans force (no relief scan)",
         least(cut_only(machine, scenario, evans, head, dt) for _ in range(args.reps)), kin[1])
    line("whole loads run (head kinematics + cutting + sums)",
         least(timed(lambda: whole_run(machine, scenario, rock)) for _ in range(args.reps)), kin[1])
    fast = scenario.replace(dt=0.001, duration=short_s / 2) if args.short else scenario.replace(dt=0.001)
    head1k, dt1k = head_links(machine, fast)
    line("cutting kernel at 1 kHz", least(cut_only(machine, fast, rock, head1k, dt1k) for _ in range(args.reps)),
         n=fast.n_states * machine.n_picks)
    print(f"  load average after: {os.getloadavg()[0]:.2f}")
    z, y, _ = head_range(machine, StateSource(scenario))
    r = CutPicks.of(machine, rock).reach
    grid = RockSurface.covering((z[0] - r, z[1] + r), (y[0] - r, y[1] + r), DEFAULT_RESOLUTION, rock.face_x)
    print(f"  rock grid: {grid.shape[0]} x {grid.shape[1]} cells of {DEFAULT_RESOLUTION:g} mm = "
          f"{grid.shape[0] * grid.shape[1] * BYTES_PER_CELL / 1e6:.1f} MB (fixed by the head's reach over the run)")
    print("resolution (mm):      5.0 -> 2.5 (default) -> 1.25: specific energy MJ/m^3, peak torque N m")
    for preset in ("cutting-cycle", "cutting-cycle-lift"):
        sc = rh.load_scenario(preset).replace(duration=short_s) if args.short else rh.load_scenario(preset)
        rows = [cutting_loads(machine, sc, rock, resolution=h).summary for h in (5.0, 2.5, 1.25)]
        se = " -> ".join(f"{s.specific_energy:.4f}" for s in rows)
        tq = " -> ".join(f"{s.torque_peak:.0f}" for s in rows)
        change = max(abs(rows[2].specific_energy / rows[1].specific_energy - 1),
                     abs(rows[2].torque_peak / rows[1].torque_peak - 1))
        print(f"  {preset:20s}: SE {se}; peak T3 {tq}; default vs half: {100 * change:.2f} %")
    if args.short:
        print(f"  long run: {long_run_memory(0.05)}")
    else:
        print(f"  long run: {long_run_memory(10.0)}")


if __name__ == "__main__":
    main()
