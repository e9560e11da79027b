"""Speed of the automatic cutting cycle (``roadheader cut``) against real time, beside ``drive`` open loop on the
same states, in the same run.

    python benchmarks/bench_cut.py [--short]

Workload: transverse-72 in sandstone-60 at dt = 2 ms, the controller at 100 Hz (servos, feed governor, profile
guard with its estimator), in process on one core:

- full: the automatic cycle of the 4.5 x 3.5 m rectangle (rect-4.5x3.5; the plan, and the web ``roadheader cut``
  takes by default, half the head's largest tip radius, or ``--web MM``), as far as it runs (a cycle that stops
  early is timed over what it ran, and says so); ``--prefix S``: its first S s of machine time only (the cycle
  given up there: the same states as the whole cycle's up to S);
- ``--short`` (what CI runs): a 20 mm sump and a 100 mm slew (about 8 s of machine time);
- beside each: ``drive`` open loop under the commands the cycle gave (its ``u_H, u_Y, u_S`` columns), from the
  same start in the same placed rock, which steps the same states without the controller: the difference is the
  controller's cost.

Each figure is one run after a warm-up (numba's compile or cache load excluded), of the loops alone (wall time),
beside the process's CPU time with the runs' set-up and tables (what a loaded machine's time-sharing leaves out);
the 1-minute load average is printed beside it (the VM's cores are shared, so compare figures within one run).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

import numpy as np

import roadheader as rh
from bench_kernel import machine_info
from roadheader.control.cycle import APPROACH, Path, default_web, head_front, place, run_cycle
from roadheader.dynamics.drive import drive
from roadheader.guidance.pose import Pose
from roadheader.planning.workspace import section_floor


def short(m, rock, section):
    start = np.array([-300.0, 1900.0, 1700.0])
    placed = dataclasses.replace(rock, face_x=head_front(m, *start[:2], start[2] + APPROACH))
    path = Path.traverse(start, 20.0, start[0] + 100.0, 37.5, 10.0)
    return lambda: run_cycle(m, placed, path, section, Pose.of_section(section_floor(m, section), 0.0, 0.0))


def whole(m, rock, section, prefix, web):
    at = place(m, rock, section, web=web)            # cut_cycle's plan and placement, left out of the time
    return lambda: run_cycle(m, at.rock, at.path, section, at.pose, timeout=prefix)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--short", action="store_true", help="a 20 mm sump and a 100 mm slew instead of the section")
    ap.add_argument("--prefix", type=float, default=None, metavar="S",
                    help="time the section's cycle over its first S s of machine time only")
    ap.add_argument("--web", type=float, default=None, metavar="MM",
                    help="the section's web (default: the cut command's, half the head's largest tip radius)")
    args = ap.parse_args()
    print(f"machine: {machine_info()}")
    m, rock, section = rh.load_machine("transverse-72"), rh.load_rock("sandstone-60"), rh.load_section("rect-4.5x3.5")
    run = short(m, rock, section) if args.short else whole(m, rock, section, args.prefix, args.web)
    if not args.short:
        short(m, rock, section)()                                  # the warm-up: compile / load the kernels
    begin, begin_cpu = time.perf_counter(), time.process_time()
    cycle = run()
    wall, cpu = time.perf_counter() - begin, time.process_time() - begin_cpu
    load = os.getloadavg()[0]
    tab = cycle.table
    t_sim = float(tab["t"].iloc[-1])
    web = args.web or default_web(m)
    what = ("short cycle (20 mm sump, 100 mm slew)" if args.short else f"rect-4.5x3.5 cycle ({web:g} mm web)" +
            (f", its first {args.prefix:g} s" if args.prefix is not None else ", the whole section"))
    print(f"workload: {m.name} in {rock.name}, {what}, dt 2 ms, controller at 100 Hz; load average {load:.1f} on "
          f"{os.cpu_count()} cores")
    s = cycle.summary
    early = [w for w in cycle.warnings if args.prefix is None or not w.endswith("given up")]   # not the prefix's end
    print(f"cut (closed loop): {t_sim:.2f} s of machine time in {s['run_time']:.2f} s of the loop = "
          f"{t_sim / s['run_time']:.2f} x real time ({wall:.2f} s with the gains' check and the tables, {cpu:.2f} s "
          f"of CPU = {t_sim / cpu:.2f} x; plan's path {s['plan_time']:.1f} s)"
          f"{'; stopped early: ' + early[0] if early else ''}")
    commands = {"t": tab["t"].to_numpy(), **{k: tab[k].to_numpy() for k in ("u_H", "u_Y", "u_S")}}
    start = {k: float(tab[k].iloc[0]) for k in ("H", "l_Y", "l_S")}
    begin, begin_cpu = time.perf_counter(), time.process_time()
    d = drive(m, commands, cycle.rock, duration=t_sim, start=start)
    t_drive, cpu_drive = d.summary["run_time_s"], time.process_time() - begin_cpu
    diff = max(float(np.abs(d.table[k].to_numpy()[:len(tab)] - tab[k].to_numpy()[:len(d.table)]).max())
               for k in ("H", "l_Y", "l_S"))
    print(f"drive (open loop, the cycle's commands): {t_sim:.2f} s in {t_drive:.2f} s = {t_sim / t_drive:.2f} x real "
          f"time ({cpu_drive:.2f} s of CPU with its tables = {t_sim / cpu_drive:.2f} x); the strokes differ from the "
          f"cycle's by up to {diff:.3g} mm; the controller's share of the cycle "
          f"{max(0.0, 1 - t_drive / s['run_time']):.0%}; load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
