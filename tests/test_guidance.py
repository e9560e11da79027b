"""Live guidance, without a broker: the filter against its own covariance, the clearance kernel against the
planner's NumPy form and against shapely outlines at a tilted pose, the pose, the service's handling of bad
input, stale sensors and alarms, the log, the guidance file, the replay's stream."""

from __future__ import annotations

import json
import math

import numpy as np
import pyarrow.dataset as ds
import pytest
import shapely

from roadheader.errors import InputError
from roadheader.guidance.clearance import SectionClearance
from roadheader.guidance.filter import DEFAULT_TUNING, Filters, FilterTuning
from roadheader.guidance.log import ParquetLog
from roadheader.guidance.pose import Pose
from roadheader.guidance.replay import ReplayOptions, Truth, samples
from roadheader.guidance.service import BAD_KINDS, Guidance, Tuning
from roadheader.io.loaders import load_guidance, load_machine, load_section
from roadheader.model.rotations import Ry
from roadheader.planning.workspace import face_view, head_centre, outlines, section_floor

MACHINE, SECTION = "transverse-72", "rect-4.5x3.5"


@pytest.fixture(scope="module")
def machine():
    return load_machine(MACHINE)


@pytest.fixture(scope="module")
def section():
    return load_section(SECTION)


@pytest.fixture(scope="module")
def floor(machine, section):
    return section_floor(machine, section)


class Sink:
    def __init__(self):
        self.got = []

    def publish(self, topic, payload):
        json.dumps(payload, allow_nan=False)            # every payload is valid JSON
        self.got.append((topic, payload))

    def of(self, topic):
        return [p for t, p in self.got if t == topic]


def guidance(machine, section, floor, **kw):
    clock = kw.pop("clock", None)
    g = Guidance(machine, section, floor=floor, **({"clock": clock} if clock else {}), **kw)
    sink = Sink()
    g.sinks.append(sink)
    return g, sink


def feed_still(g, t, received, H=0.0, l_Y=1900.0, l_S=1700.0):
    for name, v in (("H", H), ("l_Y", l_Y), ("l_S", l_S), ("theta3", 0.0)):
        g.sample(name, t, v, received)


# -- the filter -------------------------------------------------------------------------------------------------

def _white_jerk(rng, t, q):
    """A path drawn from the filter's own model: white jerk of density q, exactly discretised at ``t``."""
    x, out = np.array([100.0, 20.0, 1.0]), []
    for dt in np.diff(t, prepend=t[0]):
        F = np.array([[1, dt, dt * dt / 2], [0, 1, dt], [0, 0, 1]])
        Q = q * np.array([[dt**5 / 20, dt**4 / 8, dt**3 / 6], [dt**4 / 8, dt**3 / 3, dt**2 / 2],
                          [dt**3 / 6, dt**2 / 2, dt]])
        x = F @ x + np.linalg.cholesky(Q + 1e-30 * np.eye(3)) @ rng.standard_normal(3)
        out.append(x)
    return np.array(out)


def test_filters_updated_together_are_each_updated_alone():
    """Filters.update_rows (one compiled call for a sample of several sensors) leaves, bit for bit, the state of
    each filter updated alone (Filters.update), from a first sample on."""
    names = ("H", "l_Y", "l_S", "theta3")
    tune = {k: DEFAULT_TUNING[k] for k in names}
    together, alone = Filters(names, tune), Filters(names, tune)
    rng = np.random.default_rng(5)
    for t in (0.0, 0.01, 0.025, 0.03):
        z = rng.normal(100.0, 10.0, 3)
        together.update_rows(t, z)
        for i in range(3):
            alone.update(i, t, float(z[i]))
    assert np.array_equal(together.state, alone.state, equal_nan=True)


def test_filter_follows_a_parabola_exactly_and_its_covariance_matches_its_errors():
    """Without noise a constant acceleration is tracked exactly (the model holds it); on a path drawn from its
    own model, sampled with noise at irregular times, the errors' spread is what the filter's covariance says
    (within 25 %, position, rate and acceleration)."""
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.005, 0.015, 4000))
    tune = FilterTuning(r=0.2, q=50.0, rate_sd=200.0, accel_sd=100.0)
    exact, noisy = Filters(("l_Y",), {"l_Y": tune}), Filters(("l_Y",), {"l_Y": tune})
    for k in range(t.size):
        exact.update(0, t[k], 100.0 + 20.0 * t[k] + 1.5 * t[k] ** 2)
    T = t[-1] + 0.1
    assert np.allclose(exact.predict(T, 1.0)[0][0], [100 + 20 * T + 1.5 * T**2, 20 + 3 * T, 3.0], rtol=1e-6,
                       atol=1e-4)
    truth = _white_jerk(rng, t, tune.q)
    z = truth[:, 0] + rng.normal(0.0, tune.r, t.size)
    err, sd = [], []
    for k in range(t.size):
        noisy.update(0, t[k], z[k])
        x, s = noisy.predict(t[k], 1.0)
        err.append(x[0] - truth[k])
        sd.append(s[0].copy())
    err, sd = np.array(err[500:]), np.array(sd[500:])
    ratio = np.sqrt(np.mean(err**2, axis=0)) / np.sqrt(np.mean(sd**2, axis=0))
    assert np.all((ratio > 0.75) & (ratio < 1.25)), ratio
    assert np.sqrt(np.mean(err[:, 0] ** 2)) < 0.1         # 0.2 mm noise, 100 Hz: the position to < 0.1 mm


def test_the_compiled_filter_is_the_matrix_form():
    """The compiled predict and update (3 x 3 products written out, no BLAS) against the textbook's matrices in
    NumPy: x' = F x, P' = F P F' + Q, then the Joseph-form update with H = [1, 0, 0], at random states,
    covariances and steps."""
    rng = np.random.default_rng(11)
    tune = FilterTuning(r=0.3, q=70.0, rate_sd=50.0, accel_sd=20.0)
    for _ in range(20):
        f = Filters(("l_Y",), {"l_Y": tune})
        f.update(0, 0.0, 0.0)
        A = rng.normal(size=(3, 3))
        x, P = rng.normal(size=3) * (100.0, 10.0, 1.0), A @ A.T + 0.1 * np.eye(3)
        f.x[0], f.P[0] = x, P
        dt, z = float(rng.uniform(1e-4, 0.05)), float(x[0] + rng.normal())
        F = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
        Q = tune.q * np.array([[dt**5 / 20, dt**4 / 8, dt**3 / 6], [dt**4 / 8, dt**3 / 3, dt**2 / 2],
                               [dt**3 / 6, dt**2 / 2, dt]])
        xp, Pp = F @ x, F @ P @ F.T + Q
        mean, sd = f.predict(dt, 1.0)
        assert np.allclose(mean[0], xp, rtol=1e-12, atol=1e-12)
        assert np.allclose(sd[0], np.sqrt(np.diag(Pp)), rtol=1e-12)
        H = np.array([[1.0, 0.0, 0.0]])
        K = Pp @ H.T / (Pp[0, 0] + tune.r**2)
        IKH = np.eye(3) - K @ H
        assert f.update(0, dt, z) == pytest.approx(z - xp[0], rel=1e-12)
        assert np.allclose(f.x[0], xp + K[:, 0] * (z - xp[0]), rtol=1e-12, atol=1e-12)
        assert np.allclose(f.P[0], IKH @ Pp @ IKH.T + tune.r**2 * K @ K.T, rtol=1e-10, atol=1e-12)


def test_prediction_uncertainty_grows_and_the_mean_stops_at_the_horizon():
    f = Filters(("l_S",), {"l_S": DEFAULT_TUNING["l_S"]})
    for k in range(200):
        f.update(0, 0.01 * k, 1500.0 + 10.0 * 0.01 * k)
    sds = [f.predict(1.99 + dt, 0.5)[1][0, 0] for dt in (0.0, 0.1, 0.5, 2.0)]
    assert all(a < b for a, b in zip(sds, sds[1:]))
    at_horizon, later = f.predict(1.99 + 0.5, 0.5)[0][0, 0], f.predict(1.99 + 5.0, 0.5)[0][0, 0]
    assert at_horizon == pytest.approx(1500.0 + 10 * 2.49, abs=0.05) and later == at_horizon


# -- the clearance ----------------------------------------------------------------------------------------------

def _truth_axis(H, rho):
    return Ry(H / rho) @ np.array([0.0, 0.0, 1.0])


def test_clearance_kernel_is_the_fit_numpy_form(machine, section, floor):
    """The compiled clearance equals Fit.edge_clearances (the planner's NumPy form) at random poses and heads."""
    sc = SectionClearance(machine, section)
    rng = np.random.default_rng(7)
    for _ in range(50):
        pose = Pose(0.0, rng.uniform(-300, 300), rng.uniform(2000, 2800), *rng.uniform(-0.1, 0.1, 3))
        H, l_Y, l_S = rng.uniform(-1000, 1000), rng.uniform(1700, 2250), rng.uniform(1400, 2000)
        o3 = head_centre(machine, [H], [l_Y], [l_S])[0]
        a = _truth_axis(H, machine.geometry.pinion_radius)
        c = sc(o3, a, pose)
        R = pose.rotation
        o3_t, a_t = R @ o3 + pose.origin, R @ a
        ref = sc.fit.edge_clearances(np.array([o3_t[2], o3_t[1]]), np.array([a_t[2], a_t[1]]))
        assert c.clearance_mm == pytest.approx(ref.min(), abs=1e-9)
        assert c.edge == int(np.argmin(ref))
        ring = shapely.LinearRing(section.outline.exterior.coords)
        assert shapely.distance(shapely.Point(c.nearest), ring) < 1e-6          # on the design line
        assert c.nearest == pytest.approx(np.asarray(ring.interpolate(ring.project(shapely.Point(c.extreme))).coords)[0])


def test_clearance_is_the_outline_polygons_at_a_tilted_pose(machine, section):
    """Against shapely: the head outline (tip circles as 720-gons, pose applied point by point) inside the
    section is as far from the design line as the clearance says; outside, it crosses by -clearance."""
    sc = SectionClearance(machine, section)
    pose = Pose(12_000.0, 150.0, 2450.0, 0.04, -0.03, 0.05)
    ring = section.outline.exterior
    normal, offset = sc.fit.hull_edges
    for H, l_Y in ((0.0, 1900.0), (-300.0, 1950.0), (600.0, 2100.0), (-800.0, 1700.0), (0.0, 2290.0)):
        o3 = head_centre(machine, [H], [l_Y], [1800.0])[0]
        c = sc(o3, _truth_axis(H, machine.geometry.pinion_radius), pose)
        shape = outlines(machine, [H], [l_Y], [1800.0], view=pose.face, samples=720)[0]
        pts = shapely.get_coordinates(shape)
        by_vertices = np.min(offset - (pts @ normal.T).max(axis=0))
        assert c.clearance_mm == pytest.approx(by_vertices, abs=0.02)         # the 720-gon is 0.006 mm proud
        if c.clearance_mm > 0:
            assert section.outline.contains(shape)
            assert c.clearance_mm == pytest.approx(shapely.distance(shape, ring), abs=0.02)


def test_pose_of_a_section_is_its_face_view(machine, section):
    pose = Pose.of_section(-2400.0, 120.0, 0.05)
    p = head_centre(machine, [100.0, -500.0], [1900.0, 2000.0], [1600.0, 1800.0])
    assert np.allclose(pose.face(p), face_view(p, 0.05) - [120.0, -2400.0])
    assert Pose.parse([1, 2, 3, 0.1, 0.0, 0.0]) == Pose(1, 2, 3, 0.1)
    assert Pose.parse({"station": 5.0, "yaw": 0.01}) == Pose(station=5.0, yaw=0.01)
    for bad in ([1, 2], {"stations": 1}, [1, 2, 3, 9.0, 0, 0], "x"):
        with pytest.raises(InputError):
            Pose.parse(bad)


# -- the service ------------------------------------------------------------------------------------------------

def test_a_still_head_well_inside_is_ok_and_every_estimate_is_published(machine, section, floor):
    g, sink = guidance(machine, section, floor)
    for k in range(50):
        feed_still(g, 0.01 * k, 100.0 + 0.01 * k)
        g.update(100.0 + 0.01 * k)
    states = sink.of("state")
    assert [s["seq"] for s in states] == list(range(1, 51))
    assert {s["alarm"] for s in states} == {"ok"} and states[-1]["clearance_mm"] > 250
    assert sink.of("alarm") == [{**sink.of("alarm")[0], "alarm": "ok", "previous": None}]
    o3 = head_centre(machine, [0.0], [1900.0], [1700.0])[0]
    assert np.allclose(states[-1]["O3"], o3, atol=1e-9)


def test_bad_messages_are_counted_and_never_raise(machine, section, floor):
    g, sink = guidance(machine, section, floor)
    feed_still(g, 1.0, 1.0)
    g.update(1.0)
    bad = [("l_Y", b"\xff\xfe"), ("l_Y", "not json"), ("l_Y", "[1, 2]"), ("l_Y", '{"t": 1}'),
           ("l_Y", '{"t": 1.5, "value": "x"}'), ("l_Y", '{"t": 1.5, "value": true}'),
           ("l_Y", '{"t": 1.5, "value": NaN}'), ("l_Y", '{"t": Infinity, "value": 1900}'),
           ("nozzle", '{"t": 1.5, "value": 1}'), ("l_Y", '{"t": 1.5, "value": 9000}'),
           ("l_Y", '{"t": 1.0, "value": 1900}'), ("l_Y", '{"t": 0.5, "value": 1900}'),
           ("machine_pose", '{"t": 1.5, "value": [1, 2]}'), ("l_Y", '{"t": 1.5, "value": 1900, "x": 1}'),
           ("l_Y", "1e999999"), ("l_Y", '{"t": 1e400, "value": 1}')]
    for name, payload in bad:
        assert g.message(name, payload, 2.0) is False
    s = g.status(2.0)
    assert s["bad"] == {"size": 0, "json": 2, "schema": 6, "nan": 3, "unknown_sensor": 1, "out_of_bounds": 1,
                        "out_of_order": 1, "duplicate": 1, "pose": 1, "kinematics": 0}
    assert set(s["bad"]) == set(BAD_KINDS) and s["bad_total"] == len(bad)
    assert g.message("l_Y", '{"t": 1.5, "value": 1901}', 2.0) and g.update(2.0)["seq"] == 2
    json.dumps(s, allow_nan=False)


def test_deeply_nested_or_oversized_json_is_a_bad_message_not_the_end(machine, section, floor):
    """The reliability battery's payload (100 000 brackets deep) raised RecursionError out of the core, which
    ended the transport's worker.  Now it is refused unread (``size``: 200 kB against the 4096-byte bound);
    with the bound lifted it is parsed and refused as not a sample (orjson reads it; the standard library, which
    reads what orjson refuses, raises RecursionError: counted as ``json``).  Nested inside a sample's value,
    as a pose, or a number beyond the floats: refused, counted, and the next sample is an estimate."""
    deep = b"[" * 100000 + b"]" * 100000
    g, sink = guidance(machine, section, floor)
    feed_still(g, 1.0, 1.0)
    assert g.update(1.0)["seq"] == 1
    assert g.message("H", deep, 1.5) is False and g.bad["size"] == 1
    roomy, _ = guidance(machine, section, floor, tuning=Tuning(max_message_bytes=1 << 20))
    feed_still(roomy, 1.0, 1.0)
    assert roomy.update(1.0)["seq"] == 1
    inside = b'{"t": 2.0, "value": ' + b"[" * 5000 + b"]" * 5000 + b"}"
    for payload in (deep, b"[" * 5000 + b"]" * 5000, inside, '{"t": 2.0, "value": 1' + "0" * 400 + "}"):
        assert roomy.message("H", payload, 1.5) is False
    assert roomy.message("machine_pose", b'{"t": 2.0, "value": ' + b"[" * 5000 + b"]" * 5000 + b"}", 1.5) is False
    assert roomy.sample("l_Y", 10**400, 1900.0, 1.5) is False            # an integer time beyond the floats
    bad = roomy.status(1.5)["bad"]
    assert sum(bad.values()) == 6 and bad["json"] + bad["schema"] == 3 and bad["nan"] == 2 and bad["pose"] == 1
    for h in (g, roomy):
        feed_still(h, 2.0, 2.0)
        assert h.update(2.0)["seq"] == 2
    assert Tuning().max_message_bytes == 4096
    with pytest.raises(InputError, match="max_message_bytes"):
        Tuning(max_message_bytes=0)


def test_theta1_is_read_as_the_rack(machine, section, floor):
    (g, _), (ref, _) = guidance(machine, section, floor), guidance(machine, section, floor)
    for each in (g, ref):
        feed_still(each, 0.0, 0.0)
    g.sample("theta1", 0.01, 0.1, 0.01)
    ref.sample("H", 0.01, 0.1 * machine.geometry.pinion_radius, 0.01)
    assert g.update(0.01)["H"] == pytest.approx(ref.update(0.01)["H"], abs=1e-9)


def test_a_sensor_that_stops_is_stale_its_uncertainty_grows_and_it_comes_back(machine, section, floor):
    now = [0.0]
    g, sink = guidance(machine, section, floor, clock=lambda: now[0])
    for k in range(100):
        now[0] = 0.01 * k
        feed_still(g, now[0], now[0])
        g.update()
    for k in range(100, 200):                           # l_S stops
        now[0] = 0.01 * k
        for name, v in (("H", 0.0), ("l_Y", 1900.0), ("theta3", 0.0)):
            g.sample(name, now[0], v)
        g.update()
    last = sink.of("state")[-1]
    assert last["stale"] == ["l_S"] and last["sd"]["l_S"] > 10 * last["sd"]["l_Y"]
    s = g.status()
    assert s["health"] == "degraded" and s["sensors"]["l_S"]["stale"] and not s["sensors"]["l_Y"]["stale"]
    assert any("l_S: stale" in e for e in s["events"])
    now[0] = 2.0
    g.sample("l_S", 2.0, 1700.0)
    g.update()
    assert sink.of("state")[-1]["stale"] == [] and any("l_S: back" in e for e in g.status()["events"])


def test_a_time_jump_restarts_the_filter(machine, section, floor):
    g, sink = guidance(machine, section, floor)
    feed_still(g, 1000.0, 1.0)
    g.update(1.0)
    feed_still(g, 5.0, 2.0, l_Y=1950.0)                 # the PLC restarted its clock
    assert g.update(2.0)["l_Y"] == 1950.0 and g.status(2.0)["restarts"] == 4


def test_alarms_rise_and_clear_with_hysteresis(machine, section, floor):
    """A slew towards the wall: ok -> near -> overcut, and back; the alarm topic gets each change once."""
    tuning = Tuning(near_mm=40.0, hysteresis_mm=2.0)
    g, sink = guidance(machine, section, floor, tuning=tuning)
    sc = SectionClearance(machine, section)
    pose = g.pose
    t = np.arange(0.0, 16.0, 0.01)
    H = -600.0 * (1 - np.cos(np.pi * t / 8.0)) / 2
    for k in range(t.size):
        feed_still(g, t[k], t[k], H=H[k])
        g.update(t[k])
    alarms = [a["alarm"] for a in sink.of("alarm")]
    assert alarms == ["ok", "near", "overcut", "near", "ok"]
    o3 = head_centre(machine, H, np.full(H.size, 1900.0), np.full(H.size, 1700.0))
    true = np.array([sc(p, _truth_axis(h, 1500.0), pose).clearance_mm for p, h in zip(o3, H)])
    states = sink.of("state")
    est = np.array([s["clearance_mm"] for s in states])
    assert np.max(np.abs(est - true)) < 0.5             # no noise: the lag of a filter on a raised cosine
    first = next(s["t"] for s in states if s["alarm"] == "overcut")
    crossing = t[np.argmax(true < 0)]
    assert 0 <= first - crossing <= 0.011


# -- the log, the guidance file, the replay ---------------------------------------------------------------------

def test_the_log_holds_every_row_in_whole_rotated_files(machine, section, floor, tmp_path):
    log = ParquetLog(tmp_path / "g.parquet", flush_rows=100, rotate_rows=300)
    g, sink = guidance(machine, section, floor, log=log)
    for k in range(200):
        feed_still(g, 0.01 * k, 0.01 * k)
        g.update(0.01 * k)
    g.message("l_Y", "garbage", 3.0)
    log.close()
    files = sorted(tmp_path.glob("g.*.parquet"))
    assert [p.name for p in files] == [f"g.{i:05d}.parquet" for i in range(4)] and not list(tmp_path.glob("*.part"))
    table = ds.dataset(files).to_table().to_pydict()
    kinds = table["kind"]
    assert kinds.count("input") == 801 and kinds.count("state") == 200 and log.rows == 1001
    assert table["verdict"][-1] == "json" and table["seq"][kinds.index("state")] == 1
    assert g.status()["log"]["dropped"] == 0


def test_guidance_file(tmp_path):
    p = tmp_path / "g.toml"
    p.write_text('near_mm = 80.0\n[filter.l_Y]\nq = 10.0\n')
    t = load_guidance(p)
    assert t.near_mm == 80.0 and t.filters["l_Y"] == FilterTuning(0.2, 10.0, 200.0, 100.0)
    assert t.filters["H"] == DEFAULT_TUNING["H"] and t.stale_s == Tuning().stale_s
    p.write_text('near_m = 80.0\n')
    with pytest.raises(InputError, match="near_m"):
        load_guidance(p)
    p.write_text('[filter.l_Y]\nq = -1.0\n')
    with pytest.raises(InputError, match="filter.l_Y"):
        load_guidance(p)
    p.write_text('estimate_s = 0.002\nmax_message_bytes = 8192\n')
    assert (load_guidance(p).estimate_s, load_guidance(p).max_message_bytes) == (0.002, 8192)
    p.write_text('max_message_bytes = 8\n')
    with pytest.raises(InputError, match="max_message_bytes"):
        load_guidance(p)


def test_replay_stream(machine):
    cols = {"t": np.array([0.0, 10.0]), "H": np.array([0.0, 100.0]), "l_Y": np.array([1900.0, 1900.0]),
            "l_S": np.array([1700.0, 1800.0])}
    truth = Truth(cols)
    s = samples(truth, ReplayOptions(rate=50.0, quantum=0.5, dropout=0.2, stops={"l_S": 4.0}, seed=1), 1500.0)
    assert np.all(np.diff(s.t) >= 0) and s.names == ("H", "l_Y", "l_S", "theta3")
    counts = np.bincount(s.sensor, minlength=4)
    assert 0.7 * 500 < counts[0] < 0.9 * 500 and counts[2] < 0.9 * 200 and s.t[s.sensor == 2].max() <= 4.0
    h = s.sensor == 0
    assert np.allclose(s.value[h] / 0.5, np.round(s.value[h] / 0.5)) and np.all(np.abs(s.value[h] - s.truth[h]) <= 0.25)
    assert np.allclose(s.truth[h], 10.0 * s.t[h])
    with pytest.raises(InputError):
        Truth({"t": [0.0, 1.0], "l_Y": [1, 2], "l_S": [1, 2]})
    assert math.isclose(samples(truth, ReplayOptions(rate=10.0, noise=0.2), 1500.0).t.size / 4, 100, abs_tol=1)


def test_the_deviation_from_a_plan_is_the_distance_from_its_o3_path(machine, section, floor, tmp_path):
    """A plan directory's setpoints through runs.guide: on the path the deviation is 0; off it, the distance of
    O3 from the planned O3 polyline (shapely, from the same strokes through workspace.head_centre)."""
    from roadheader.runs.guide import GuideRequest, build_guidance

    H = np.linspace(-300.0, 300.0, 61)
    (tmp_path / "setpoints.csv").write_text("t,H,l_Y,l_S\n" + "\n".join(f"{0.1 * i},{h},1900.0,1700.0"
                                                                       for i, h in enumerate(H)))
    g = build_guidance(GuideRequest(machine=MACHINE, section=SECTION, plan=tmp_path))
    sink = Sink()
    g.sinks.append(sink)
    feed_still(g, 0.0, 0.0, H=100.0)
    assert g.update(0.0)["deviation_mm"] == pytest.approx(0.0, abs=1e-6)
    feed_still(g, 20.0, 20.0, H=100.0, l_Y=1910.0)             # 20 s on: the filters restart there
    state = g.update(20.0)
    line = shapely.LineString(g.pose.face(head_centre(machine, H, np.full(61, 1900.0), np.full(61, 1700.0))))
    assert state["deviation_mm"] == pytest.approx(line.distance(shapely.Point(state["O3_face"])), rel=1e-9)
    assert state["deviation_mm"] > 50


def test_a_streamed_pose_moves_the_section_under_the_head(machine, section, floor):
    """The machine 100 mm further right in its tunnel: the head is 100 mm nearer the right wall (its edge of
    least clearance); a yaw turns the head's outline with it (the clearance changes, O3 stays)."""
    g, sink = guidance(machine, section, floor)
    feed_still(g, 0.0, 0.0, H=-380.0)
    base = g.update(0.0)
    g.sample("machine_pose", 0.0, [0.0, 100.0, -floor, 0.0, 0.0, 0.0], 0.0)
    feed_still(g, 0.01, 0.01, H=-380.0)
    moved = g.update(0.01)
    assert moved["clearance_mm"] == pytest.approx(base["clearance_mm"] - 100.0, abs=1e-6)
    assert moved["O3_face"][0] == pytest.approx(base["O3_face"][0] + 100.0, abs=1e-6)
    g.sample("machine_pose", 0.0, {"offset": 100.0, "height": -floor, "yaw": 0.02}, 0.0)
    feed_still(g, 0.02, 0.02, H=-380.0)
    turned = g.update(0.02)
    assert turned["O3"] == pytest.approx(moved["O3"]) and abs(turned["clearance_mm"] - moved["clearance_mm"]) > 10
    assert g.status()["pose"]["source"] == "streamed"


def test_the_command_line_says_what_is_missing(tmp_path, capsys):
    from roadheader.cli.commands import run

    assert run(["guide", "-m", MACHINE]) == 2
    assert "guide needs --section, --mqtt" in capsys.readouterr().err
    assert run(["guide", "-m", MACHINE, "--section", SECTION, "--mqtt", "nowhere"]) == 2
    assert "HOST:PORT" in capsys.readouterr().err
    assert run(["guide", "replay", "-m", MACHINE, "--mqtt", "127.0.0.1:1"]) == 2
    assert "--scenario S, --plan DIR or --states F" in capsys.readouterr().err
    assert run(["guide", "replay", "-m", MACHINE, "--scenario", "cutting-cycle", "--mqtt", "127.0.0.1:1",
                "--stop", "l_Y"]) == 2
    assert "NAME@T" in capsys.readouterr().err


def test_a_non_convex_section_counts_its_pockets(machine, floor):
    """A roadway with a notch in its right wall: the head beside the notch is ok by the hull's edges; inside
    the notch's pocket it is -1 mm (as the planner counts it), found on the head's outline polygons."""
    from roadheader.planning.section import Section, polygon

    notch = polygon([(-2250, 0), (2250, 0), (2250, 1500), (1500, 1500), (1500, 2200), (2250, 2200),
                     (2250, 3500), (-2250, 3500)])
    section = Section("notched", notch)
    sc = SectionClearance(machine, section)
    assert len(sc.fit.pockets) == 1
    pose = Pose.of_section(floor, 0.0, 0.0)
    for H, expect_pocket in ((0.0, False), (-380.0, True)):
        strokes = (H, 1900.0, 1700.0)
        o3 = head_centre(machine, [H], [1900.0], [1700.0])[0]
        c = sc(o3, _truth_axis(H, machine.geometry.pinion_radius), pose, strokes)
        shape = outlines(machine, [H], [1900.0], [1700.0], view=pose.face)[0]
        assert (c.clearance_mm == -1.0) == expect_pocket == bool(shape.intersects(sc.fit.pockets[0]))


def test_replay_reads_a_scenario_a_plan_directory_or_a_state_file(tmp_path):
    from roadheader.io.tables import write_table
    from roadheader.runs.guide import ReplayRequest, replay_truth

    cols = {"t": np.array([0.0, 1.0, 2.0]), "H": np.array([0.0, 10.0, 30.0]), "H_dot": np.zeros(3),
            "l_Y": np.full(3, 1900.0), "l_S": np.full(3, 1700.0), "theta3": np.array([0.0, 2.0, 4.0])}
    write_table(tmp_path / "setpoints.csv", "csv", cols)
    write_table(tmp_path / "s.parquet", "parquet", cols)
    for kw in ({"plan": tmp_path}, {"states": tmp_path / "s.parquet"}):
        truth = replay_truth(ReplayRequest(machine=MACHINE, mqtt="127.0.0.1:1", **kw))
        assert truth.names == ("H", "l_Y", "l_S", "theta3") and truth.duration == 2.0
        assert np.allclose(truth.at("H", np.array([0.5, 1.5])), [5.0, 20.0])
    truth = replay_truth(ReplayRequest(machine=MACHINE, mqtt="127.0.0.1:1", scenario="paper-2016"))
    assert truth.slew in ("H", "theta1") and truth.duration == 40.0
    with pytest.raises(InputError, match="one run"):
        replay_truth(ReplayRequest(machine=MACHINE, mqtt="127.0.0.1:1", scenario="paper-2016", plan=tmp_path))


def test_a_stroke_at_its_end_stop_is_estimated_through_the_noise(machine, section, floor):
    """The sleeve held at its limit (1400 mm) with 0.2 mm noise: readings a little beyond it pass (the
    margin) and every sample makes an estimate; one 10 mm beyond is out of bounds."""
    g, sink = guidance(machine, section, floor)
    rng = np.random.default_rng(2)
    for k in range(200):
        feed_still(g, 0.01 * k, 0.01 * k, l_S=1400.0 + rng.normal(0.0, 0.2))
        g.update(0.01 * k)
    assert g.seq == 200 and g.bad["kinematics"] == 0 and g.bad["out_of_bounds"] == 0
    assert not g.sample("l_S", 2.5, 1390.0, 2.5) and g.bad["out_of_bounds"] == 1
