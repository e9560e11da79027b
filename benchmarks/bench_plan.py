"""Speed of the fit test at the heart of the planner, against shapely's containment of outline polygons, and
the time each stage of a plan takes.

    python benchmarks/bench_plan.py [--short]

The closed-form clearance (:class:`roadheader.planning.fit.Fit`) and the reference it replaced -- the head
outline as a circumscribed polygon (48 points per circle) tested with ``shapely.covers`` -- are timed on the
same random face positions in one run, and must agree on which fit (away from the tie).  Then the stages of
planning ``rect-4.5x3.5`` and ``arch-5x4`` with ``transverse-72``: the fit region, the plan (paths, time
laws, the run's check), and the areas (the achievable area and the run's swept cut).
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import shapely

sys.path.insert(0, str(Path(__file__).resolve().parent))

import roadheader as rh  # noqa: E402
from bench_kernel import best, machine_info  # noqa: E402
from roadheader.planning.fit import Fit  # noqa: E402
from roadheader.planning.plan import plan_areas, plan_section  # noqa: E402
from roadheader.planning.workspace import outlines  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--short", action="store_true", help="a quick run (CI): fewer positions, one section")
    args = ap.parse_args()
    print(f"machine: {machine_info()}")
    m = rh.load_machine("transverse-72")
    n = 2_000 if args.short else 20_000
    rng = np.random.default_rng(1)
    for name in ("rect-4.5x3.5", "arch-5x4"):
        placed = rh.load_section(name).placed(-2339.0)
        fit = Fit(m, placed, 1700.0)
        u, v = rng.uniform(-2500, 2500, n), rng.uniform(-2339, 1700, n)
        fit.clearance(u[:10], v[:10])
        c = fit.clearance(u, v)
        t_closed = best(lambda: fit.clearance(u, v), 3)
        H, l_Y = fit.strokes(u, v)
        ok = np.isfinite(H) & np.isfinite(l_Y)

        def reference():
            shapes = outlines(m, H[ok], l_Y[ok], np.full(ok.sum(), 1700.0))
            return shapely.covers(placed, shapes)

        t_ref = best(reference, 1)
        inside = reference()
        clear = np.abs(c[ok]) > 2.0                 # the polygons stand up to 1 mm proud of the circles
        agree = np.mean((c[ok][clear] >= 0) == inside[clear])
        print(f"{name}: fit test of {n} positions: closed form {n / t_closed / 1e3:.0f} k/s, shapely on outline "
              f"polygons {ok.sum() / t_ref / 1e3:.1f} k/s ({t_ref / t_closed * ok.sum() / n:.0f}x); "
              f"they agree on {100 * agree:.2f}% of positions more than 2 mm from the tie")
    for name in ("rect-4.5x3.5",) if args.short else ("rect-4.5x3.5", "arch-5x4"):
        section = rh.load_section(name)
        fit = Fit(m, section.placed(-2339.0), 1700.0)
        t0 = time.perf_counter()
        fit.region(0.1)
        t1 = time.perf_counter()
        plan = plan_section(m, section)
        t2 = time.perf_counter()
        areas = plan_areas(m, plan).summary()
        t3 = time.perf_counter()
        print(f"{name}: fit region {t1 - t0:.2f} s, plan {t2 - t1:.2f} s ({len(plan.legs)} legs, "
              f"{plan.duration:.0f} s of cutting), areas {t3 - t2:.2f} s; cut "
              f"{100 * areas['cut_of_achievable']:.3f}% of the achievable area")


if __name__ == "__main__":
    main()
