"""The forward-kinematics API: shapes, frame conventions, slew forms, limits, row-level errors."""


import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
import roadheader as rh
from samples import with_picks
from roadheader.model.machine import Limits
from roadheader.motion.profiles import ConstantRate
from roadheader.motion.simulation import iter_chunks
from roadheader.model.rotations import Ry, Rz, apply
from strategies import l_Y_at, machines, states


PAPER = rh.load_machine("paper-2016")


def test_shapes():
    m = with_picks(PAPER, [[79.0, 591, 515], [0, 600, 0], [1, 2, 3]], ("a", "b", "c"))
    n = 7
    res = rh.forward(m, {"l_Y": np.linspace(2096, 2200, n), "l_S": 1538.0, "H": np.zeros(n), "omega3": 2.1})
    assert res["theta2"].shape == (n,) and res["omega4"].shape == (n,)
    for k in ("x", "vy", "az", "speed"):
        assert res[k].shape == (n, 3)
    assert res.picks.position.shape == (n, 3, 3)
    with pytest.raises(KeyError, match="valid"):
        res["bogus"]


@settings(max_examples=100, deadline=None)
@given(st.data())
def test_frame_conventions(data):
    """The pose is the chain R1 (l_Z e1 + R2 ((l_J + l_S) e1 + r2 + R3 r1)), checked by its invariants."""
    m = data.draw(machines())
    s = data.draw(states(m))
    g = m.geometry
    res = rh.forward(m, {k: [v] for k, v in s.items()})
    p = res.picks.position[0]
    # The slew turns about the vertical y axis through O1: height and horizontal distance are kept.
    zero = rh.forward(m, {**{k: [v] for k, v in s.items()}, "theta1": [0.0]}).picks.position[0]
    np.testing.assert_allclose(p, apply(Ry(s["theta1"]), zero), atol=1e-9)
    # The head turns about its own z axis through O3: each pick keeps its distance from O3.
    theta2 = res["theta2"][0]
    o3 = apply(Ry(s["theta1"]), g.l_Z * np.eye(3)[0] + apply(Rz(theta2), (g.l_J + s["l_S"]) * np.eye(3)[0] + g.r2))
    np.testing.assert_allclose(np.linalg.norm(p - o3, axis=-1), np.linalg.norm(m.r1, axis=-1), rtol=1e-12, atol=1e-9)
    # The head axis is the boom's z, which the slew turns and the boom pitch leaves alone.
    axis = apply(Ry(s["theta1"]), [0.0, 0.0, 1.0])
    np.testing.assert_allclose((p - o3) @ axis, m.r1[:, 2], atol=1e-9)


def test_zero_pose_is_a_plain_sum():
    """At theta1 = theta2 = theta3 = 0 all frames coincide: r = (l_Z + l_J + l_S) e1 + r2 + r1."""
    g = PAPER.geometry
    l_Y0 = float(np.linalg.norm(g.loop.d + g.r3))  # the cylinder length at theta2 = 0
    res = rh.forward(PAPER, {"l_Y": [l_Y0], "l_S": [1000.0], "theta1": [0.0]})
    assert abs(res["theta2"][0]) < 1e-12
    np.testing.assert_allclose(res.picks.position[0, 0], [1270 + 696 + 1000 + 1360 + 79, 165 + 591, 515], atol=1e-9)


def test_slew_by_rack_equals_slew_by_angle():
    rho = PAPER.geometry.pinion_radius
    base = {"l_Y": [2100.0, 2150.0], "l_S": [1538.0, 1600.0], "omega3": [2.1, 2.1]}
    a = rh.forward(PAPER, {**base, "H": [100.0, -300.0], "H_dot": [5.0, 1.0], "H_ddot": [1.0, 0.0]})
    b = rh.forward(PAPER, {**base, "theta1": [100 / rho, -300 / rho], "omega1": [5 / rho, 1 / rho],
                           "alpha1": [1 / rho, 0.0]})
    for k in ("x", "vz", "az", "theta1", "omega1"):
        np.testing.assert_allclose(a[k], b[k], rtol=1e-15)


def test_theta1_is_reported_in_minus_pi_pi():
    res = rh.forward(PAPER, {"l_Y": [2100.0], "l_S": [1538.0], "H": [1500.0 * 4.0]})
    assert res["theta1"][0] == pytest.approx(4.0 - 2 * np.pi)


@pytest.mark.parametrize("states, message", [
    ({"l_Y": [1.0], "l_S": [1.0]}, "missing required"),
    ({"l_Y": [1.0], "l_S": [1.0], "H": [0.0], "theta1": [0.0]}, "not both"),
    ({"l_Y": [1.0], "l_S": [1.0], "H": [0.0], "omega1": [0.0]}, "not both"),
    ({"l_Y": [1.0, 2.0], "l_S": [1.0, 2.0, 3.0], "H": 0.0}, "different lengths"),
    ({"l_Y": [1.0], "l_S": [1.0], "H": [0.0], "ly": [0.0]}, "unknown state name"),
    ({"l_Y": [[1.0]], "l_S": [1.0], "H": [0.0]}, "1-D"),
])
def test_bad_state_mappings(states, message):
    with pytest.raises(rh.InputError, match=message):
        rh.forward(PAPER, states)


def test_raise_mode_reports_the_earliest_bad_row():
    lo, hi = rh.reachable_interval(PAPER.geometry)
    with pytest.raises(rh.RowError) as info:
        rh.forward(PAPER, {"l_Y": [2100.0, 2100.0, hi + 5], "l_S": [1538.0, np.nan, 1538.0], "H": [0.0, 0.0, 0.0]})
    assert isinstance(info.value, rh.NonFiniteError) and info.value.index == 1 and info.value.key == "l_S"


def test_nan_mode_blanks_only_what_depends_on_the_bad_value():
    lo, hi = rh.reachable_interval(PAPER.geometry)
    res = rh.forward(PAPER, {
        "l_Y": [2100.0, hi + 5, 2100.0, 2100.0], "l_Y_dot": [1.0, 1.0, 1.0, np.nan],
        "l_S": [1538.0, 1538.0, np.nan, 1538.0], "H": [0.0, 0.0, 0.0, 0.0]}, errors="nan")
    assert res.bad.tolist() == [False, True, True, True]
    assert np.isfinite(res["x"][0]).all()
    assert np.isnan(res["theta2"][1]) and np.isnan(res["x"][1]).all() and np.isfinite(res["theta1"][1])
    assert np.isfinite(res["theta2"][2]) and np.isnan(res["x"][2]).all()  # the sleeve does not move the boom
    assert np.isfinite(res["x"][3]).all() and np.isnan(res["omega2"][3]) and np.isnan(res["vx"][3]).all()
    kinds = {type(err) for _, err in res.issues}
    assert kinds == {rh.UnreachableError, rh.NonFiniteError}


def test_limits():
    m = PAPER.replace(limits=Limits(l_Y=(2000.0, 2300.0), l_S=(1500.0, 2000.0), H=(-750.0, 750.0)))
    ok = {"l_Y": [2100.0], "l_S": [1538.0], "H": [0.0]}
    rh.forward(m, ok)
    for key, value, unit in (("l_Y", 2350.0, "mm"), ("l_S", 1400.0, "mm"), ("H", 800.0, "mm")):
        with pytest.raises(rh.LimitError) as info:
            rh.forward(m, {**ok, key: [value]})
        assert info.value.key == key and f"limits.{key}" in str(info.value) and unit in str(info.value)
    # H limits also bound a slew given as theta1 (H = rho theta1)
    with pytest.raises(rh.LimitError, match="H = 900 mm"):
        rh.forward(m, {"l_Y": [2100.0], "l_S": [1538.0], "theta1": [0.6]})
    res = rh.forward(m, {**ok, "l_S": [1400.0, 1538.0], "l_Y": [2100.0, 2100.0], "H": [0.0, 0.0]}, errors="nan")
    assert res.bad.tolist() == [True, False] and np.isnan(res["x"][0]).all() and np.isfinite(res["theta2"][0])


@settings(max_examples=30, deadline=None)
@given(machines(), st.integers(1, 9))
def test_chunked_simulation_equals_unsplit(m, chunk):
    """A run evaluated in chunks of any size gives bit-identical results."""
    c = rh.Scenario("c", 1.0, 0.1, {"theta1": ConstantRate(rate=0.1), "l_Y": ConstantRate(float(l_Y_at(m, 0.3))),
                                    "l_S": ConstantRate(100.0, 10.0), "theta3": ConstantRate(rate=2.0)})
    whole = rh.simulate(m, c)
    parts = list(iter_chunks(m, c, chunk_states=chunk))
    assert [p.t.size for p in parts[:-1]] == [chunk] * (len(parts) - 1)
    np.testing.assert_array_equal(np.concatenate([p.t for p in parts]), whole.t)
    for get in (lambda r: r.picks.acceleration, lambda r: r["theta4"], lambda r: r["vz"]):
        np.testing.assert_array_equal(np.concatenate([get(p.result) for p in parts]), get(whole.result))


def test_simulation_error_names_the_time():
    s = rh.load_scenario("paper-2016")
    tight = PAPER.replace(limits=Limits(l_Y=(2000.0, 2200.0)))
    with pytest.raises(rh.LimitError) as info:
        rh.simulate(tight, s)
    assert "at t = " in str(info.value) and info.value.index > 0


@pytest.mark.parametrize("make, what", [
    (lambda n, p: rh.PickMotion(*(np.empty((2, p, 3)) for _ in range(3))), "shape (1000, 1, 3)"),
    (lambda n, p: rh.PickMotion(*(np.empty((n, p, 3), dtype=np.float32) for _ in range(3))), "float32"),
    (lambda n, p: rh.PickMotion(*(np.empty((n, p, 3), order="F") for _ in range(3))), "C-contiguous"),
    (lambda n, p: (np.empty((n, p, 3)),) * 3, "PickMotion"),
])
def test_forward_checks_its_out_buffers(make, what):
    n = 1000
    states = {"H": np.zeros(n), "l_Y": np.full(n, 2100.0), "l_S": np.full(n, 1538.0)}
    with pytest.raises(rh.InputError, match="out") as info:
        rh.forward(PAPER, states, out=make(n, PAPER.n_picks))
    assert what in str(info.value) or what == "C-contiguous"
    good = rh.PickMotion(*(np.empty((n, 1, 3)) for _ in range(3)))
    assert rh.forward(PAPER, states, out=good).picks.position is good.position


def test_forward_l_Y_zero_is_unreachable_in_the_kernel():
    for l_Y in (0.0, -0.0):
        with pytest.raises(rh.UnreachableError):
            rh.forward(PAPER, {"H": [0.0], "l_Y": [l_Y], "l_S": [1538.0], "l_Y_dot": [1.0]})


def test_two_threads_calling_forward_at_once_get_the_sequential_results():
    """Concurrent calls (as Dask's threads make them) give the results of sequential ones."""
    import threading

    t72 = rh.load_machine("transverse-72")
    n = 4000
    t = np.linspace(0, 40, n)
    states = [{"H": 20 * t + k, "l_Y": 2100 + 3 * t, "l_S": np.full(n, 1600.0), "theta3": 2.1 * t,
               "omega3": np.full(n, 2.1), "H_dot": np.full(n, 30.0)} for k in range(2)]
    expected = [rh.forward(t72, s).picks.acceleration for s in states]
    results, errors = [None, None], []

    def work(k):
        try:
            for _ in range(5):
                results[k] = rh.forward(t72, states[k], threads=2).picks.acceleration
        except Exception as exc:  # noqa: BLE001 -- reported below
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors
    for k in range(2):
        np.testing.assert_array_equal(results[k], expected[k])


T72 = rh.load_machine("transverse-72")


STATE = np.array([0.1, 0.2, 0.3, 2100.0, 5.0, 1.0, 1600.0, 3.0, 1.0, 0.3, 2.0, 0.5])


#: Anything a user might assign or pass: arrays of every shape and dtype, lists, scalars, strings, None.
JUNK = st.one_of(
    st.tuples(st.lists(st.integers(0, 30), min_size=0, max_size=3),
              st.sampled_from([np.float64, np.float32, np.int8, np.longdouble, np.complex128, bool])).map(
        lambda t: np.ones(t[0], dtype=t[1])),
    st.lists(st.floats(allow_nan=False), max_size=5), st.floats(), st.integers(), st.text(max_size=3), st.none())


def _reference(machine, state):
    return rh.forward(machine, dict(zip(rh.STATE_ORDER, state[:, None])), backend="numpy")


@settings(max_examples=150, deadline=None)
@given(name=st.sampled_from(["states", "position", "velocity", "acceleration", "links", "loop", "flags", "model",
                             "n_states", "_serial", "_parallel", "picks", "other"]),
       value=JUNK, reshape=st.booleans(), threads=st.sampled_from([1, 2]))
def test_data_buffers_cannot_be_replaced(name, value, reshape, threads):
    """Assigning any attribute of Data is an InputError and changes nothing; an array reshaped in place leaves
    the kernel on its own views: the next call still gives the NumPy chain's answer, in bounds."""
    model = rh.Model(T72)
    data = model.create_data(2)
    data.states[:] = STATE[:, None]
    with pytest.raises(rh.InputError):
        setattr(data, name, value)
    with pytest.raises(rh.InputError):
        delattr(data, "states")
    if reshape:
        data.states.shape = (24,)                   # the public array only; the kernel's view keeps (12, 2)
        data.position.shape = (-1,)
    rh.forward_kinematics(model, data, threads=threads)
    ref = _reference(T72, STATE)
    np.testing.assert_allclose(data.velocity.reshape(2, -1, 3)[1], ref.picks.velocity[0], rtol=1e-9, atol=1e-6)


@settings(max_examples=60, deadline=None)
@given(name=st.sampled_from(["machine", "geo", "r1", "r1_flat", "state_range", "other"]), value=JUNK)
def test_model_attributes_cannot_be_replaced(name, value):
    model = rh.Model(T72)
    with pytest.raises(rh.InputError):
        setattr(model, name, value)
    assert model.geo.shape[0] > 30 and model.r1.shape == (T72.n_picks, 3)


@pytest.mark.parametrize("threads", [None, "1", 0, -1, 1.5, [1], "two"])
def test_forward_kinematics_threads_are_checked(threads):
    model = rh.Model(T72)
    data = model.create_data(1)
    data.states[:, 0] = STATE
    with pytest.raises(rh.InputError, match="threads"):
        rh.forward_kinematics(model, data, threads=threads)


@settings(max_examples=100, deadline=None)
@given(values=JUNK, slew=st.sampled_from(["theta1", "H", "x"]), backend=st.sampled_from(["compiled", "numpy"]))
def test_states_objects_are_checked(values, slew, backend):
    """A States of any array is a result or an InputError: never read out of bounds, never a numba TypingError."""
    try:
        s = rh.States(values, slew)
    except rh.InputError:
        return
    try:
        rh.forward(T72, s, backend=backend, errors="nan")
    except rh.RoadheaderError as exc:
        assert "\n" not in str(exc)


@pytest.mark.parametrize("solver", ["closed-form", "newton"])
def test_longdouble_states_with_either_solver(solver):
    """np.longdouble states: Newton runs in their precision and the kernel in float64 (no TypingError)."""
    s = {"H": np.longdouble([0.0, 10.0]), "l_Y": np.longdouble([2100.0, 2150.0]), "l_S": np.longdouble(1600.0)}
    fast, slow = rh.forward(T72, s, solver=solver), rh.forward(T72, s, solver=solver, backend="numpy")
    np.testing.assert_allclose(fast["theta2"], np.asarray(slow["theta2"], dtype=float), rtol=1e-12)
