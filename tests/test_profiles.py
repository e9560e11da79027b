"""Motion profiles and scenarios: trapezoid phases, right-continuity, consistency of over-specified profiles."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import roadheader as rh
from roadheader.motion.profiles import ConstantRate, Trapezoid
from roadheader.motion.source import actuator_states

f = st.floats


def test_paper_strokes_are_the_model_md_ones():
    """3.75, 1 and 0.5 mm/s^2 over 10/20/10 s move 1125, 300 and 150 mm (MODEL.md)."""
    for a, stroke in ((3.75, 1125.0), (1.0, 300.0), (0.5, 150.0)):
        assert Trapezoid(0.0, a, 10, 20, 10).stroke == pytest.approx(stroke, rel=1e-15)


def test_right_continuous_at_switch_times():
    p = Trapezoid(2096.0, 0.5, 10, 20, 10)
    x, v, a = p.evaluate(np.array([0.0, 10.0, 30.0, 40.0, 50.0]))
    np.testing.assert_array_equal(a, [0.5, 0.0, -0.5, 0.0, 0.0])
    np.testing.assert_allclose(v, [0.0, 5.0, 5.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(x, [2096.0, 2121.0, 2221.0, 2246.0, 2246.0])


@given(f(-1e3, 1e3), f(-10, 10), f(0.1, 20), f(0, 20), f(0.1, 20), f(-5, 5))
def test_trapezoid_is_consistent_with_its_derivatives(start, accel, ta, tc, td, t0):
    """Position is continuous, its rate is the derivative of position, and its acceleration of the rate."""
    p = Trapezoid(start, accel, ta, tc, td, t0)
    t = np.linspace(t0 - 1, t0 + p.duration + 1, 2001)
    x, v, a = p.evaluate(t)
    dt = t[1] - t[0]
    # Within a phase x is quadratic and v linear, so these differences are exact; intervals
    # holding a switch time are left out.
    smooth = a[1:] == a[:-1]
    np.testing.assert_allclose((np.diff(x) / dt)[smooth], ((v[1:] + v[:-1]) / 2)[smooth],
                               atol=1e-9 * (1 + abs(accel) * ta + abs(start) / dt))
    np.testing.assert_allclose((np.diff(v) / dt)[smooth], a[1:][smooth], atol=1e-8 * (1 + abs(accel)))
    # Position is continuous across the switches too: no step larger than the cruise rate allows.
    assert np.all(np.abs(np.diff(x)) <= abs(p.rate) * dt * (1 + 1e-9) + 1e-9 * abs(start))
    assert x[0] == start and x[-1] == pytest.approx(p.end)
    assert v[0] == 0 and v[-1] == 0


@given(f(-1e3, 1e3), f(-1e3, 1e3), f(0.1, 20), f(0, 20), f(0.1, 20))
def test_from_end_reaches_the_end(start, end, ta, tc, td):
    p = Trapezoid.from_end(start, end, ta, tc, td)
    assert p.evaluate(ta + tc + td)[0] == pytest.approx(end, abs=1e-9 * (1 + abs(end) + abs(start)))


def test_over_specified_inconsistent_states_the_implied_end():
    with pytest.raises(rh.ProfileError) as info:
        Trapezoid.checked(2096.0, 0.5, 2296.0, 10, 20, 10)
    msg = str(info.value)
    assert "end = 2246" in msg and "end = 2296" in msg and "accel = 0.6666666667" in msg


def test_over_specified_consistent_is_accepted():
    assert Trapezoid.checked(2096.0, 0.5, 2246.0, 10, 20, 10).end == 2246.0


def test_phase_times_must_be_positive():
    with pytest.raises(rh.ProfileError, match="t_accel > 0"):
        Trapezoid(0.0, 1.0, 0.0, 1.0, 1.0)


def test_constant_rate_head():
    x, v, a = ConstantRate(0.0, 2.1, 0.1).evaluate(np.array([0.0, 2.0]))
    np.testing.assert_allclose(x, [0.0, 4.4])
    np.testing.assert_allclose(v, [2.1, 2.3])
    np.testing.assert_allclose(a, [0.1, 0.1])


def test_paper_scenario_preset():
    s = rh.load_scenario("paper-2016")
    assert (s.duration, s.dt, s.slew) == (40.0, 0.01, "H")
    t = s.time_grid()
    assert t.size == 4001 and t[-1] == 40.0
    act = actuator_states(s, t)
    assert act["H"][-1] == 1125.0 and act["l_S"][-1] == 1838.0 and act["l_Y"][-1] == 2246.0
    np.testing.assert_allclose(act["omega3"], 2.1)
    assert act["theta3"][0] == 0.0
    assert any("4/3" in n for n in s.notes) and any("dt" in n for n in s.notes)


def test_paper_ends_preset_keeps_the_stated_ends():
    s = rh.load_scenario("paper-2016-ends")
    act = actuator_states(s, np.array([40.0]))
    np.testing.assert_allclose([act["H"][0], act["l_S"][0], act["l_Y"][0]], [1500.0, 1938.0, 2296.0])
    np.testing.assert_allclose(s.profiles["H"].accel, 5.0)


SCENARIO = """
name = "s"
duration = 2.0
dt = 0.5
[actuators.theta1]
profile = "constant-rate"
rate = 0.01
[actuators.l_Y]
profile = "hold"
value = 2100.0
[actuators.l_S]
profile = "trapezoid"
start = 1538.0
end = 1638.0
t_accel = 0.5
t_cruise = 0.5
t_decel = 0.5
"""

BAD_SCENARIOS = [
    (SCENARIO.replace("end = 1638.0", "end = 1638.0\naccel = 1.0"), "actuators.l_S: over-specified trapezoid is inconsistent"),
    (SCENARIO.replace("end = 1638.0", ""), "a trapezoid needs accel or end"),
    (SCENARIO.replace('profile = "hold"', 'profile = "sine"'), "actuators.l_Y"),
    (SCENARIO.replace("value = 2100.0", "value = 2100.0\nrate = 1.0"), "actuators.l_Y.rate: unknown key; valid keys here: profile, value"),
    (SCENARIO.replace("[actuators.theta1]", "[actuators.theta9]"), "actuators.theta9: unknown key"),
    (SCENARIO.replace("[actuators.theta1]", "[actuators.H]\nprofile = \"hold\"\nvalue = 0.0\n[actuators.theta1]"), "exactly one slew"),
    (SCENARIO.replace("dt = 0.5", "dt = 0.0"), "dt: dt = 0 is outside (0, inf]"),
    (SCENARIO.replace("dt = 0.5", "dt = 3.0"), "longer than duration"),
    (SCENARIO.replace("t_decel = 0.5", "t_decel = 0.0"), "t_decel: Input should be greater than 0"),
    (SCENARIO.replace("value = 2100.0", 'value = "2100"'), "actuators.l_Y.value: Input should be a valid number"),
]


@pytest.mark.parametrize("text, message", BAD_SCENARIOS, ids=[m for _, m in BAD_SCENARIOS])
def test_bad_scenarios(tmp_path, text, message):
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(rh.InputError) as info:
        rh.load_scenario(path)
    assert message in str(info.value) and str(path) in str(info.value) and "\n" not in str(info.value)


def test_scenario_file_theta3_defaults_to_hold_at_zero(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO)
    s = rh.load_scenario(path)
    assert s.slew == "theta1" and s.time_grid().tolist() == [0.0, 0.5, 1.0, 1.5, 2.0]
    act = actuator_states(s, s.time_grid())
    assert np.all(act["theta3"] == 0) and act["l_S"][-1] == pytest.approx(1638.0)


def test_a_typo_in_a_scenario_actuator_table_is_named(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "s"\nduration = 1.0\ndt = 0.1\n[actuators.H]\nprofile = "hold"\nvalue = 0.0\n'
                    '[actuators.l_Y]\nprofile = "hold"\nvalue = 2100.0\n[actuators.l_s]\nprofile = "hold"\nvalue = 1.0\n')
    with pytest.raises(rh.InputError, match=r"actuators.l_s: unknown key; did you mean 'l_S'\?"):
        rh.load_scenario(path)
