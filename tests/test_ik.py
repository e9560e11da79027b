"""Inverse kinematics: forward(inverse(p)) = p, rate IK against finite differences, limit errors."""


import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
import roadheader as rh
from samples import with_picks
from roadheader.planning.workspace import face_view, head_centre
from strategies import machines, states
from roadheader.kinematics.inverse import Point, UnreachableTargetError, face_inverse, inverse, pick_point


PAPER = rh.load_machine("paper-2016")


LIMITED = rh.load_machine("transverse-72")


def o3_machine(m):
    """The same machine with one 'pick' at O3, so that forward gives O3."""
    return with_picks(m, np.zeros((1, 3)), ("O3",))


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_forward_of_inverse_is_identity(data):
    """Random reachable targets (made by forward from random states) on random geometries, O3 or a pick."""
    m = data.draw(machines())
    cols = {k: np.array([v]) for k, v in data.draw(states(m)).items()}
    cols["theta1"] = np.array([data.draw(st.floats(-1.2, 1.2))])  # the head ahead of the slew axis
    cols["l_S"] = np.array([data.draw(st.floats(0, 1000))])
    use_pick = data.draw(st.booleans())
    point = pick_point(m, m.pick_names[0], float(cols["theta3"][0])) if use_pick else None
    target_machine = m if use_pick else o3_machine(m)
    res = rh.forward(target_machine, cols, backend="numpy")
    p = res.picks.position[:, 0]
    # The IK's documented roots: the head ahead of the slew axis (w_x > 0) and O7 ahead of the pivot.
    c = point.offset(m) if point else m.geometry.r2
    theta1 = float(cols["theta1"][0])
    w_x = np.cos(theta1) * p[0, 0] - np.sin(theta1) * p[0, 2]
    assume(w_x > 1.0 and m.geometry.l_J + cols["l_S"][0] + c[0] > 1.0)
    ik = inverse(m, p, point=point)
    back = rh.forward(target_machine, {**ik.states(), "theta3": cols["theta3"]}, backend="numpy").picks.position[:, 0]
    np.testing.assert_allclose(back, p, atol=1e-9)
    np.testing.assert_allclose(ik.l_Y, cols["l_Y"], rtol=1e-10)


def test_rate_ik_against_finite_differences():
    """Targets moving on p(t) = p0 + v t + a t^2 / 2: IK rates and accelerations vs central differences of the
    IK strokes, errors falling as h^2."""
    p0, v, a = np.array([4300.0, 1800.0, -900.0]), np.array([20.0, -15.0, 30.0]), np.array([3.0, 2.0, -4.0])
    ik0 = inverse(PAPER, p0[None], v[None], a[None])
    errs = []
    for h in (0.2, 0.1, 0.05):
        t = np.array([-h, 0.0, h])
        s = inverse(PAPER, p0 + v * t[:, None] + a * t[:, None] ** 2 / 2)
        e = []
        for q, qd, qdd in (("H", "H_dot", "H_ddot"), ("l_Y", "l_Y_dot", "l_Y_ddot"), ("l_S", "l_S_dot", "l_S_ddot")):
            x = getattr(s, q)
            e.append(abs((x[2] - x[0]) / (2 * h) - getattr(ik0, qd)[0]))
            e.append(abs((x[2] - 2 * x[1] + x[0]) / h**2 - getattr(ik0, qdd)[0]))
        errs.append(np.array(e))
    assert np.all(errs[0] < 1e-3)
    assert np.all((errs[2] <= errs[1] / 3 + 1e-9) & (errs[1] <= errs[0] / 3 + 1e-9)), errs


def test_rate_ik_reproduces_forward_rates():
    st_ = {"H": [100.0], "H_dot": [5.0], "H_ddot": [0.5], "l_Y": [2150.0], "l_Y_dot": [3.0], "l_Y_ddot": [0.2],
           "l_S": [1600.0], "l_S_dot": [4.0], "l_S_ddot": [-0.3]}
    res = rh.forward(o3_machine(PAPER), st_)
    ik = inverse(PAPER, res.picks.position[:, 0], res.picks.velocity[:, 0], res.picks.acceleration[:, 0])
    for k, v in st_.items():
        np.testing.assert_allclose(getattr(ik, k), v, rtol=1e-9, atol=1e-9, err_msg=k)
    assert 1 < ik.cond[0] < 1e3


def test_condition_number_grows_at_the_singular_end():
    lo, hi = rh.reachable_interval(PAPER.geometry)
    conds = []
    for l_Y in (2200.0, hi - 1.0, hi - 1e-4):
        res = rh.forward(o3_machine(PAPER), {"H": [0.0], "l_Y": [l_Y], "l_S": [1600.0]})
        conds.append(inverse(PAPER, res.picks.position[:, 0], np.zeros((1, 3))).cond[0])
    assert conds[0] < conds[1] < conds[2] and conds[2] > 1e3


def test_limits_name_the_actuator_and_the_nearest_point():
    o3 = head_centre(LIMITED, [0.0], [2200.0], [2500.0])  # sleeve beyond limits.l_S = [1400, 2000]
    with pytest.raises(UnreachableTargetError) as info:
        inverse(LIMITED, o3)
    err = info.value
    assert err.actuator == "l_S" and "limits.l_S = [1400, 2000]" in str(err) and "nearest reachable point" in str(err)
    ik = inverse(LIMITED, err.nearest[None])
    assert ik.l_S[0] == pytest.approx(2000.0)


def test_out_of_reach_and_nan_mode():
    # 165 mm off the boom line at the pivot: closer to the pivot than r2_y allows, out of the boom's reach
    targets = np.array([[1270.0, 100.0, 0.0], [4300.0, 1800.0, -900.0], [np.nan, 0, 0]])
    with pytest.raises(UnreachableTargetError, match="out of the boom's reach"):
        inverse(PAPER, targets[:1])
    res = inverse(PAPER, targets, errors="nan")
    assert res.bad.tolist() == [True, False, True]
    assert np.isfinite(res.H[1]) and np.isnan(res.H[0]) and np.isnan(res.H[2])


def test_other_assembly_mode_is_unreachable():
    # A point far below: needs theta2 beyond the branch's range (-78.5 deg at the lower singular end).
    with pytest.raises(UnreachableTargetError, match="other assembly mode"):
        inverse(PAPER, [[600.0, -3800.0, 0.0]])


def test_unknown_pick():
    with pytest.raises(rh.InputError, match="no pick named 'nope'"):
        pick_point(PAPER, "nope")


@settings(max_examples=50, deadline=None)
@given(st.floats(-1.0, 1.0), st.floats(1700, 2250), st.floats(1400, 2000), st.floats(-0.3, 0.3))
def test_face_inverse_round_trip(theta1, l_Y, l_S, heading):
    p = head_centre(LIMITED, [theta1 * LIMITED.geometry.pinion_radius], [l_Y], [l_S])
    u, v = face_view(p, heading)[0]
    t1, t2, lY = face_inverse(LIMITED, u, v, l_S, heading=heading)
    assert lY == pytest.approx(l_Y, rel=1e-10)
    back = face_view(head_centre(LIMITED, [t1 * LIMITED.geometry.pinion_radius], [lY], [l_S]), heading)[0]
    np.testing.assert_allclose(back, [u, v], atol=1e-8)


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_rate_ik_against_finite_differences_on_random_geometries(data):
    """On random geometries: O3 moves on its Taylor polynomial (from forward at a random state); the IK's rates
    and accelerations at t = 0 match central differences of the IK strokes at t = +-h, errors falling as h^2."""
    m = data.draw(machines(n_picks=st.just(1)))
    s = data.draw(states(m, x_max=0.9))
    s["theta1"] = data.draw(st.floats(-1.0, 1.0))
    o3m = o3_machine(m)
    res = rh.forward(o3m, {k: [v] for k, v in s.items()}, backend="numpy")
    p0, v0, a0 = res.picks.position[0, 0], res.picks.velocity[0, 0], res.picks.acceleration[0, 0]
    c = m.geometry.r2
    w_x = np.cos(s["theta1"]) * p0[0] - np.sin(s["theta1"]) * p0[2]
    assume(w_x > 1.0 and m.geometry.l_J + s["l_S"] + c[0] > 1.0)
    ik0 = inverse(m, p0[None], v0[None], a0[None])
    assume(ik0.cond[0] < 1e4)
    errs = []
    for h in (0.04, 0.02):
        t = np.array([-h, 0.0, h])[:, None]
        ik = inverse(m, p0 + v0 * t + a0 * t**2 / 2)
        e = []
        for q in ("H", "l_Y", "l_S"):
            x = getattr(ik, q)
            e.append(abs((x[2] - x[0]) / (2 * h) - getattr(ik0, q + "_dot")[0]))
            e.append(abs((x[2] - 2 * x[1] + x[0]) / h**2 - getattr(ik0, q + "_ddot")[0]))
        errs.append(np.array(e))
    scale = 1e-9 * (1 + np.abs([getattr(ik0, q + d)[0] for q in ("H", "l_Y", "l_S") for d in ("_dot", "_ddot")]))
    floor = 1e-6  # float64 second differences of strokes of ~1e3 mm at h = 0.02 s
    assert np.all(errs[1] <= errs[0] / 3 + floor + scale), errs


def test_ik_condition_number_without_velocities():
    res = rh.inverse(LIMITED, [[4300.0, 1800.0, -900.0]])
    assert np.isfinite(res.cond).all() and res.cond[0] > 1


def test_face_inverse_keeps_to_the_branch():
    m = PAPER.replace(geometry=PAPER.geometry.replace(theta2_guess=3.0))  # the other assembly mode
    theta1, theta2, l_Y = face_inverse(m, [0.0], [1500.0], [1600.0])
    assert np.isnan(theta2).all() and np.isnan(l_Y).all()
    theta1, theta2, l_Y = face_inverse(PAPER, [0.0], [1500.0], [1600.0])
    assert np.isfinite(theta2).all()


def test_ik_singular_jacobian_is_a_row_error():
    from roadheader.kinematics.inverse import Point

    lo, hi = rh.reachable_interval(PAPER.geometry)
    state = {"H": [0.0], "l_Y": [hi], "l_S": [1600.0]}
    o3 = rh.forward(o3_machine(PAPER), state, errors="nan").picks.position[0]
    with pytest.raises(rh.SingularPoseError, match="singular pose"):
        rh.inverse(PAPER, o3, [[1.0, 0.0, 0.0]], point=Point(np.zeros(3)))


def test_ik_command_keep_going_rows_are_nan_in_every_column(capsys, tmp_path):
    from test_cli import read, run, write_states

    targets = write_states(tmp_path, "x,y,z,vx,vy,vz\n4300,1800,-900,1,2,3\n9000,0,0,1,2,3\n4300,1800,-900,,2,3\n",
                           name="t.csv")
    out = tmp_path / "o.csv"
    code, _, err = run(capsys, "ik", "-m", "transverse-72", "--targets", str(targets), "--out", str(out), "--keep-going")
    assert code == 0 and "2 of 3 targets" in err
    header, rows = read(out)
    for k in ("H", "H_dot", "l_Y_dot", "l_S_ddot", "cond"):
        col = [r[header.index(k)] for r in rows]
        assert col[0] != "nan" and col[1] == "nan" and col[2] == "nan", k


def test_ik_command_refuses_huge_target_rates_and_empty_target_cells(capsys, tmp_path):
    from test_cli import assert_clean_error, run, write_states

    for text in ("x,y,z,vx,vy,vz\n4300,1800,-900,0,Infinity,0\n", "x,y,z\n4300,,-900\n"):
        targets = write_states(tmp_path, text, name="t.csv")
        code, _, err = run(capsys, "ik", "-m", "transverse-72", "--targets", str(targets), "--out", str(tmp_path / "o.csv"))
        assert_clean_error(code, err, "row 1 (line 2)")
        assert not (tmp_path / "o.csv").exists()


def test_ik_command_refuses_partial_target_triples(capsys, tmp_path):
    from test_cli import assert_clean_error, run, write_states

    targets = write_states(tmp_path, "x,y,z,ax,ay\n4300,1800,-900,0,0\n", name="t.csv")
    code, _, err = run(capsys, "ik", "-m", "transverse-72", "--targets", str(targets), "--out", str(tmp_path / "o.csv"))
    assert_clean_error(code, err, "columns ax, ay given without az")


def test_ik_command_output_path_with_a_trailing_slash_is_an_error(capsys, tmp_path):
    from test_cli import run, write_states

    targets = write_states(tmp_path, "x,y,z\n4300,1800,-900\n", name="t.csv")
    code, _, err = run(capsys, "ik", "-m", "transverse-72", "--targets", str(targets), "--out", str(tmp_path) + "/sub/")
    assert code == 2 and err.startswith("error: ")


MALFORMED_POINTS = st.one_of(
    st.text(max_size=4), st.floats(), st.lists(st.floats(), max_size=4), st.none().map(lambda _: object()),
    st.builds(lambda r1, t: (r1, t), st.lists(st.floats(), max_size=4), st.floats()))


@settings(max_examples=100, deadline=None)
@given(point=MALFORMED_POINTS)
def test_a_malformed_point_is_an_input_error(point):
    for call in (lambda: inverse(LIMITED, [[3000.0, 0.0, 0.0]], point=point),
                 lambda: face_inverse(LIMITED, 0.0, 0.0, 1600.0, point=point)):
        with pytest.raises(rh.InputError, match="point"):
            call()


@settings(max_examples=100, deadline=None)
@given(r1=st.lists(st.one_of(st.floats(), st.sampled_from([1e300, -1e7, 5e-324])), min_size=0, max_size=4),
       theta3=st.one_of(st.floats(), st.floats(-10, 10)))
def test_points_are_checked_when_made(r1, theta3):
    """Point(r1, theta3): three finite coordinates within MAX_LENGTH and a finite bounded angle, or InputError;
    a valid point is driven to a target (or its row error)."""
    try:
        p = Point(r1, theta3)
    except rh.InputError as exc:
        assert "\n" not in str(exc)
        return
    assert p.r1.shape == (3,) and not p.r1.flags.writeable
    try:
        res = inverse(LIMITED, [[3000.0, 200.0, 0.0]], point=p, errors="nan")
    except rh.RoadheaderError:
        return
    assert res.bad[0] or np.isfinite(res.l_Y[0])
