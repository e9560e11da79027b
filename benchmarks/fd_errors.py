"""Print the largest finite-difference error measured per analytic quantity.

Runs the same check as tests/test_derivatives.py (positions differenced in
extended precision at h = 0.01, 0.005, 0.0025, 0.00125 s) on the paper machine
and on N random assemblable geometries (both branches, random states with every
rate non-zero), and prints per quantity:

- the largest |FD - analytic| at the smallest step, absolute and relative to the
  quantity's natural scale;
- the largest Richardson residual |4 e(h/2) - e(h)| / 3, the part of the error
  that does not fall as h^2 (formula error plus O(h^4));
- the median observed order log2(e(h) / e(h/2)) over the first halving.

    python benchmarks/fd_errors.py [N]
"""

import sys
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import roadheader as rh  # noqa: E402
from roadheader.verification import CHECKED, convergence  # noqa: E402
from strategies import machines, states  # noqa: E402
from test_derivatives import H0, LEVELS, PAPER_STATE, natural_scales  # noqa: E402

worst = {name: {"abs": 0.0, "rel": 0.0, "rich_rel": 0.0, "orders": []} for name in CHECKED}


def measure(machine, state, solver="closed-form"):
    errors = convergence(machine, state, H0, LEVELS, solver)
    natural, _ = natural_scales(machine, state)
    for name, errs in errors.items():
        w = worst[name]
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

    @settings(max_examples=n, deadline=None, database=None, suppress_health_check=list(HealthCheck))
    @given(st.data())
    def sample(data):
        m = data.draw(machines())
        measure(m, data.draw(states(m)), data.draw(st.sampled_from(["closed-form", "newton"])))

    sample()
    print(f"finite-difference check: paper machine + {n} random geometries; h = {H0} .. {H0 / 2**(LEVELS - 1)} s")
    print(f"{'quantity':9} {'max |FD - analytic|':>21} {'relative':>10} {'Richardson rel':>15} {'order':>6}")
    units = {"omega2": "rad/s", "omega4": "rad/s", "alpha2": "rad/s^2", "alpha4": "rad/s^2", "v": "mm/s", "a": "mm/s^2"}
    for name, w in worst.items():
        print(f"{name:9} {w['abs']:13.3e} {units[name]:7} {w['rel']:10.2e} {w['rich_rel']:15.2e} "
              f"{np.median(w['orders']):6.2f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 500)
