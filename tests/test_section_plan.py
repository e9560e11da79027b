"""Sections, the workspace envelope and coverage, and the cutting-path planner."""

import tomllib
from importlib import resources

import numpy as np
import pytest
import shapely

import roadheader as rh
from roadheader.cutting.plan import plan_coverage, plan_section, sync_move
from roadheader.cutting.section import arch
from roadheader.io.loaders import load_section
from roadheader.io.schemas.machine import machine_from_file_data
from roadheader.io.schemas.section import section_from_file_data
from roadheader.model import Limits
from roadheader.motion.simulation import actuator_states
from roadheader.cutting.workspace import envelope, face_view, head_centre, outlines, section_coverage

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
    assert cov.summary()["covered_fraction"] == pytest.approx(1.0, abs=1e-3)
    assert cov.floor == pytest.approx(envelope(LIMITED).bounds[1])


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


@pytest.fixture(scope="module")
def rect_plan():
    p = plan_section(LIMITED, load_section("rect-4.5x3.5"))
    return p, plan_coverage(LIMITED, p)


def test_plan_passes_are_horizontal_and_within_the_limits(rect_plan):
    plan, _ = rect_plan
    s = plan.scenario
    t = s.time_grid()
    act = actuator_states(s, t)
    o = plan.options
    assert np.max(np.abs(act["H_dot"])) <= o.H.rate * (1 + 1e-9)
    assert np.max(np.abs(act["H_ddot"])) <= o.H.accel * (1 + 1e-9)
    assert np.max(np.abs(act["l_Y_dot"])) <= o.l_Y.rate * (1 + 1e-9)
    lim = LIMITED.limits
    assert lim.H[0] <= act["H"].min() and act["H"].max() <= lim.H[1]
    assert lim.l_Y[0] <= act["l_Y"].min() and act["l_Y"].max() <= lim.l_Y[1]
    o3 = face_view(head_centre(LIMITED, act["H"], act["l_Y"], act["l_S"]))
    passing = act["l_Y_dot"] == 0
    for v in plan.waypoints[::2, 1]:  # while the lift holds, O3 stays on its pass's height
        on = passing & (np.abs(o3[:, 1] - v) < 1.0)
        assert on.any() and np.ptp(o3[on, 1]) < 1e-6
    assert plan.duration == pytest.approx(s.duration)


def test_plan_covers_the_section_without_cutting_beyond_it(rect_plan):
    plan, (cut, full) = rect_plan
    s = cut.summary()
    assert s["covered_fraction"] > 0.98
    assert s["overcut_m2"] < 0.002 * s["section_m2"]
    assert full.summary()["covered_fraction"] == pytest.approx(1.0, abs=1e-3)
    # the head outline fits the section at every waypoint
    shapes = outlines(LIMITED, plan.H, plan.l_Y, np.full(len(plan.H), plan.l_S))
    assert shapely.covers(cut.section.buffer(1e-3), shapes).all()


def test_plan_errors():
    with pytest.raises(rh.InputError, match="does not fit inside the section"):
        plan_section(LIMITED, section({"shape": "rectangle", "width": 1000.0, "height": 1000.0}))
    with pytest.raises(rh.InputError, match="plan.l_S = 5000 mm is outside"):
        plan_section(LIMITED, section({"shape": "rectangle", "width": 4500.0, "height": 3500.0}, plan={"l_S": 5000.0}))
    with pytest.raises(rh.InputError, match=r"test.toml: plan.step: step = -1 is outside"):
        plan_section(LIMITED, section({"shape": "rectangle", "width": 4500.0, "height": 3500.0}, plan={"step": -1.0}))
