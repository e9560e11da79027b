"""Fuzzing every parser and the Python API: mutated machine, scenario, section files, state, target, results and
polygon CSVs, argument lists and calls.  Whatever the input, the outcome is a result or one typed error with a
one-line message (a RoadheaderError; on the command line exit 2 and one ``error:`` line), never another
exception, a traceback, a non-finite value reported as valid, or a half-written file."""

import math
import os
import re
import tomllib
from importlib import resources

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import roadheader as rh
from roadheader.errors import RoadheaderError
from roadheader.io.schemas.machine import machine_from_file_data
from roadheader.io.schemas.scenario import scenario_from_file_data
from roadheader.io.schemas.section import section_from_file_data
from roadheader.io.tables import read_table_csv
from roadheader.kinematics.forward import STATE_NAMES
from test_cli import run

#: HYPOTHESIS_PROFILE=deep runs every fuzz test 20 times longer (tens of thousands of inputs in all).
SCALE = 20 if os.environ.get("HYPOTHESIS_PROFILE") == "deep" else 1
FUZZ = settings(max_examples=120 * SCALE, deadline=None, suppress_health_check=[HealthCheck.too_slow])
#: capsys is read (and so reset) after every command: sharing it between examples is safe.
SHARED = [HealthCheck.function_scoped_fixture, HealthCheck.too_slow]


def preset(name, kind):
    return tomllib.loads((resources.files("roadheader.io") / "presets" / f"{name}.{kind}.toml").read_text())


# ------------------------------------------------------------------ mutations of nested TOML data
JUNK = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**12, 10**12),
    st.sampled_from([0.0, -0.0, 1e-300, 5e-324, 1e300, -1e300, 1e308, 2.0**60]),
    st.text(max_size=8), st.sampled_from(["\r\n", "__SCRIPT__", "nan", "1,5"]), st.booleans(),
    st.lists(st.floats(-1e6, 1e6), max_size=5), st.just({}), st.just({"x": 1.0}),
)


def paths(data, prefix=()):
    """Every (path, value) in nested dicts and lists of tables."""
    out = []
    if isinstance(data, dict):
        for k, v in data.items():
            out.append((prefix + (k,), v))
            out += paths(v, prefix + (k,))
    elif isinstance(data, list) and data and all(isinstance(x, dict) for x in data):
        for i, v in enumerate(data):
            out += paths(v, prefix + (i,))
    return out


def edit(data, path, op, value):
    import copy

    data = copy.deepcopy(data)
    node = data
    for p in path[:-1]:
        node = node[p]
    key = path[-1]
    if op == "delete" and isinstance(node, dict):
        del node[key]
    elif op == "rename" and isinstance(node, dict):
        node[str(key)[:-1] + "x" if str(key) else "x"] = node.pop(key)
    elif op == "scale" and isinstance(node[key], (int, float)) and not isinstance(node[key], bool):
        node[key] = node[key] * value if isinstance(value, float) and math.isfinite(value) else 1e300
    else:
        node[key] = value
    return data


@st.composite
def mutated(draw, base):
    data = base
    for _ in range(draw(st.integers(1, 3))):
        candidates = paths(data)
        if not candidates:
            break
        path, _ = draw(st.sampled_from(candidates))
        data = edit(data, path, draw(st.sampled_from(["delete", "rename", "replace", "scale"])), draw(JUNK))
    return data


def assert_one_line(exc):
    assert isinstance(exc, RoadheaderError), repr(exc)
    assert "\n" not in str(exc) and str(exc)


def load_or_error(make):
    try:
        return make()
    except RoadheaderError as exc:
        assert_one_line(exc)
        return None


@FUZZ
@given(mutated(preset("transverse-72", "machine")))
def test_fuzz_machine_files(data):
    m = load_or_error(lambda: machine_from_file_data(data, "fuzz.toml"))
    if m is not None:
        assert np.isfinite(m.r1).all() and hash(m) == hash(m)
        from roadheader.runs.machine import describe_machine

        text = describe_machine(m).split("\nassumptions")[0].split("\n", 1)[1]  # numbers, not names or notes
        numbers = " ".join(line.split(": r1 = ")[-1] for line in text.splitlines())
        assert not re.search(r"\b(nan|inf)\b", numbers, re.IGNORECASE), text


@FUZZ
@given(mutated(preset("paper-2016", "scenario")))
def test_fuzz_scenario_files(data):
    s = load_or_error(lambda: scenario_from_file_data(data, "fuzz.toml"))
    if s is not None and s.n_states <= 20000:
        m = rh.load_machine("paper-2016")
        try:
            sim = rh.simulate(m, s)
        except RoadheaderError as exc:
            assert_one_line(exc)
        else:
            assert np.isfinite(sim.result.picks.acceleration).all()


@FUZZ
@given(mutated({"name": "s", "profile": {"shape": "arch", "width": 5000.0, "wall_height": 1500.0, "rise": 2500.0},
                "placement": {"floor": -2200.0, "centre": 0.0, "heading": 0.0},
                "plan": {"margin": 0.0, "dt": 0.05, "sample": 0.5, "H": {"rate": 37.5, "accel": 3.75}}}))
def test_fuzz_section_files(data):
    section = load_or_error(lambda: section_from_file_data(data, "fuzz.toml"))
    if section is not None:
        assert section.outline.is_valid and section.outline.area > 0


@settings(max_examples=60 * SCALE, deadline=None)
@given(st.binary(max_size=200) | st.text(max_size=200))
def test_fuzz_raw_toml_text(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("raw") / "m.toml"
    path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8", "surrogatepass"))
    load_or_error(lambda: rh.load_machine(path))


# ------------------------------------------------------------------ CSVs
CELLS = st.one_of(st.floats(-3000, 3000).map(repr), st.sampled_from(
    ["", "nan", "inf", "-inf", "1e309", "1e200", "abc", "2,096", '"q"', "0x10", " 5 ", "1e-320"]))


@st.composite
def csv_text(draw, columns, rows=st.integers(0, 4)):
    header = list(draw(st.permutations(columns)))
    if draw(st.booleans()):
        header.append(draw(st.sampled_from(["note", "l_S_dott", "H_dt", "x", "t", header[0], ""])))
    if draw(st.booleans()) and len(header) > 1:
        header.pop(draw(st.integers(0, len(header) - 1)))
    lines = [",".join(header)]
    for _ in range(draw(rows)):
        width = len(header) + draw(st.sampled_from([0, 0, 0, -1, 1]))
        lines.append(",".join(draw(CELLS) for _ in range(max(width, 0))))
    return "\n".join(lines) + "\n"


@FUZZ
@given(csv_text(["H", "l_Y", "l_S", "l_Y_dot", "omega3"]), st.booleans())
def test_fuzz_state_csv_and_fk(tmp_path_factory, text, keep_going):
    path = tmp_path_factory.mktemp("csv") / "s.csv"
    path.write_text(text)
    m = rh.load_machine("paper-2016")
    table = load_or_error(lambda: read_table_csv(path, (), STATE_NAMES, "states"))
    if table is None:
        return
    try:
        res = rh.forward(m, table.numeric, errors="nan" if keep_going else "raise")
    except RoadheaderError as exc:
        assert_one_line(exc)
        return
    good = ~res.bad
    assert np.isfinite(res.picks.position[good]).all() and np.isfinite(res.picks.acceleration[good]).all()


@settings(max_examples=80 * SCALE, deadline=None, suppress_health_check=SHARED)
@given(csv_text(["x", "y", "z", "vx", "vy", "vz"]))
def test_fuzz_targets_csv_and_ik(capsys, tmp_path_factory, text):
    folder = tmp_path_factory.mktemp("ik")
    (folder / "t.csv").write_text(text)
    code, _, err = run(capsys, "ik", "-m", "transverse-72", "--targets", str(folder / "t.csv"),
                       "--out", str(folder / "o.csv"))
    assert_cli_outcome(code, err, folder, "o.csv")


@FUZZ
@given(csv_text(["t", "pick", "H", "l_Y", "l_S"]))
def test_fuzz_results_file_for_view(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("view") / "r.csv"
    path.write_text(text.replace("pick,", "pick,", 1))
    from roadheader.runs.view import results_states

    load_or_error(lambda: results_states(path, rh.load_machine("paper-2016")))


@settings(max_examples=60 * SCALE, deadline=None)
@given(csv_text(["u", "v"], rows=st.integers(0, 6)), st.binary(max_size=20))
def test_fuzz_polygon_csv(tmp_path_factory, text, junk):
    folder = tmp_path_factory.mktemp("poly")
    (folder / "o.csv").write_bytes(text.encode() + junk)
    (folder / "s.toml").write_text('name = "p"\n[profile]\nshape = "polygon"\nfile = "o.csv"\n')
    load_or_error(lambda: rh.load_section(folder / "s.toml"))


# ------------------------------------------------------------------ argument lists
def assert_cli_outcome(code, err, folder, output):
    assert code in (0, 2), err
    assert "Traceback" not in err
    if code == 2:  # warnings may come first; then one error line
        lines = err.strip().splitlines()
        assert lines[-1].startswith("error: ") and all(x.startswith("warning: ") for x in lines[:-1]), err
        assert not (folder / output).exists()
    assert not [p for p in folder.iterdir() if p.name.endswith(".partial")]


OPTIONS = {
    "--dt": st.sampled_from(["0.5", "1e-9", "5e-324", "nan", "inf", "-1", "abc", "1e308", "0"]),
    "--format": st.sampled_from(["csv", "parquet", "xlsx", ""]),
    "--threads": st.sampled_from(["1", "2", "64", "0", "-1", "x"]),
    "--solver": st.sampled_from(["closed-form", "newton", "fsolve"]),
    "--machine": st.sampled_from(["paper-2016", "transverse-72", "nope", "", "bad\rname"]),
    "--scenario": st.sampled_from(["paper-2016", "paper-2016-ends", "rect-4.5x3.5", "nope"]),
}


@settings(max_examples=40 * SCALE, deadline=None, suppress_health_check=SHARED)
@given(st.dictionaries(st.sampled_from(sorted(OPTIONS)), st.none(), max_size=4).flatmap(
    lambda keys: st.fixed_dictionaries({k: OPTIONS[k] for k in keys})), st.booleans())
def test_fuzz_simulate_arguments(capsys, tmp_path_factory, options, flag):
    folder = tmp_path_factory.mktemp("cli")
    argv = ["simulate", "--out", str(folder / "o"), "--no-figures"] + [x for kv in options.items() for x in kv]
    if "--dt" not in options:
        argv += ["--dt", "0.5"]
    if flag:
        argv.append("--with-speed")
    code, _, err = run(capsys, *argv)
    assert_cli_outcome(code, err, folder, "o")


# ------------------------------------------------------------------ the Python API
VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.lists(st.floats(-5000, 5000), max_size=4),
    st.sampled_from([None, "2100", b"1", [], [[1.0, 2.0]], np.zeros((2, 2)), np.array(["a"]), True,
                     np.array([1e200]), np.array([2100.0], dtype=np.float32), {"a": 1}, (1, 2), 1j]),
)


@settings(max_examples=200 * SCALE, deadline=None)
@given(st.dictionaries(st.sampled_from(list(STATE_NAMES) + ["bogus"]), VALUES, max_size=6),
       st.sampled_from(["raise", "nan", "bogus"]), st.sampled_from(["compiled", "numpy", "paper", "gpu"]),
       st.sampled_from(["closed-form", "newton", 3]), st.sampled_from([1, 2, 0, "2"]))
def test_fuzz_forward_arguments(states, errors, backend, solver, threads):
    base = {"H": 0.0, "l_Y": 2100.0, "l_S": 1538.0}
    try:
        res = rh.forward(rh.load_machine("paper-2016"), {**base, **states}, errors=errors, backend=backend,
                         solver=solver, threads=threads)
    except RoadheaderError as exc:
        assert_one_line(exc)
        assert isinstance(exc, ValueError) or isinstance(exc, rh.RowError)
        return
    good = ~res.bad
    assert np.isfinite(res.picks.position[good]).all() and np.isfinite(res.picks.acceleration[good]).all()


@settings(max_examples=100 * SCALE, deadline=None)
@given(VALUES, st.one_of(st.none(), VALUES), st.sampled_from(["raise", "nan", "x"]))
def test_fuzz_inverse_arguments(targets, velocities, errors):
    try:
        res = rh.inverse(rh.load_machine("transverse-72"), targets, velocities, errors=errors)
    except RoadheaderError as exc:
        assert_one_line(exc)
        return
    good = ~res.bad
    assert np.isfinite(res.H[good]).all() and np.isfinite(res.H_dot[good]).all()


@settings(max_examples=60 * SCALE, deadline=None)
@given(st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([1e300, -1e300, 0.0])),
                min_size=6, max_size=6))
def test_fuzz_geometry_in_code(values):
    l_Z, l_J, a, b, c, rho = values
    try:
        g = rh.Geometry(l_Z, l_J, [a, 165.0, 0.0], [20.0, b, 0.0], [c, -461.0, 0.0], rho)
    except RoadheaderError as exc:
        assert_one_line(exc)
        return
    lo, hi = g.loop.interval
    assert math.isfinite(lo) and math.isfinite(hi)
