"""The compiled kernel against the NumPy reference: 1e-12 relative on random geometries and states."""


import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
import roadheader as rh
from samples import with_picks
from roadheader.kinematics.forward import OUTPUT_NAMES
from roadheader.model.rotations import wrap_angle
from strategies import l_Y_at, machines, states
from roadheader.kinematics.results import PickMotion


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


def _layout_modules():
    from roadheader.cutting import layout as cutting_layout
    from roadheader.kinematics import layout as kinematics_layout

    return kinematics_layout, cutting_layout


#: Each Layout and the prefix of the module-level names its offsets are unpacked into.
LAYOUT_NAMES = {"STATES": "", "GEOMETRY": "G_", "BODIES": "", "LINK": "", "LOOP": "LOOP_", "WRENCH": "",
                "STATE": "S_"}


def _named(module, prefix, name):
    return prefix + {"cylinder_barrel": "barrel", "cylinder_rod": "rod"}.get(name, name).upper()


def test_every_layout_field_has_its_offset_by_name():
    from roadheader.compiled import Layout

    seen = set()
    for module in _layout_modules():
        for attr, table in vars(module).items():
            if not isinstance(table, Layout) or attr in seen:  # (cutting's layout imports kinematics')
                continue
            seen.add(attr)
            at = 0
            for name, size in table:
                assert getattr(module, _named(module, LAYOUT_NAMES[attr], name)) == at == table.offset(name), name
                assert table.slice(name) == slice(at, at + size)
                at += size
            assert at == table.size
    assert seen == set(LAYOUT_NAMES)


def test_adding_a_field_moves_the_later_offsets_and_no_other():
    from roadheader.compiled import Layout
    from roadheader.kinematics.layout import GEOMETRY

    fields = list(GEOMETRY)
    k = [name for name, _ in fields].index("d")
    grown = Layout(*fields[:k], ("new", 2), *fields[k:])
    for name, _ in fields:
        moved = 2 if GEOMETRY.offset(name) >= GEOMETRY.offset("d") else 0
        assert grown.offset(name) == GEOMETRY.offset(name) + moved, name
    assert grown.size == GEOMETRY.size + 2
    with pytest.raises(ValueError):
        Layout(("a", 1), ("a", 2))


def test_the_layouts_match_the_names_the_readers_use():
    from roadheader.dynamics import kernel as dynamics_kernel
    from roadheader.kinematics import kernel, layout
    from roadheader.kinematics.forward import STATE_ORDER
    from roadheader.kinematics.loop import LoopState
    from roadheader.model.bodies import BODY_NAMES

    assert layout.STATES.names == STATE_ORDER
    assert kernel.STATE_BOUNDS.size == layout.STATES.size
    assert layout.LOOP.names == tuple(f.name for f in __import__("dataclasses").fields(LoopState))
    assert layout.BODIES.names == BODY_NAMES
    assert layout.LINK.names == ("origin", "rotation", "omega", "alpha", "velocity", "acceleration")
    assert kernel.GEO_SIZE == layout.GEOMETRY.size
    assert (dynamics_kernel.GRAVITY, dynamics_kernel.INERTIA, dynamics_kernel.CUTTING) == (0, 1, 2)


def test_pack_puts_every_geometry_field_where_the_layout_says():
    from roadheader.kinematics import kernel
    from roadheader.kinematics.layout import GEOMETRY

    m = rh.load_machine("paper-2016")
    g, c = m.geometry, m.geometry.loop
    limits = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    geo = kernel.pack(g, limits)
    assert geo.shape == (GEOMETRY.size,)
    for name, want in (("l_Z", g.l_Z), ("l_J", g.l_J), ("r2", g.r2), ("r3", g.r3), ("r4", g.r4), ("d", c.d),
                       ("K0", c.K0), ("A", c.A), ("cos_phi", np.cos(c.phi)), ("sin_phi", np.sin(c.phi)),
                       ("branch", c.branch), ("lo", c.interval[0]), ("hi", c.interval[1]),
                       ("bounds", kernel.STATE_BOUNDS), ("limit_l_Y", (1, 2)), ("limit_l_S", (3, 4)),
                       ("limit_theta1", (5, 6))):
        np.testing.assert_array_equal(geo[GEOMETRY.slice(name)], np.ravel(want), err_msg=name)


def test_link_motion_packs_and_unpacks_by_the_layout():
    from roadheader.kinematics.chain import LinkMotion
    from roadheader.kinematics.layout import BODIES, LINK, LOCAL_Z

    res = rh.forward(rh.load_machine("paper-2016"), {"theta1": 0.1, "l_Y": 2100.0, "l_S": 1600.0, "theta3": 0.3,
                                                     "omega1": 0.2, "l_Y_dot": 3.0, "omega3": 4.0})
    links = res.links
    fresh = LinkMotion(links.origin, links.rotation, links.omega, links.alpha, links.velocity, links.acceleration)
    packed = fresh.pack()
    np.testing.assert_array_equal(packed, links.pack())
    assert packed.shape[1:] == (BODIES.size, LINK.size)
    np.testing.assert_array_equal(packed[..., LINK.slice("rotation")].reshape(-1, BODIES.size, 3, 3),
                                  links.rotation)
    np.testing.assert_array_equal(packed[..., LOCAL_Z], links.rotation[..., :, 2])   # the bodies' local z axes
    back = LinkMotion.unpack(packed)
    for name in LINK.names:
        np.testing.assert_array_equal(getattr(back, name), getattr(links, name), err_msg=name)


def test_every_kernel_imports_and_runs_where_no_numba_cache_can_be_written(tmp_path):
    """A read-only install and no writable home (some containers): every kernel module imports, and the
    kernels compile at each start instead of failing.  The package is a read-only copy whose ``__pycache__``
    places are files (so that even root cannot write there), the numba cache directory and HOME lie below a
    regular file."""
    import os
    import shutil
    import stat
    import subprocess
    import sys
    from pathlib import Path

    import roadheader

    src = Path(roadheader.__file__).parent
    copy = tmp_path / "site" / "roadheader"
    shutil.copytree(src, copy, ignore=shutil.ignore_patterns("__pycache__"))
    kernels = sorted(".".join(("roadheader",) + p.relative_to(copy).with_suffix("").parts)
                     for p in copy.rglob("*.py") if "jit(" in p.read_text())
    assert {"roadheader.kinematics.kernel", "roadheader.cutting.kernel", "roadheader.dynamics.kernel"} <= set(kernels)
    for d in [copy, *(p for p in copy.rglob("*") if p.is_dir())]:
        (d / "__pycache__").write_text("")
    for p in [copy, *copy.rglob("*")]:
        p.chmod(p.stat().st_mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
    blocker = tmp_path / "not-a-directory"
    blocker.write_text("")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_", "XDG_"))}
    env.update(PYTHONPATH=str(copy.parent), PYTHONDONTWRITEBYTECODE="1", NUMBA_CACHE_DIR=str(blocker / "numba"),
               HOME=str(blocker / "home"))
    # one small kernel is run too (the kinematics' takes a minute to compile on a loaded machine)
    code = ("import importlib, numpy as np\n"
            f"for name in {kernels!r}:\n    importlib.import_module(name)\n"
            "from roadheader.dynamics.kernel import pick_wrench\n"
            "head, out = np.zeros((1, 24)), np.empty((1, 6))\n"
            "head[0, 3] = head[0, 7] = head[0, 11] = 1.0\n"
            "pick_wrench(head, np.array([[0.0, 1000.0, 0.0]]), np.array([[[2.0, 0.0, 0.0]]]), out)\n"
            "print(out[0].tolist() == [2.0, 0.0, 0.0, 0.0, 0.0, -2.0])\n")
    try:
        done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300,
                              cwd=tmp_path)
    finally:
        for p in [copy, *copy.rglob("*")]:
            p.chmod(p.stat().st_mode | stat.S_IWUSR)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "True"
