"""Every analytic rate against finite differences of the positions, with the error falling as h^2: the loop's
omega2, alpha2, omega4, alpha4, the picks' v and a (from the chain, backend "numpy", and from the paper's own
m/n terms, backend "paper"), and every body's origin velocity and acceleration and angular velocity and
acceleration (from its orientation).

The positions are differenced in extended precision (roadheader.kinematics.verification).
For the signed errors e(h) = FD(h) - analytic at h0, h0/2, h0/4, h0/8:

- falling as h^2: each halving divides |e| by at least 3 (4 in theory), down to
  the round-off floor;
- Richardson: r = (4 e(h/2) - e(h)) / 3 removes the h^2 term, leaving O(h^4)
  plus any error of the formula itself; r must fall by at least 6 per halving
  (16 in theory) down to the floor, and end below RTOL of the quantity's natural
  scale.  A formula wrong by delta leaves r = delta, which does not fall.

test_the_check_catches_a_wrong_formula proves that a 1e-8 relative error in any
one quantity fails.

The floor is 100 eps of the FD dtype times the position scale over h^order,
plus RTOL_ANALYTIC of the natural scale for the float64 round-off of the
analytic value.  Natural scales bound the size of the terms that make up each
quantity: with w = sum |omega_i| + (|l_S_dot| + |l_Y_dot|) / R and
alpha = sum |alpha_i| + (|l_S_ddot| + |l_Y_ddot|) / R (R the total lever arm
l_Z + l_J + l_S + |r2| + |r1|, which bounds every intermediate vector), v ~ R w and a ~ R (alpha + w^2).
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import roadheader as rh
import roadheader.kinematics.verification as ver
from roadheader.kinematics.verification import CHECKED, convergence
from strategies import machines, states

H0 = 0.01          # s, the coarsest step
LEVELS = 4         # h0 .. h0/8
FLOOR_EPS = 100 * np.finfo(ver.FD_DTYPE).eps
RTOL = 1e-9
RTOL_ANALYTIC = 1e-13

#: A faster lift than the paper's, so that alpha2 and alpha4 are large enough for a 1e-8 skew to show.
FAST_LIFT = {"l_Y_dot": 60.0, "l_Y_ddot": 25.0}
PAPER_STATE = {"theta1": 0.3, "omega1": 0.0025, "alpha1": 0.0025, "l_Y": 2150.0, "l_Y_dot": 5.0, "l_Y_ddot": 0.5,
               "l_S": 1600.0, "l_S_dot": 10.0, "l_S_ddot": 1.0, "theta3": 1.0, "omega3": 2.1, "alpha3": 0.2}


def natural_scales(machine, state):
    res = rh.forward(machine, {k: [v] for k, v in state.items()})
    g = machine.geometry
    R = g.l_Z + g.l_J + abs(state["l_S"]) + np.linalg.norm(g.r2) + np.max(np.linalg.norm(machine.r1, axis=-1))
    lp = {k: abs(float(res[k][0])) for k in ("omega2", "alpha2", "omega4", "alpha4")}
    get = lambda k: abs(state.get(k, 0.0))  # noqa: E731
    lift = get("l_Y_dot") / state["l_Y"]
    spin = get("omega1") + lp["omega2"] + get("omega3") + lp["omega4"]
    spin_rate = get("alpha1") + lp["alpha2"] + get("alpha3") + lp["alpha4"]
    w = spin + (get("l_S_dot") + get("l_Y_dot")) / R
    alpha = spin_rate + (get("l_S_ddot") + get("l_Y_ddot")) / R
    natural = {
        "omega2": lp["omega2"] + lift, "omega4": lp["omega4"] + lift,
        "alpha2": lp["alpha2"] + lp["omega2"] ** 2 + lift**2 + get("l_Y_ddot") / state["l_Y"],
        "alpha4": lp["alpha4"] + lp["omega2"] ** 2 + lp["omega4"] ** 2 + lift**2 + get("l_Y_ddot") / state["l_Y"],
        "v": R * w, "a": R * (alpha + w**2), "link_v": R * w, "link_a": R * (alpha + w**2),
        "link_omega": spin, "link_alpha": spin_rate + spin**2,
    }
    positions = {"theta2": np.pi, "theta4": np.pi, "position": R, "origin": R, "rotation": 1.0}
    return natural, positions


def assert_converges(machine, state, solver="closed-form", backend="numpy"):
    errors = convergence(machine, state, H0, LEVELS, solver, backend)
    natural, positions = natural_scales(machine, state)
    for name, errs in errors.items():
        of, order = CHECKED[name]
        floors = [FLOOR_EPS * positions[of] / (H0 / 2**k) ** order + RTOL_ANALYTIC * natural[name]
                  for k in range(LEVELS)]
        for k in range(1, LEVELS):
            falls = np.abs(errs[k]) <= np.maximum(np.abs(errs[k - 1]) / 3, floors[k])
            assert falls.all(), f"{name}: errors {errs} do not fall as h^2"
        rich = [np.abs(4 * errs[k] - errs[k - 1]) / 3 for k in range(1, LEVELS)]
        for k in range(1, len(rich)):
            falls = rich[k] <= np.maximum(rich[k - 1] / 6, 2 * floors[k + 1])
            assert falls.all(), f"{name}: Richardson residuals {rich} do not fall as h^4"
        assert (rich[-1] <= RTOL * natural[name] + 2 * floors[-1]).all(), f"{name}: Richardson residual {rich[-1]}"


@pytest.mark.parametrize("backend", ["numpy", "paper"])
def test_paper_machine_state_converges(backend):
    m = rh.load_machine("paper-2016")
    assert_converges(m, PAPER_STATE, backend=backend)
    assert_converges(m, PAPER_STATE, solver="newton", backend=backend)


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_random_geometries_and_states_converge(data):
    """Random assemblable geometries on both branches, random states with every rate non-zero."""
    m = data.draw(machines())
    assert_converges(m, data.draw(states(m)), solver=data.draw(st.sampled_from(["closed-form", "newton"])),
                     backend=data.draw(st.sampled_from(["numpy", "paper"])))


@pytest.mark.parametrize("wrong", ["omega2", "alpha2", "omega4", "alpha4", "velocity", "acceleration",
                                   "link omega", "link alpha", "link velocity", "link acceleration"])
def test_the_check_catches_a_wrong_formula(monkeypatch, wrong):
    """The check fails when one analytic quantity is off by 1e-8 relative."""
    m = rh.load_machine("paper-2016")
    real_forward = ver.forward

    def skewed(machine, columns, **kw):
        res = real_forward(machine, columns, **kw)
        name = wrong.removeprefix("link ")
        target = res.links if wrong.startswith("link") else res.picks if name in ("velocity", "acceleration") \
            else res.loop
        getattr(target, name)[...] *= 1 + 1e-8
        return res

    state = {**PAPER_STATE, **FAST_LIFT}
    assert_converges(m, state)
    monkeypatch.setattr(ver, "forward", skewed)
    with pytest.raises(AssertionError):
        assert_converges(m, state)


def test_fd_error_falls_as_h_squared_on_the_paper_machine():
    """The measured order: log2 of successive error ratios is about 2 for every quantity."""
    m = rh.load_machine("paper-2016")
    errors = convergence(m, PAPER_STATE, 0.04, 3)
    for name, errs in errors.items():
        biggest = [float(np.max(np.abs(e))) for e in errs]
        orders = np.log2(np.array(biggest[:-1]) / np.array(biggest[1:]))
        assert np.all((orders > 1.7) & (orders < 2.3)), (name, biggest, orders)
