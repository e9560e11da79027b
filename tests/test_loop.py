"""The lift-cylinder loop: MODEL.md check values, Newton vs closed form, branches, reachability, singularity."""


import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
import roadheader as rh
from roadheader.kinematics.loop import (
    SINGULAR_TOLERANCE, cylinder_angle, solve_loop, theta2_closed_form, theta2_newton,
)
from roadheader.model.rotations import Rz, apply, wrap_angle
from strategies import l_Y_at, machines


PAPER = rh.load_machine("paper-2016")


def test_model_md_check_values():
    """MODEL.md: theta2 = 21.803 / 49.942 deg and theta4 = -0.139 / 3.698 deg at l_Y = 2096 / 2296 mm."""
    lp = solve_loop(PAPER.geometry, [2096.0, 2296.0])
    np.testing.assert_allclose(np.degrees(lp.theta2), [21.803, 49.942], atol=5e-4)
    np.testing.assert_allclose(np.degrees(lp.theta4), [-0.139, 3.698], atol=5e-4)


def test_model_md_initial_pick_position():
    res = rh.forward(PAPER, {"l_Y": [2096.0], "l_S": [1538.0], "H": [0.0]})
    np.testing.assert_allclose(res.picks.position[0, 0], [4399.457, 2066.147, 515.000], atol=5e-4)


def test_paper_reachable_interval():
    """|d_xy| -+ |r3_xy| with d = l_Z e1 - r4 = [1888, 461, 0] and r3 = [20, -510, 0]."""
    lo, hi = rh.reachable_interval(PAPER.geometry)
    d, r3 = np.hypot(1888, 461), np.hypot(20, 510)
    assert lo == pytest.approx(d - r3, rel=1e-15) and hi == pytest.approx(d + r3, rel=1e-15)


def test_all_positive_printed_signs_cannot_assemble_2096():
    """MODEL.md: with every printed value positive, l_Y ranges over [288, 1308] mm (truncated: 288.12, 1308.91)."""
    g = PAPER.geometry.replace(r3=np.array([20.0, 510.0, 0.0]), r4=np.array([618.0, 461.0, 0.0]))
    lo, hi = rh.reachable_interval(g)
    assert int(lo) == 288 and int(hi) == 1308
    with pytest.raises(rh.UnreachableError):
        theta2_closed_form(g, [2096.0])


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_newton_agrees_with_closed_form(data):
    m = data.draw(machines())
    x = np.array(data.draw(st.lists(st.floats(-1 + 1e-6, 1 - 1e-6), min_size=1, max_size=20)))
    l_Y = l_Y_at(m, x)
    a, b = theta2_closed_form(m.geometry, l_Y), theta2_newton(m.geometry, l_Y)
    assert np.max(np.abs(wrap_angle(a - b))) <= 1e-10


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_solution_closes_the_loop(data):
    """|d + R2 r3| = l_Y and the cylinder direction R4 e1 is (d + R2 r3) / l_Y (eq. 22-26)."""
    m = data.draw(machines())
    l_Y = l_Y_at(m, np.array(data.draw(st.lists(st.floats(-0.999, 0.999), min_size=1, max_size=10))))
    g = m.geometry
    theta2 = theta2_closed_form(g, l_Y)
    o5 = g.loop.d + apply(Rz(theta2), g.r3)
    np.testing.assert_allclose(np.linalg.norm(o5, axis=-1), l_Y, rtol=1e-12)
    theta4 = cylinder_angle(g, theta2)
    np.testing.assert_allclose(apply(Rz(theta4), [1.0, 0, 0]) * l_Y[:, None], o5, atol=1e-9 * l_Y.max())


@settings(max_examples=100, deadline=None)
@given(machines(branch=st.just(1)))
def test_the_two_branches_mirror_about_phi(m):
    """The other assembly mode is the reflection of theta2 about phi: theta2' = 2 phi - theta2."""
    g = m.geometry
    c = g.loop
    other = g.replace(theta2_guess=float(wrap_angle(2 * c.phi - g.theta2_guess)))
    assert other.loop.branch == -c.branch
    l_Y = l_Y_at(m, np.linspace(-0.99, 0.99, 50))
    a, b = theta2_closed_form(g, l_Y), theta2_closed_form(other, l_Y)
    assert np.max(np.abs(wrap_angle(a + b - 2 * c.phi))) < 1e-12
    assert np.all(np.abs(wrap_angle(a - b)) > 0)  # distinct roots away from the singular ends


@settings(max_examples=100, deadline=None)
@given(machines())
def test_branch_is_continuous_and_monotone_over_the_full_stroke(m):
    """Along the whole reachable stroke theta2 stays on one branch: monotone, no jumps, nearest the guess."""
    g = m.geometry
    u = np.linspace(1e-7, np.pi - 1e-7, 4001)  # K3 / A = cos u: a grid even in angle, dense at the ends
    theta2 = theta2_newton(g, l_Y_at(m, np.cos(u)))
    steps = wrap_angle(np.diff(theta2))
    assert np.all(steps > 0) or np.all(steps < 0)
    assert np.max(np.abs(steps)) < 2 * np.pi / 4000  # a branch switch would jump by up to 2 pi
    c = g.loop
    other = wrap_angle(2 * c.phi - theta2)
    assert np.all(np.abs(wrap_angle(theta2 - g.theta2_guess)) <= np.abs(wrap_angle(other - g.theta2_guess)) + 1e-12)


def test_unreachable_is_a_typed_error_naming_the_interval():
    lo, hi = rh.reachable_interval(PAPER.geometry)
    with pytest.raises(rh.UnreachableError) as info:
        solve_loop(PAPER.geometry, [2100.0, 3000.0, 1000.0])
    err = info.value
    assert err.index == 1 and err.value == 3000.0 and err.interval == (lo, hi)
    assert "3000" in str(err) and f"{lo:.10g}" in str(err) and f"{hi:.10g}" in str(err)


@pytest.mark.parametrize("end", [0, 1])
def test_the_interval_ends_are_singular(end):
    l_Y = rh.reachable_interval(PAPER.geometry)[end]
    with pytest.raises(rh.SingularPoseError) as info:
        solve_loop(PAPER.geometry, [l_Y], [1.0])
    assert info.value.ratio <= SINGULAR_TOLERANCE and "in line with the boom pivot" in str(info.value)


def test_just_inside_the_ends_is_not_singular():
    lo, hi = rh.reachable_interval(PAPER.geometry)
    lp = solve_loop(PAPER.geometry, [lo + 1e-3, hi - 1e-3], [1.0, 1.0])
    assert np.all(np.isfinite(lp.omega2)) and np.all(np.abs(lp.omega2) > 1e-3)


def test_nan_mode_records_instead_of_raising():
    issues = []
    lo, hi = rh.reachable_interval(PAPER.geometry)
    lp = solve_loop(PAPER.geometry, [2100.0, hi + 1, hi], [1.0, 1.0, 1.0], issues=issues)
    assert np.isfinite(lp.theta2[0]) and np.isnan(lp.theta2[1])
    assert np.isfinite(lp.theta2[2]) and np.isnan(lp.omega2[2])  # singular: the pose exists, its rate does not
    kinds = {type(err) for _, err in issues}
    assert kinds == {rh.UnreachableError, rh.SingularPoseError}


def test_newton_reports_non_convergence():
    with pytest.raises(rh.ConvergenceError) as info:
        theta2_newton(PAPER.geometry, [2100.0, 2200.0], max_iter=2)
    assert info.value.index == 0 and "did not converge" in str(info.value)


def test_newton_converges_within_its_budget_near_the_singular_ends():
    """Near a double root Newton is only linear; the default budget still reaches the closed form."""
    lo, hi = rh.reachable_interval(PAPER.geometry)
    l_Y = np.array([lo * (1 + 1e-12), hi * (1 - 1e-12)])
    a, b = theta2_closed_form(PAPER.geometry, l_Y), theta2_newton(PAPER.geometry, l_Y)
    assert np.max(np.abs(a - b)) < 1e-5  # the root itself is ill-conditioned there: ~sqrt(eps)


def test_unknown_solver():
    with pytest.raises(rh.InputError, match="closed-form"):
        solve_loop(PAPER.geometry, [2100.0], solver="fsolve")


def test_extending_the_cylinder_raises_the_boom_on_the_paper_machine():
    lp = solve_loop(PAPER.geometry, np.linspace(2096, 2296, 11), 1.0)
    assert np.all(np.diff(lp.theta2) > 0) and np.all(lp.omega2 > 0)


@pytest.mark.parametrize("end", [0, 1])
@pytest.mark.parametrize("solver", ["closed-form", "newton"])
@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_forward_reports_the_singular_ends_with_every_solver_and_backend(end, solver, backend):
    l_Y = rh.reachable_interval(PAPER.geometry)[end]
    with pytest.raises(rh.SingularPoseError):
        rh.forward(PAPER, {"H": 0.0, "l_Y": [l_Y], "l_Y_dot": 1.0, "l_S": 1538.0}, solver=solver, backend=backend)


def test_scalar_inputs_name_their_row():
    """A 0-d l_Y is one state: its error is the row error of state 0 (not an IndexError), its result (1,)."""
    with pytest.raises(rh.UnreachableError) as info:
        solve_loop(PAPER.geometry, np.array(5000.0))
    assert info.value.index == 0
    assert solve_loop(PAPER.geometry, np.array(2100.0), 1.0).omega2.shape == (1,)


@pytest.mark.parametrize("kw, key", [({"l_Y": 1e155}, "l_Y"), ({"l_Y_dot": 1e200}, "l_Y_dot"),
                                     ({"l_Y_ddot": -1e308}, "l_Y_ddot"), ({"l_Y": np.nan}, "l_Y")])
def test_extreme_inputs_are_row_errors(kw, key):
    args = {"l_Y": 2100.0, "l_Y_dot": 1.0, "l_Y_ddot": 1.0, **kw}
    with pytest.raises((rh.OutOfBoundsError, rh.NonFiniteError)) as info:
        solve_loop(PAPER.geometry, **args)
    assert info.value.key == key and "\n" not in str(info.value)


EXTREME = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-1e7, 1e7),
                    st.floats(1300.0, 2600.0), st.sampled_from([0.0, -0.0, 5e-324, 1e308, -1e308, 1e155]))


@settings(max_examples=300, deadline=None)
@given(l_Y=st.lists(EXTREME, min_size=1, max_size=4), rates=st.lists(EXTREME, min_size=2, max_size=2),
       solver=st.sampled_from(["closed-form", "newton"]), dtype=st.sampled_from([np.float64, np.longdouble]))
def test_any_input_gives_finite_rows_or_their_errors(l_Y, rates, solver, dtype):
    """Whatever the numbers: every row not reported is finite, and raising reports the first reported row."""
    args = [np.array(l_Y, dtype=dtype), np.array(rates[0], dtype=dtype), np.array(rates[1], dtype=dtype)]
    issues = []
    lp = solve_loop(PAPER.geometry, *args, solver=solver, issues=issues)
    bad = np.logical_or.reduce([m for m, _ in issues]) if issues else np.zeros(len(l_Y), dtype=bool)
    for f in ("theta2", "omega2", "alpha2", "theta4", "omega4", "alpha4"):
        assert np.isfinite(getattr(lp, f)[~bad]).all(), f
    if issues:
        with pytest.raises(rh.RoadheaderError) as info:
            solve_loop(PAPER.geometry, *args, solver=solver)
        assert info.value.index == min(err.index for _, err in issues)
