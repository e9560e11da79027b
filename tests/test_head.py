"""Generated cutting heads: counts, names, radii on the profile, helix, mirror symmetry, axes, file errors."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import roadheader as rh
from roadheader.model import CuttingHead, ProfileSection
from samples import MACHINE

HEAD = """
[cutting_head]
starts = 3
picks_per_line = 12
lead = 1800.0
mirror = true
[[cutting_head.profile]]
shape = "cylinder"
z = [100.0, 400.0]
radius = 600.0
[[cutting_head.profile]]
shape = "cone"
z = [400.0, 600.0]
radius = [600.0, 500.0]
[[cutting_head.profile]]
shape = "sphere"
z = [600.0, 700.0]
center = 450.0
radius = 522.0153254455275
"""


def load(tmp_path, text):
    path = tmp_path / "m.toml"
    path.write_text(text)
    return rh.load_machine(path)


def test_preset_head_counts_names_and_order():
    m = rh.load_machine("transverse-72")
    assert m.n_picks == 72 and len(set(m.pick_names)) == 72
    assert m.pick_names[:2] == ("L1-P01-right", "L1-P02-right")
    assert m.pick_names[11] == "L1-P12-right" and m.pick_names[12] == "L2-P01-right"
    assert m.pick_names[36] == "L1-P01-left" and m.pick_names[-1] == "L3-P12-left"


def test_tips_lie_on_the_profile_and_mirror(tmp_path):
    m = load(tmp_path, MACHINE + HEAD)
    head = m.r1[2:]  # after the two explicit picks
    right, left = head[:36], head[36:]
    np.testing.assert_array_equal(left, right * [1, 1, -1])
    z = right[:, 2]
    np.testing.assert_allclose(np.unique(z), 100 + (np.arange(12) + 0.5) * 50)
    radius = np.hypot(right[:, 0], right[:, 1])
    expected = np.select([z <= 400, z <= 600], [600.0, 600 - (z - 400) / 2], np.sqrt(522.0153254455275**2 - (z - 450) ** 2))
    np.testing.assert_allclose(radius, expected, rtol=1e-12)
    assert m.pick_names[:2] == ("a", "2")


def test_helix_lines_advance_by_the_lead(tmp_path):
    m = load(tmp_path, MACHINE + HEAD)
    right = m.r1[2:38].reshape(3, 12, 3)
    phi = np.unwrap(np.arctan2(right[..., 1], right[..., 0]), axis=1)
    dz = right[:, 1:, 2] - right[:, :-1, 2]
    np.testing.assert_allclose(np.diff(phi, axis=1), 2 * np.pi * dz / 1800.0, atol=1e-12)
    # the lines start a third of a turn apart
    np.testing.assert_allclose(np.mod(phi[1:, 0] - phi[:-1, 0], 2 * np.pi), 2 * np.pi / 3, atol=1e-12)


def test_helix_angle_is_the_lead_at_the_largest_radius(tmp_path):
    beta = 0.4
    a = load(tmp_path, MACHINE + HEAD.replace("lead = 1800.0", f"helix_angle = {beta}"))
    lead = 2 * np.pi * 600.0 * np.tan(beta)
    b = load(tmp_path, MACHINE + HEAD.replace("lead = 1800.0", f"lead = {float(lead)!r}"))
    np.testing.assert_allclose(a.r1, b.r1, atol=1e-9)
    assert a.head.lead == pytest.approx(lead)


@settings(max_examples=50, deadline=None)
@given(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), st.booleans())
def test_axes_are_unit_and_turned_by_tilt_and_skew(tilt, skew, mirror):
    head = CuttingHead(2, 5, 900.0, (ProfileSection("cylinder", 100.0, 500.0, 550.0),), mirror=mirror, tilt=tilt,
                       skew=skew)
    names, r1, axes = head.picks.names, head.picks.r1, head.picks.axes
    assert len(names) == r1.shape[0] == axes.shape[0] == (20 if mirror else 10)
    np.testing.assert_allclose(np.linalg.norm(axes, axis=-1), 1.0, rtol=1e-14)
    radial = np.stack([r1[:, 0], r1[:, 1], 0 * r1[:, 0]], axis=-1) / 550.0
    cutting = np.stack([-r1[:, 1], r1[:, 0], 0 * r1[:, 0]], axis=-1) / 550.0
    np.testing.assert_allclose(np.einsum("ij,ij->i", axes, radial), np.cos(tilt) * np.cos(skew), atol=1e-12)
    np.testing.assert_allclose(np.einsum("ij,ij->i", axes, cutting), np.sin(tilt) * np.cos(skew), atol=1e-12)
    np.testing.assert_allclose(np.abs(axes[:, 2]), abs(np.sin(skew)), atol=1e-12)


def test_explicit_picks_default_to_radial_axes(tmp_path):
    m = load(tmp_path, MACHINE)
    np.testing.assert_allclose(m.axes[0], np.array([79.0, 591.0, 0.0]) / np.hypot(79, 591))
    with_axis = load(tmp_path, MACHINE.replace("r1 = [79.0, 591.0, 515.0]", "r1 = [79.0, 591.0, 515.0]\naxis = [0.0, 2.0, 0.0]"))
    np.testing.assert_allclose(with_axis.axes[0], [0.0, 1.0, 0.0])


BAD_HEADS = [
    (HEAD.replace("lead = 1800.0", ""), "give the helix as lead"),
    (HEAD.replace("lead = 1800.0", "lead = 0.0"), "lead must be non-zero"),
    (HEAD.replace("lead = 1800.0", "helix_angle = 2.0"), "cutting_head.helix_angle: helix_angle = 2 is outside (-1.5708, 1.5708)"),
    (HEAD.replace("z = [400.0, 600.0]", "z = [410.0, 600.0]"), "must meet end to end"),
    (HEAD.replace("radius = [600.0, 500.0]", "radius = 600.0"), "a cone takes radius = [r0, r1]"),
    (HEAD.replace("center = 450.0\n", ""), "center (mm) is given for a sphere"),
    (HEAD.replace("radius = 522.0153254455275", "radius = 100.0"), "does not cover"),
    (HEAD.replace("z = [100.0, 400.0]", "z = [-100.0, 400.0]"), "0 <= z0 < z1"),
    (HEAD.replace("starts = 3", "starts = 0"), "cutting_head.starts: starts = 0 is outside [1, 10000]"),
    (HEAD.replace("mirror = true", "mirror = true\naxial = [50.0, 700.0]"), "inside the profile's span"),
    (HEAD.replace('shape = "cylinder"', 'shape = "barrel"'), "cutting_head.profile[0].shape: shape='barrel'; valid: 'cylinder', 'cone', 'sphere'"),
    (HEAD.replace("mirror = true", "mirror = true\nhand = 1"), "cutting_head.hand: unknown key; valid keys here: starts"),
    (HEAD.replace("starts = 3", "starts = 1000000000"), "cutting_head.starts: starts = 1000000000 is outside [1, 10000]"),
    (HEAD.replace("starts = 3", "starts = 500"), "starts x picks_per_line x 2 (mirror) = 12000 picks; at most 10000"),
    (HEAD.replace("lead = 1800.0", "lead = 1e300"), "cutting_head.lead: lead = 1e+300 is outside"),
    (HEAD.replace("radius = 600.0", "radius = 1e300"), "cutting_head.profile[0].r0: r0 = 1e+300 is outside"),
]


@pytest.mark.parametrize("head, message", BAD_HEADS, ids=[m for _, m in BAD_HEADS])
def test_bad_heads(tmp_path, head, message):
    with pytest.raises(rh.InputError) as info:
        load(tmp_path, MACHINE + head)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_a_pick_on_the_head_axis_is_a_point(tmp_path):
    """Defect 1: a tip on the head axis (the head centre, the end of the head) has its axis along the head
    axis, outwards, and fk works for it."""
    m = load(tmp_path, MACHINE.replace("r1 = [0.0, 600.0, -515.0]", "r1 = [0.0, 0.0, -515.0]"))
    np.testing.assert_array_equal(m.axes[1], [0.0, 0.0, -1.0])
    res = rh.forward(m, {"l_Y": [2150.0], "l_S": [1600.0], "theta1": [0.2], "theta3": [0.7], "omega3": [2.1]})
    assert np.isfinite(res.picks.position).all()
    centre = load(tmp_path, MACHINE.replace("r1 = [0.0, 600.0, -515.0]", "r1 = [0.0, 0.0, 0.0]"))
    np.testing.assert_array_equal(centre.axes[1], [0.0, 0.0, 1.0])


def test_a_head_machine_runs_and_its_mirror_is_symmetric_at_zero_slew():
    """At theta1 = 0 the two heads are mirror images in the boom's plane (z -> -z) for the mirrored picks."""
    m = rh.load_machine("transverse-72")
    res = rh.forward(m, {"l_Y": [2150.0], "l_S": [1600.0], "theta1": [0.0], "theta3": [0.7], "omega3": [2.1],
                         "l_Y_dot": [3.0]})
    p, v = res.picks.position[0], res.picks.velocity[0]
    np.testing.assert_allclose(p[36:], p[:36] * [1, 1, -1], atol=1e-9)
    np.testing.assert_allclose(v[36:], v[:36] * [1, 1, -1], atol=1e-9)
