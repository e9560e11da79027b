"""The machine file: the preset, valid files, and every kind of bad file with its one-line message."""

import numpy as np
import pytest

import roadheader as rh
from roadheader.runs.machine import describe_machine
from samples import MACHINE

VALID = MACHINE + "[limits]\nl_Y = [1900.0, 2400.0]\n"


def write(tmp_path, text, name="m.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_preset_matches_model_md():
    m = rh.load_machine("paper-2016")
    g = m.geometry
    assert (g.l_Z, g.l_J, g.pinion_radius, g.theta2_guess) == (1270.0, 696.0, 1500.0, 0.0)
    np.testing.assert_array_equal(g.r3, [20, -510, 0])
    np.testing.assert_array_equal(g.r4, [-618, -461, 0])
    assert m.pick_names == ("paper",)
    assert any("pinion" in a for a in m.assumptions) and any("minus signs" in a for a in m.assumptions)


def test_valid_file_names_unnamed_picks_by_position(tmp_path):
    m = rh.load_machine(write(tmp_path, VALID))
    assert m.pick_names == ("a", "2")
    assert m.r1.shape == (2, 3)
    assert m.limits.l_Y == (1900.0, 2400.0) and m.limits.l_S is None
    assert any("theta2_guess" in a for a in m.assumptions)
    with pytest.raises(ValueError):
        m.r1[0, 0] = 1.0  # machines are immutable


def test_describe_machine(tmp_path):
    text = describe_machine(rh.load_machine(write(tmp_path, VALID)))
    for part in ("reachable l_Y: [1433.075256, 2453.859269] mm", "branch", "l_Y = [1900, 2400] mm", "  2: r1"):
        assert part in text


BAD = [
    ("nonexistent", "no such file or preset"),
    ("name = ", "not valid TOML"),
    (VALID.replace("l_J = 696.0", "l_J = 696.0\nl_K = 1.0"), "geometry.l_K: unknown key; did you mean 'l_Z'? valid keys here: l_Z, l_J"),
    (VALID.replace('name = "two-picks"\n', ""), "name: missing required key"),
    (VALID.replace("l_Z = 1270.0\n", ""), "geometry.l_Z: missing required key; expected: O1 -> O2"),
    (VALID.replace("r2 = [1360.0, 165.0, 0.0]", "r2 = [1360.0, 165.0]"), "geometry.r2: List should have at least 3"),
    (VALID.replace("l_J = 696.0", 'l_J = "696"'), "geometry.l_J: Input should be a valid number"),
    (VALID.replace("l_J = 696.0", "l_J = nan"), "geometry.l_J: Input should be a finite number"),
    (VALID.replace("l_J = 696.0", "l_J = -1.0"), "geometry.l_J: l_J = -1 is outside (0, 1e+06]"),
    (VALID.replace("pinion_radius = 1500.0", "pinion_radius = 0.0"), "geometry.pinion_radius: pinion_radius = 0 is outside [0.001, 1e+06]"),
    (VALID.replace("r4 = [-618.0, -461.0, 0.0]", "r4 = [-618.0, -461.0, 5.0]"), "r3[2] must equal r4[2]"),
    (VALID.replace("l_Y = [1900.0, 2400.0]", "l_Y = [2400.0, 1900.0]"), "min < max"),
    (VALID.replace("l_Y = [1900.0, 2400.0]", "H = [0.0, 1.0]\ntheta1 = [0.0, 1.0]"), "not both"),
    (VALID.replace('name = "a"', 'name = "2"'), "duplicate pick name '2'"),
    (VALID.split("[[picks]]")[0], "no picks: give [[picks]] tables"),
    (VALID.replace("r3 = [20.0, -510.0, 0.0]", "r3 = [0.0, 0.0, 0.0]"), "lie on the boom pivot axis"),
    (VALID.replace("pinion_radius = 1500.0", "pinion_radius = 1500.0\ntheta2_guess = 1.7710883661826826"),
     "assembly modes"),
    (VALID + "[dynamics]\ncylinder_bore = 5e-324\n", "dynamics.cylinder_bore: cylinder_bore = 4.94066e-324 is outside [0.001, 1e+06] mm"),
    (VALID + "[dynamics]\ncylinder_bore = 100.0\ncylinder_rod = 120.0\n", "dynamics.cylinder_rod: cylinder_rod = 120 mm"),
    (VALID + "[dynamics]\nlift_cylinders = 0\n", "dynamics.lift_cylinders:"),
    (VALID + "[dynamics]\ngravity = [0.0, -1e300, 0.0]\n", "dynamics.gravity: gravity = [0, -1e+300, 0] m/s^2"),
    (VALID + "[drives]\nhead_power = -160.0\n", "drives.head_power: head_power = -160 is outside (0, 100000] kW"),
    (VALID + "[drives]\nhead_powr = 160.0\n", "drives.head_powr: unknown key; did you mean 'head_power'?"),
    (VALID + "[drives]\nefficiency = 1.2\n", "drives.efficiency: efficiency = 1.2 is outside (0, 1]"),
    (VALID + "[drives]\nhead_speeds = [40.0, 0.0]\n", "drives.head_speeds[1]: head_speeds[1] = 0 is outside (0, 10000] rpm"),
    (VALID + "[drives]\ncylinder_pressure = 0.0\n", "drives.cylinder_pressure: cylinder_pressure = 0 is outside (0, 1000] MPa"),
    (VALID + "[drives]\nicr_k = 0.0\n", "drives.icr_k: icr_k = 0 is outside (0, 1]"),
    (VALID + "[drives]\nslew_force = \"400\"\n", "drives.slew_force: Input should be a valid number"),
]


def test_dynamics_keys_make_the_actuators(tmp_path):
    """[dynamics] lift_cylinders, cylinder_bore, cylinder_rod are the lift cylinders (model/actuators.py), with or
    without mass properties; a machine without them has one cylinder and no bore."""
    m = rh.load_machine(write(tmp_path, VALID + "[dynamics]\nlift_cylinders = 2\ncylinder_bore = 200.0\n"
                                                "cylinder_rod = 140.0\n"))
    assert (m.actuators.lift.count, m.actuators.lift.bore, m.actuators.lift.rod) == (2, 200.0, 140.0)
    assert m.dynamics is not None and not hasattr(m.dynamics, "cylinder_bore")
    plain = rh.load_machine(write(tmp_path, VALID))
    assert plain.dynamics is None and plain.actuators == rh.Machine("x", plain.geometry, plain.picks).actuators
    assert plain.actuators.lift.pressure_unavailable
    t72 = rh.load_machine("transverse-72").actuators.lift
    assert (t72.count, t72.bore) == (2, 200.0)


def test_drives_table_makes_the_drives(tmp_path):
    """[drives] (model/actuators.py Drives): given values kept, defaults noted in the assumptions, the torque
    limit the rated power at the head at the lowest speed unless head_torque is given."""
    m = rh.load_machine(write(tmp_path, VALID + "[drives]\nhead_power = 200.0\nhead_speeds = [30.0, 60.0]\n"
                                                "sleeve_thrust = 250.0\n"))
    d = m.actuators.drives
    assert (d.head_power, d.head_speeds, d.sleeve_thrust, d.slew_force) == (200.0, (30.0, 60.0), 250.0, None)
    assert d.efficiency == 0.9 and d.icr_k == 0.5
    assert d.torque_limit == pytest.approx(200e3 * 0.9 / (30 * 2 * np.pi / 60))  # N m
    assert d.turn_time == 2.0                                   # s: one turn at the lowest speed, 30 rpm
    assert any("efficiency not given" in a for a in m.assumptions) and any("icr_k" in a for a in m.assumptions)
    assert d.missing("slew") == "the machine's [drives] has no slew_force" and d.missing("power") is None
    given = rh.load_machine(write(tmp_path, VALID + "[drives]\nhead_torque = 50.0\n")).actuators.drives
    assert given.torque_limit == 50e3 and given.missing("power")
    plain = rh.load_machine(write(tmp_path, VALID)).actuators.drives
    assert plain.head_power is None and plain.torque_limit is None and plain.turn_time is None
    t72 = rh.load_machine("transverse-72").actuators.drives
    assert (t72.head_power, t72.head_speeds, t72.cylinder_pressure) == (160.0, (40.0,), 25.0)
    text = describe_machine(m)
    assert "drives\n  head_power = 200 kW\n  sleeve_thrust = 250 kN\n  head_speeds = [30, 60] rpm" in text
    assert "head torque limit 57.3 kN m" in text
    assert "drives: none given" in describe_machine(rh.load_machine(write(tmp_path, VALID)))


@pytest.mark.parametrize("text, message", BAD, ids=[m for _, m in BAD])
def test_bad_machine_files(tmp_path, text, message):
    spec = "nonexistent" if text == "nonexistent" else write(tmp_path, text)
    with pytest.raises(rh.InputError) as info:
        rh.load_machine(spec)
    text = str(info.value)
    assert message in text and "\n" not in text
    assert str(spec) in text  # names the file


def test_unreadable_file(tmp_path):
    path = write(tmp_path, "")
    path.write_bytes(b"\xff\xfe\x00bad")
    with pytest.raises(rh.InputError, match="cannot read"):
        rh.load_machine(path)


# ---------------------------------------------------------------- typos, nesting, huge and tiny values

@pytest.mark.parametrize("old, new, message", [
    ("l_J = 696.0", "l_j = 696.0", "geometry.l_j: unknown key; did you mean 'l_J'?"),
    ("[geometry]", "[geometri]", "geometri: unknown key; did you mean 'geometry'?"),
])
def test_a_typo_names_the_unknown_key_and_the_nearest(tmp_path, old, new, message):
    path = write(tmp_path, MACHINE.replace(old, new))
    with pytest.raises(rh.InputError, match=message.replace("?", r"\?")):
        rh.load_machine(path)


def test_deeply_nested_toml_is_an_input_error(tmp_path):
    path = write(tmp_path, "a = " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(rh.InputError, match="nested too deeply|not valid TOML"):
        rh.load_machine(path)


@pytest.mark.parametrize("old, new, key", [
    ("l_Z = 1270.0", "l_Z = 1e300", "geometry.l_Z"),
    ("r2 = [1360.0, 165.0, 0.0]", "r2 = [1e302, 165.0, 0.0]", "geometry.r2"),
    ("r1 = [79.0, 591.0, 515.0]", "r1 = [1e300, 591.0, 515.0]", "picks"),
])
def test_huge_geometry_is_an_error_naming_its_key(tmp_path, old, new, key):
    path = write(tmp_path, MACHINE.replace(old, new))
    with pytest.raises(rh.InputError, match=key):
        rh.load_machine(path)


def test_a_tiny_pick_axis_is_taken_as_a_direction(tmp_path):
    path = write(tmp_path, MACHINE.replace("r1 = [79.0, 591.0, 515.0]",
                                           "r1 = [79.0, 591.0, 515.0]\naxis = [0.0, 1e-200, 0.0]"))
    np.testing.assert_array_equal(rh.load_machine(path).axes[0], [0.0, 1.0, 0.0])
