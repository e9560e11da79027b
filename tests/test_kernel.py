"""The compiled kernel against the NumPy reference: 1e-12 relative on random geometries and states."""


import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import roadheader as rh
from samples import with_picks
from roadheader.kinematics.forward import OUTPUT_NAMES
from roadheader.kinematics.reference import PickMotion
from roadheader.model.rotations import wrap_angle
from strategies import l_Y_at, machines, states

RTOL = 1e-12


POSES = ("theta1", "theta2", "theta4", "x", "y", "z")


#: A vector component is compared on the scale of its whole vector (a component that cancels to ~0 has no
#: scale of its own), an angle on pi.
GROUP = {p + c: tuple(p + k for k in "xyz") for p in ("", "v", "a") for c in "xyz"}


def _scale(res, name):
    if name in ("theta1", "theta2", "theta4"):
        return np.pi
    values = np.stack([res[k] for k in GROUP[name]]) if name in GROUP else res[name]
    return np.nanmax(np.abs(values)) if np.isfinite(values).any() else 0.0


def assert_same(a, b, rtol_rates=RTOL):
    """Every output of two results agrees to a tolerance relative to that quantity's largest magnitude.

    Poses to RTOL; rates to ``rtol_rates`` (looser only where the loop is ill-conditioned). NaN where NaN.
    """
    for name in OUTPUT_NAMES:
        x, y = a[name], b[name]
        np.testing.assert_array_equal(np.isnan(x), np.isnan(y), err_msg=name)
        scale = _scale(b, name)
        tol = RTOL if name in POSES else rtol_rates
        if name in ("theta1", "theta2", "theta4"):  # the same angle may be written -pi + 1 ulp or pi
            x, y = wrap_angle(x - y), np.where(np.isnan(y), np.nan, 0.0)
        np.testing.assert_allclose(x, y, rtol=0, atol=tol * scale + 1e-300, equal_nan=True, err_msg=name)
    np.testing.assert_array_equal(a.bad, b.bad)


def batch(machine, draws):
    return {k: np.array([d[k] for d in draws]) for k in draws[0]}


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_kernel_matches_reference(data):
    m = data.draw(machines(n_picks=st.integers(1, 8)))
    cols = batch(m, data.draw(st.lists(states(m, x_max=0.999), min_size=1, max_size=12)))
    solver = data.draw(st.sampled_from(["closed-form", "newton"]))
    assert_same(rh.forward(m, cols, solver=solver), rh.forward(m, cols, solver=solver, backend="numpy"))


def test_kernel_matches_reference_on_the_paper_run():
    m, s = rh.load_machine("paper-2016"), rh.load_scenario("paper-2016")
    assert_same(rh.simulate(m, s).result, rh.simulate(m, s, backend="numpy").result)


def test_row_errors_agree():
    m = rh.load_machine("paper-2016")
    lo, hi = rh.reachable_interval(m.geometry)
    cols = {"l_Y": [2100.0, hi + 1, hi, np.nan, lo], "l_Y_dot": 1.0, "l_S": [1538.0, 1538.0, 1538.0, 1538.0, np.inf],
            "H": 0.0, "omega3": 2.1}
    a, b = rh.forward(m, cols, errors="nan"), rh.forward(m, cols, errors="nan", backend="numpy")
    assert_same(a, b)
    assert sorted(type(e).__name__ for _, e in a.issues) == sorted(type(e).__name__ for _, e in b.issues)
    for backend in ("compiled", "numpy"):
        with pytest.raises(rh.UnreachableError) as info:
            rh.forward(m, {**cols, "l_S": 1538.0, "l_Y": [2100.0, hi + 1]}, backend=backend)
        assert info.value.index == 1
        with pytest.raises(rh.SingularPoseError, match="in line with the boom pivot"):
            rh.forward(m, {**cols, "l_S": 1538.0, "l_Y": [2100.0, hi]}, backend=backend)


def test_two_threads_and_out_buffers():
    m = rh.load_machine("paper-2016")
    m = with_picks(m, np.tile(m.r1, (32, 1)) + np.arange(96).reshape(32, 3))
    n = 2000
    cols = {"l_Y": np.linspace(2000, 2300, n), "l_Y_dot": 2.0, "l_S": np.linspace(1500, 1700, n), "l_S_dot": 1.0,
            "theta1": np.linspace(-1, 1, n), "omega1": 0.01, "theta3": np.linspace(0, 50, n), "omega3": 2.1}
    out = PickMotion(np.empty((n, 32, 3)), np.empty((n, 32, 3)), np.empty((n, 32, 3)))
    two = rh.forward(m, cols, threads=2, out=out)
    assert two.picks is out
    one = rh.forward(m, cols)
    np.testing.assert_array_equal(two.picks.acceleration, one.picks.acceleration)
    assert_same(one, rh.forward(m, cols, backend="numpy"))


def test_unknown_backend():
    with pytest.raises(rh.InputError, match="backend"):
        rh.forward(rh.load_machine("paper-2016"), {"l_Y": 2100.0, "l_S": 1.0, "H": 0.0}, backend="gpu")


@settings(max_examples=50, deadline=None)
@given(machines())
def test_kernel_at_the_stroke_ends_and_across_the_branch(m):
    """Near the singular ends (K3 / A = +-(1 - 1e-9)) poses still agree to 1e-12; rates, which divide by b1,
    to round-off amplified by the conditioning 1 / ratio^2 (ratio = |b1| / (|d_xy| |r3_xy|) ~ 4.5e-5 here)."""
    x = 1 - 1e-9
    cols = {"l_Y": l_Y_at(m, np.array([-x, x, 0.0])), "l_Y_dot": 1.0, "l_S": 10.0, "theta1": 0.5}
    ratio = np.sqrt(1 - x**2)
    assert_same(rh.forward(m, cols), rh.forward(m, cols, backend="numpy"), rtol_rates=1e-13 / ratio**2)


def test_numba_without_a_writable_cache_compiles_without_it(monkeypatch):
    import numba

    from roadheader import compiled

    calls = []
    real = numba.njit

    def njit(*args, cache=False, **kw):
        calls.append(cache)
        if cache:
            raise RuntimeError("cannot cache function 'f': no locator available for file '/ro/kernel.py'")
        return real(*args, **kw)

    monkeypatch.setattr(numba, "njit", njit)
    f = compiled.jit()(lambda x: x + 1)
    assert calls == [True, False] and f(1) == 2
