"""Sections, the workspace envelope and coverage, and the cutting-path planner."""

import dataclasses
import tomllib
from importlib import resources

import numpy as np
import pytest
import shapely

import roadheader as rh
from roadheader.planning.fit import Fit, achievable
from roadheader.planning.plan import _finish, _worst_clearance, plan_areas, plan_section, sync_move
from roadheader.planning.section import Section, polygon, trapezoid
from roadheader.planning.timing import path_moves
from roadheader.planning.section import arch
from roadheader.io.loaders import load_section
from roadheader.io.schemas.machine import machine_from_file_data
from roadheader.io.schemas.section import section_from_file_data
from roadheader.model import Limits
from roadheader.motion.source import actuator_states
from roadheader.planning.workspace import envelope, face_view, head_centre, outlines, section_coverage

LIMITED = rh.load_machine("transverse-72")


def section(profile, placement=None, plan=None):
    return section_from_file_data({"name": "s", "profile": profile, "placement": placement or {},
                                   "plan": plan or {}}, "test.toml")


def test_shapes():
    assert section({"shape": "rectangle", "width": 4.0, "height": 3.0}).outline.area == pytest.approx(12.0)
    assert section({"shape": "trapezoid", "bottom_width": 4.0, "top_width": 2.0, "height": 3.0}).outline.area == 9.0
    semi = arch(4000.0, 1000.0, 2000.0)  # semicircle of radius 2 m on 1 m walls
    assert semi.area == pytest.approx(4e6 + np.pi * 2000**2 / 2, rel=1e-3)
    seg = arch(4000.0, 1000.0, 500.0)
    assert seg.bounds[3] == pytest.approx(1500.0) and seg.area < semi.area
    poly = section({"shape": "polygon", "points": [[-1, 0], [1, 0], [0, 2]]})
    assert poly.outline.area == pytest.approx(2.0)


def test_polygon_from_file(tmp_path):
    (tmp_path / "o.csv").write_text("u,v\n-2000,0\n2000,0\n2000,3000\n-2000,3000\n")
    (tmp_path / "s.toml").write_text('name = "p"\n[profile]\nshape = "polygon"\nfile = "o.csv"\n')
    assert load_section(tmp_path / "s.toml").outline.area == pytest.approx(12e6)
    (tmp_path / "o.csv").write_text("u,v\n-2000,0\n2000,x\n")
    with pytest.raises(rh.InputError, match="row 2 .* is not two numbers"):
        load_section(tmp_path / "s.toml")


@pytest.mark.parametrize("profile, message", [
    ({"shape": "rectangle", "width": 4.0}, "a rectangle needs width, height; missing height"),
    ({"shape": "rectangle", "width": 4.0, "height": 3.0, "rise": 1.0}, "does not take rise"),
    ({"shape": "arch", "width": 4.0, "wall_height": 1.0, "rise": 3.0}, "exceeds half the width"),
    ({"shape": "arch", "width": 4000.0, "wall_height": 1.0, "rise": 1e-300}, "arch rise 1e-300 mm is too small"),
    ({"shape": "polygon", "points": [[0, 0], [1, 1], [1, 0], [0, 1]]}, "not a simple closed outline"),
    ({"shape": "circle", "width": 1.0}, "profile.shape"),
    ({"shape": "rectangle", "width": -4.0, "height": 3.0}, "profile.width: width = -4 is outside (0, 1e+06]"),
])
def test_bad_sections(profile, message):
    with pytest.raises(rh.InputError) as info:
        section(profile)
    assert message in str(info.value) and "test.toml" in str(info.value)


def test_workspace_needs_limits():
    with pytest.raises(rh.InputError, match=r"add \[limits\] with H \(or theta1\), l_Y, l_S"):
        envelope(rh.load_machine("paper-2016"))


def test_section_inside_the_envelope_is_fully_covered():
    cov = section_coverage(LIMITED, load_section("rect-4.5x3.5"))
    assert cov.summary()["reached_fraction"] == pytest.approx(1.0, abs=1e-3)
    assert cov.floor == pytest.approx(envelope(LIMITED, l_S=2000.0).bounds[1])   # where plan puts it: full extension


def cylinder_machine():
    """Two cylindrical heads (z 100..700 and mirror, radius 600), the slew and sleeve all but fixed: the face-view
    envelope is exactly two rectangles 600 wide, from the lowest to the highest O3 height, +-600."""
    text = (resources.files("roadheader.io") / "presets" / "transverse-72.machine.toml").read_text()
    text = text[:text.index("[cutting_head]")] + (
        '[cutting_head]\nstarts = 3\npicks_per_line = 12\nlead = 1800.0\nmirror = true\n'
        '[[cutting_head.profile]]\nshape = "cylinder"\nz = [100.0, 700.0]\nradius = 600.0\n')
    m = machine_from_file_data(tomllib.loads(text), "cylinder")
    return m.replace(limits=Limits(H=(-1e-6, 1e-6), l_Y=(1800.0, 2200.0), l_S=(1600.0, 1600.0 + 1e-6)))


def test_uncut_area_of_an_oversized_rectangle_is_exact_to_one_percent():
    m = cylinder_machine()
    heights = head_centre(m, [0.0, 0.0], [1800.0, 2200.0], [1600.0, 1600.0])[:, 1]
    # picks sit at the midpoints of 12 parts of [100, 700]: the outermost tip circles are at 125 and 675
    z_in, z_out = 125.0, 675.0
    exact_env = 2 * (z_out - z_in) * (heights[1] - heights[0] + 1200.0)
    floor = heights[0] - 600.0
    sec = section({"shape": "rectangle", "width": 2000.0, "height": heights[1] - heights[0] + 1700.0},
                  placement={"floor": floor})
    cov = section_coverage(m, sec)
    exact_uncut = sec.outline.area - exact_env
    assert cov.uncovered.area == pytest.approx(exact_uncut, rel=0.01)
    assert cov.covered.area == pytest.approx(exact_env, rel=0.01)


def test_sync_move_respects_every_limit_and_binds_one():
    limits = {"H": (37.5, 3.75), "l_Y": (5.0, 0.5)}
    for strokes in ({"H": 1000.0, "l_Y": 0.0}, {"H": 10.0, "l_Y": 100.0}, {"H": -300.0, "l_Y": 40.0}):
        m = sync_move(strokes, limits)
        f, T = m.fraction, m.T
        slack = []
        for k, d in strokes.items():
            if d == 0:
                continue
            v, a = abs(d) / ((1 - f) * T), abs(d) / (f * (1 - f) * T**2)
            assert v <= limits[k][0] * (1 + 1e-9) and a <= limits[k][1] * (1 + 1e-9)
            slack.append(max(v / limits[k][0], a / limits[k][1]))
        assert max(slack) == pytest.approx(1.0, rel=1e-9)
    assert sync_move({"H": 0.0, "l_Y": 0.0}, limits).T == 0.0


def test_outline_is_the_hull_of_the_tips_by_forward_kinematics():
    """The closed-form outline (O3 + Ry(theta1) circles, pruned to the upper hull) against the hull of every
    pick tip by the full chain over a turn of theta3, per head, at random poses: same polygon to 0.01 mm."""
    rng = np.random.default_rng(3)
    n, K = 4, 720
    H, l_Y, l_S = rng.uniform(-1200, 1200, n), rng.uniform(1650, 2300, n), rng.uniform(1400, 2000, n)
    closed = outlines(LIMITED, H, l_Y, l_S, samples=K)
    res = rh.forward(LIMITED, {"H": np.repeat(H, K), "l_Y": np.repeat(l_Y, K), "l_S": np.repeat(l_S, K),
                               "theta3": np.tile(np.linspace(0, 2 * np.pi, K, endpoint=False), n)})
    tips = face_view(res.picks.position.reshape(n, K, LIMITED.n_picks, 3))
    right = LIMITED.r1[:, 2] >= 0
    for i in range(n):
        chain = shapely.union(*(shapely.convex_hull(shapely.multipoints(tips[i][:, side].reshape(-1, 2)))
                                for side in (right, ~right)))
        assert closed[i].symmetric_difference(chain).area < 0.01 * chain.length
        assert closed[i].covers(chain)                      # circumscribed


def test_clearance_of_cylindrical_heads_is_the_distance_to_the_walls():
    """Limit case: two cylindrical heads (tip circles of radius 600 mm at z = +-125..+-675) unslewed are two
    600 x 1200 mm rectangles beside O3, so in a rectangle the clearance is the distance to the nearest wall."""
    m = cylinder_machine().replace(limits=Limits(H=(-1200.0, 1200.0), l_Y=(1650.0, 2300.0), l_S=(1600.0, 1601.0)))
    lo, hi = head_centre(m, [0.0, 0.0], [1800.0, 2150.0], [1600.0, 1600.0])[:, 1]    # >= 150 mm of stroke spare
    floor, width, height = lo - 700.0, 1600.0, hi - lo + 1400.0
    fit = Fit(m, shapely.box(-width / 2, floor, width / 2, floor + height), 1600.0)
    v = np.linspace(lo, hi, 41)
    exact = np.minimum.reduce([np.full_like(v, width / 2 - 675.0), floor + height - (v + 600.0), v - 600.0 - floor])
    assert fit.clearance(np.zeros_like(v), v) == pytest.approx(exact, abs=1e-6)
    assert fit.support_height() == pytest.approx(600.0)


def test_clearance_sign_agrees_with_shapely_containment():
    """The closed-form support test against shapely on fine outline polygons, at random face positions."""
    sec = load_section("arch-5x4")
    placed = sec.placed(-2339.0)
    fit = Fit(LIMITED, placed, 1700.0)
    rng = np.random.default_rng(5)
    u, v = rng.uniform(-2500, 2500, 400), rng.uniform(-2339, 1700, 400)
    c = fit.clearance(u, v)
    ok = c > 0.05                                     # away from the tie, where polygons differ by < 0.01 mm
    bad = c < -0.05
    H, l_Y = fit.strokes(u, v)
    reach = np.isfinite(H) & (c > -1e5) & (ok | bad)
    shapes = outlines(LIMITED, H[reach], l_Y[reach], np.full(reach.sum(), 1700.0), samples=720)
    inside = shapely.covers(placed, shapes)
    limits_ok = (np.abs(H[reach]) <= 1200) & (l_Y[reach] >= 1650) & (l_Y[reach] <= 2300)
    assert np.array_equal(ok[reach], inside & limits_ok)
    assert ok.sum() > 20 and bad.sum() > 20


def test_path_move_derivatives_and_limits():
    """PathMove's rate and acceleration against central differences of its position (error falling as h^2),
    and TOPP-RA's law within the limits."""
    s = np.linspace(0, 3000, 301)
    q = {"H": 500 * np.cos(np.pi * s / 3000), "l_Y": 1700 + 100 * np.sin(np.pi * s / 3000)}
    limits = {"H": (37.5, 3.75), "l_Y": (5.0, 0.5)}
    moves, T = path_moves(q, s, limits, t_start=2.0)
    t = np.linspace(2.0 + 0.01 * T, 2.0 + 0.99 * T, 997)
    for k, m in moves.items():
        x, v, a = m.evaluate(t)
        errors = []
        for h in (1e-2, 5e-3):
            xp, vp, _ = m.evaluate(t + h)
            xm, vm, _ = m.evaluate(t - h)
            errors.append(np.median(np.abs((xp - xm) / (2 * h) - v)))
            assert np.median(np.abs((vp - vm) / (2 * h) - a)) < 1e-3 * limits[k][1]
        assert errors[1] < errors[0] / 3                                        # O(h^2)
        assert np.abs(v).max() <= limits[k][0] and np.abs(a).max() <= limits[k][1]
        assert m.evaluate(np.array([0.0]))[0][0] == pytest.approx(q[k][0])
        assert m.evaluate(np.array([T + 3.0]))[0][0] == pytest.approx(q[k][-1])
        assert m.evaluate(np.array([T + 3.0]))[1][0] == 0.0


@pytest.mark.parametrize("pieces, length", [
    ([[[0, 500], [1000, 500]]], 4000.0),                      # only two points traced: once round
    ([[[1000, 0], [1000, 1000]]], 3000.0),                    # a side traced, ending at its corner
    ([[[1000, 0], [1000, 1000]], [[1000, 1000], [1000, 500]]], 3500.0),   # ... ending half-way down it
    ([[[0, 0], [1000, 0]], [[1000, 0], [1000, 1000]], [[1000, 1000], [0, 1000]], [[0, 1000], [0, 0]]], None),
])
def test_finish_is_the_shortest_walk_over_what_is_left(pieces, length):
    """On a 1 m square, against the walks worked by hand: every untraced part taken in, no longer than needed."""
    ring = shapely.LinearRing([(0, 0), (1000, 0), (1000, 1000), (0, 1000)])
    walk = _finish(ring, [("pass", np.array(p, dtype=float)) for p in pieces])
    if length is None:
        assert walk is None
        return
    assert np.hypot(*np.diff(walk, axis=0).T).sum() == pytest.approx(length, abs=10.0)
    traced = shapely.union_all([shapely.LineString(p) for p in pieces] + [shapely.LineString(walk)])
    assert traced.buffer(1.0).covers(ring)


SECTIONS = {
    "rect-4.5x3.5": load_section("rect-4.5x3.5"),
    "arch-5x4": load_section("arch-5x4"),
    "segmental": Section("segmental", arch(5000.0, 2500.0, 1200.0)),
    "trapezoid": Section("trapezoid", trapezoid(5000.0, 4000.0, 3500.0)),
    "polygon": Section("polygon", polygon([[-2300, 0], [2300, 0], [2400, 2200], [1200, 3600], [-1200, 3600],
                                           [-2400, 2200]])),
}


#: The quick loop plans the preset rectangle only; the other sections are slow (a plan takes seconds).
@pytest.fixture(scope="module", params=[k if k == "rect-4.5x3.5" else pytest.param(k, marks=pytest.mark.slow)
                                        for k in sorted(SECTIONS)])
def planned(request):
    p = plan_section(LIMITED, SECTIONS[request.param])
    return p, plan_areas(LIMITED, p)


def test_plan_never_overcuts_and_cuts_the_achievable_area(planned):
    plan, areas = planned
    s = areas.summary()
    assert _worst_clearance(plan) >= 0.0                   # at every time step of the run
    assert s["overcut_m2"] < 1e-6                         # < 1 mm^2 of polygon round-off
    assert s["cut_of_achievable"] >= 0.999
    assert s["achievable_m2"] <= s["section_m2"]


def test_plan_stays_within_the_limits_and_passes_are_level(planned):
    plan, _ = planned
    s = plan.scenario
    t = np.linspace(0, s.duration, 40001)
    act = actuator_states(s, t)
    o = plan.options
    assert np.max(np.abs(act["H_dot"])) <= o.H.rate and np.max(np.abs(act["H_ddot"])) <= o.H.accel
    assert np.max(np.abs(act["l_Y_dot"])) <= o.l_Y.rate and np.max(np.abs(act["l_Y_ddot"])) <= o.l_Y.accel
    lim = LIMITED.limits
    assert lim.H[0] <= act["H"].min() and act["H"].max() <= lim.H[1]
    assert lim.l_Y[0] <= act["l_Y"].min() and act["l_Y"].max() <= lim.l_Y[1]
    for leg in plan.legs:
        if leg.kind == "pass":
            assert np.ptp(leg.l_Y) < 1e-9                 # only the slew moves on a pass
    assert plan.duration == pytest.approx(s.duration)


@pytest.mark.slow
def test_achievable_holds_every_pose_that_fits():
    """Independent: random strokes within the limits, the fine outline polygons that fit (shapely), their
    union inside the achievable area."""
    sec = SECTIONS["rect-4.5x3.5"]
    placed = sec.placed(-2339.0)
    fit = Fit(LIMITED, placed, 1700.0)
    area = achievable(fit)
    rng = np.random.default_rng(11)
    H, l_Y = rng.uniform(-1200, 1200, 3000), rng.uniform(1650, 2300, 3000)
    shapes = outlines(LIMITED, H, l_Y, np.full(H.size, 1700.0), samples=720)
    inside = shapely.covers(placed, shapes)
    assert inside.sum() > 100
    brute = shapely.union_all(shapes[inside])
    assert brute.difference(area.buffer(0.05)).area < 1.0
    assert area.area >= brute.area


def test_overcut_tolerance_lets_the_head_cross_by_that_much():
    sec = SECTIONS["rect-4.5x3.5"]
    from roadheader.planning.plan_options import PlanOptions
    plan = plan_section(LIMITED, sec, PlanOptions(overcut_tolerance=20.0, finish=False))
    strict = plan_section(LIMITED, sec, PlanOptions(finish=False))
    assert _worst_clearance(plan) >= 0.0
    assert plan.region.area > strict.region.area
    worst = Fit(LIMITED, plan.section, plan.l_S)            # against the line itself
    t = plan.scenario.time_grid()
    act = actuator_states(plan.scenario, t)
    o3 = face_view(head_centre(LIMITED, act["H"], act["l_Y"], act["l_S"]))
    c = worst.clearance(o3[:, 0], o3[:, 1])
    assert -20.0 <= c.min() < -10.0


@pytest.mark.parametrize("plan, message", [({"dt": 5e-301}, "plan.dt: dt = 5e-301 is outside [0.0001"),
                                           ({"sample": 1e-9}, "plan.sample: sample = 1e-09 is outside [0.001")])
def test_absurd_plan_steps_are_refused_naming_the_key(plan, message):
    with pytest.raises(rh.InputError, match=message.replace("[", r"\[").replace(".", r"\.")):
        section_from_file_data({"name": "s", "profile": {"shape": "rectangle", "width": 4500.0, "height": 3500.0},
                                "plan": plan}, "s.toml")


def test_a_latin1_polygon_file_cannot_be_read(tmp_path):
    (tmp_path / "o.csv").write_bytes("u,v\n0,0\n1000,0\n0,1000\n# caf\xe9\n".encode("latin-1"))
    (tmp_path / "s.toml").write_text('name = "p"\n[profile]\nshape = "polygon"\nfile = "o.csv"\n')
    with pytest.raises(rh.InputError, match="cannot read"):
        rh.load_section(tmp_path / "s.toml")


def test_a_band_along_the_floor_into_both_corners_is_named_so_with_its_extent():
    """The head leaves a band along a rectangle's floor, thickest at its two bottom corners: the piece is "the
    floor and both its corners" with its extent (the plan called it "at the floor (around u = 0)", the
    centroid mid-floor where little is left); a small piece at a top corner stays "corner"."""
    import shapely

    from roadheader.planning.plan import PlanAreas

    section = shapely.box(-2250.0, -2500.0, 2250.0, 1000.0)
    reach = shapely.Polygon([(-2250, -1900), (-1500, -2400), (1500, -2400), (2250, -1900), (2250, 400),
                             (1800, 1000), (-2250, 1000)])
    parts = PlanAreas(section, reach, reach, 0.0, 1.0, 1.0).remainder_parts()
    (floor, area, bounds), (corner, small, cbounds) = parts
    assert floor == "floor and both its corners" and bounds == (-2250.0, -2500.0, 2250.0, -1900.0)
    assert area + small == pytest.approx(section.difference(reach).area)
    assert corner == "corner" and cbounds == (1800.0, 400.0, 2250.0, 1000.0)


@pytest.mark.parametrize("web", [30.0, 60.0, 200.0])
def test_the_band_a_shallow_web_cuts_against_the_picks_by_forward_kinematics(web):
    """The face view of what the head cuts ``web`` mm deep (the web's tip circles, swept at one pose) against the
    picks themselves over a turn of the head (forward kinematics, 0.05 deg apart): the tips deeper than the face
    ``web`` mm behind the foremost tip span the same height, ``2 sqrt(2 r web - web^2)`` for the largest tip
    radius r."""
    from roadheader.planning.workspace import cut_band, swept, web_circles
    pose = {"H": 0.0, "l_Y": 1900.0, "l_S": 1700.0}
    theta3 = np.radians(np.arange(0.0, 360.0, 0.05))
    tips = rh.forward(LIMITED, {**{k: np.full(theta3.size, v) for k, v in pose.items()}, "theta3": theta3})
    p = tips.picks.position.reshape(-1, 3)
    deep = p[p[:, 0] > p[:, 0].max() - web]
    band = swept(web_circles(LIMITED, web), *([v] for v in pose.values()), samples=720)
    low, high = band.bounds[1], band.bounds[3]
    assert high - low == pytest.approx(np.ptp(deep[:, 1]), abs=2.0)
    r = float(np.hypot(LIMITED.r1[:, 0], LIMITED.r1[:, 1]).max())
    assert high - low == pytest.approx(float(cut_band(r, web)), abs=2.0)
    assert cut_band(r, 2 * r) == 2 * r and cut_band(r, 0.0) == 0.0


@pytest.mark.slow
def test_the_pass_spacing_comes_from_the_web():
    """rect-4.5x3.5: with a 60 mm web the passes are at most 0.8 of the band the web cuts apart (not 0.8 of the
    head's diameter, which leaves a strip of rock between the bands standing), and more of them."""
    from roadheader.planning.workspace import cut_band
    section = load_section("rect-4.5x3.5")
    r = float(np.hypot(LIMITED.r1[:, 0], LIMITED.r1[:, 1]).max())
    levels = {}
    for web in (None, 60.0):
        plan = plan_section(LIMITED, section, dataclasses.replace(section.options, web=web, finish=False))
        levels[web] = np.sort([leg.points[0, 1] for leg in plan.legs if leg.kind == "pass"])
    assert np.diff(levels[None]).max() <= 0.8 * 2 * r + 1e-6
    assert np.diff(levels[60.0]).max() <= 0.8 * float(cut_band(r, 60.0)) + 1e-6
    assert len(levels[60.0]) > len(levels[None]) + 1
