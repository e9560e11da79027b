"""Print the largest finite-difference error measured per analytic quantity.

Runs the same check as tests/test_derivatives.py (positions differenced in
extended precision at h = 0.01, 0.005, 0.0025, 0.00125 s) on the paper machine
and on N random assemblable geometries (both branches, both loop solvers, random
states with every rate non-zero; the draws are seeded, so the table is the same
every run), for the chain (backend "numpy": loop, picks, every body's motion)
and for the paper's own pick equations (backend "paper"), and prints per quantity:

- the largest |FD - analytic| at the smallest step, absolute and relative to the
  quantity's natural scale;
- the largest Richardson residual |4 e(h/2) - e(h)| / 3, the part of the error
  that does not fall as h^2 (formula error plus O(h^4));
- the median observed order log2(e(h) / e(h/2)) over the first halving.

    python benchmarks/fd_errors.py [N] [--short]
"""

import sys
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import roadheader as rh  # noqa: E402
from roadheader.kinematics.verification import CHECKED, UNITS, convergence  # noqa: E402
from strategies import machines, states  # noqa: E402
from test_derivatives import H0, LEVELS, PAPER_STATE, natural_scales  # noqa: E402

ROWS = [(name, "numpy") for name in CHECKED] + [("v", "paper"), ("a", "paper")]
worst = {row: {"abs": 0.0, "rel": 0.0, "rich_rel": 0.0, "orders": []} for row in ROWS}


def measure(machine, state, solver="closed-form"):
    for backend in ("numpy", "paper"):
        _measure(machine, state, solver, backend)


def _measure(machine, state, solver, backend):
    errors = convergence(machine, state, H0, LEVELS, solver, backend)
    natural, _ = natural_scales(machine, state)
    for name, errs in errors.items():
        if (name, backend) not in worst:  # the loop's quantities are the same for both backends
            continue
        w = worst[(name, backend)]
        last = float(np.max(np.abs(errs[-1])))
        w["abs"] = max(w["abs"], last)
        w["rel"] = max(w["rel"], last / natural[name])
        rich = float(np.max(np.abs(4 * errs[1] - errs[0]) / 3))
        w["rich_rel"] = max(w["rich_rel"], rich / natural[name])
        e0, e1 = float(np.max(np.abs(errs[0]))), float(np.max(np.abs(errs[1])))
        if e1 > 0 and e0 > 1e3 * e1 * np.finfo(float).eps:
            w["orders"].append(np.log2(e0 / e1))


def main(n: int) -> None:
    measure(rh.load_machine("paper-2016"), PAPER_STATE)

    @settings(max_examples=n, deadline=None, database=None, derandomize=True, suppress_health_check=list(HealthCheck))
    @given(st.data())
    def sample(data):
        m = data.draw(machines())
        measure(m, data.draw(states(m)), data.draw(st.sampled_from(["closed-form", "newton"])))

    sample()
    print(f"finite-difference check: paper machine + {n} random geometries; h = {H0} .. {H0 / 2**(LEVELS - 1)} s")
    print(f"{'quantity':18} {'max |FD - analytic|':>21} {'relative':>10} {'Richardson rel':>15} {'order':>6}")
    for (name, backend), w in worst.items():
        label = f"{name} ({'paper' if backend == 'paper' else 'chain'})"
        print(f"{label:18} {w['abs']:13.3e} {UNITS[name]:7} {w['rel']:10.2e} {w['rich_rel']:15.2e} "
              f"{np.median(w['orders']):6.2f}")


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--short"]
    main(5 if "--short" in sys.argv else int(args[0]) if args else 500)
