"""Closed-loop control (control/): the servo's step and frequency response against its own linearised, sampled
model (scipy.signal's zero-order hold and our own ``H (zI - F)^-1 G``; no python-control), gains the linear model
calls unstable refused with one line, and the feed governor on a short sump and traverse in two rocks (the plant
with the rock in the loop)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest

import roadheader as rh
from roadheader.control.cycle import (APPROACH, ControlOptions, Path, controller_figures, face_figures, head_front,
                                      run_cycle, trailing_mean)
from roadheader.control.governor import GovernorOptions
from roadheader.control.guard import Guard, GuardOptions, SensorModel, braking_speed
from roadheader.control.interface import PlantLink, Reading
from roadheader.control.servo import (ControlGains, Servo, check_gains, closed_loop, frequency_response, linearise,
                                      pressure_gain, step_response)
from roadheader.dynamics.plant import Plant
from roadheader.errors import InputError
from roadheader.guidance.pose import Pose
from roadheader.model.units import MM
from roadheader.planning.workspace import section_floor
from roadheader.runs.loads import rock_se_opt
from test_cli import assert_clean_error, run

BASE = rh.load_machine("transverse-72")
START = {"H": 0.0, "l_Y": 1900.0, "l_S": 1800.0}
PERFECT = SensorModel(noise=0.0, quantum=0.0, delay=0.0)
#: A 2.0 x 1.3 m rectangle: about the smallest section transverse-72's head fits with room for its passes.
SMALL = ('name = "small"\n[profile]\nshape = "rectangle"\nwidth = 2000.0\nheight = 1300.0\n'
         '[placement]\ncentre = 0.0\nheading = 0.0\n')


def settling(y: np.ndarray, period: float, band: float = 0.05) -> float:
    """The time after which a unit step's response stays within ``band`` of 1."""
    outside = np.flatnonzero(np.abs(1.0 - y) > band)
    return (outside[-1] + 1) * period if outside.size else 0.0


def test_a_setpoint_step_settles_as_the_linearised_loop_says():
    gains = ControlGains(kp=(2.0, 2.0, 2.0), ki=(0.0, 0.0, 0.0))
    plant = Plant(BASE, None, start=START)
    link = PlantLink(plant)
    servo = Servo.of(gains, plant.model, plant.x)
    step, n = np.array([20.0, 20.0, 20.0]), 400
    ref = np.array([START[k] for k in ("H", "l_Y", "l_S")]) + step
    y = np.empty((n, 3))
    for i in range(n):
        r = link.read()
        y[i] = [r.values[k] for k in ("H", "l_Y", "l_S")]
        link.command(servo.command(ref, np.zeros(3), y[i], servo.forces(r.values)), gains.period)
    measured = (y - (ref - step)) / step
    x0 = plant.model.start(**START)
    for k, lin in enumerate(linearise(plant.model, x0)):
        model = step_response(lin, gains, k, n)
        t_lin, t_plant = settling(model, gains.period), settling(measured[:, k], gains.period)
        # the bandwidth's own figure: a first-order loop at kp settles to 5 % in ln(20) / kp
        assert t_lin == pytest.approx(np.log(20) / gains.kp[k], rel=0.35)
        assert t_plant == pytest.approx(t_lin, rel=0.3), k
        assert np.abs(measured[:, k] - model).max() < 0.12, k


def test_the_closed_loop_frequency_response_agrees_with_the_linearised_loop():
    """Setpoint sines of 5 mm on every stroke (no feedforward, no integral), the plant's gain and phase against the
    sampled linear loop's (pressure feedback on), below and above the loops' ~0.3 Hz bandwidth."""
    gains = ControlGains(ki=(0.0, 0.0, 0.0))
    for f in (0.3, 1.0):
        plant = Plant(BASE, None, start=START)
        link = PlantLink(plant)
        servo = Servo.of(gains, plant.model, plant.x)
        r0, amp = np.array([START[k] for k in ("H", "l_Y", "l_S")]), 5.0
        t = np.arange(int(round(2.5 / f / gains.period))) * gains.period
        y = np.empty((t.size, 3))
        for i in range(t.size):
            r = link.read()
            y[i] = [r.values[k] for k in ("H", "l_Y", "l_S")]
            ref = r0 + amp * np.sin(2 * np.pi * f * t[i])
            link.command(servo.command(ref, np.zeros(3), y[i], servo.forces(r.values)), gains.period)
        m = t >= 0.5 / f                                                # two whole periods after the first half
        phasor = np.exp(2j * np.pi * f * t[m])
        for k, lin in enumerate(linearise(plant.model, plant.x)):
            measured = 2 * np.mean((y[m, k] - y[m, k].mean()) * np.conj(phasor)) / (-1j * amp)
            model = frequency_response(lin, gains, k, np.array([f]))[0]
            assert abs(measured) == pytest.approx(abs(model), rel=0.2), (f, k)
            assert np.angle(measured / model, deg=True) == pytest.approx(0.0, abs=6.0), (f, k)


def ringing(damping) -> tuple[float, float]:
    """A kick of the lift's valve (0.5 for two periods) with the servo holding: the damping ratio of the lift's
    ring-down in the plant (log decrement of the detrended swing over its first cycle) and of the linearised loop's
    lift mode."""
    gains = ControlGains(damping=damping)
    plant = Plant(BASE, None, start=START)
    link = PlantLink(plant)
    servo = Servo.of(gains, plant.model, plant.x)
    r0 = np.array([START[k] for k in ("H", "l_Y", "l_S")])
    for i in range(60):
        r = link.read()
        u = servo.command(r0, np.zeros(3), np.array([r.values[k] for k in ("H", "l_Y", "l_S")]), servo.forces(r.values))
        link.command(u + (np.array([0.0, 0.5, 0.0]) if i < 2 else 0.0), gains.period)
    lin = linearise(plant.model, plant.x)[1]
    F = closed_loop(lin, gains.kp[1], gains.ki[1], gains.period, 0, pressure_gain(lin, damping[1]),
                    gains.pressure_corner)[0]
    poles = np.log(np.linalg.eigvals(F).astype(complex)) / gains.period
    mode = poles[np.argmin(np.abs(poles.imag - lin.w_h))]                # the pole nearest the hydraulic mode
    t, d = plant.records.t[:plant.records.n], plant.records.x[:plant.records.n, 1] / MM - START["l_Y"]
    period = 2 * np.pi / abs(mode.imag)
    swings = []
    for k in range(2):
        m = (t >= 0.03 + k * period) & (t < 0.03 + (k + 1) * period)
        rest = d[m] - np.polyval(np.polyfit(t[m], d[m], 1), t[m])     # about the position loop's slow return
        swings.append(rest.max() - rest.min())
    return float(np.log(swings[0] / swings[1]) / (2 * np.pi)), float(-mode.real / abs(mode))


def test_the_pressure_feedback_damps_the_lift_mode_as_the_linearised_loop_says():
    bare, bare_lin = ringing((0.0, 0.0, 0.0))
    damped, damped_lin = ringing(ControlGains().damping)
    assert bare_lin < 0.01 and bare < 0.03                  # a closed critical-centre valve: the lift rings on
    assert damped_lin > 0.15
    assert damped >= 0.8 * damped_lin                        # the plant (its friction too) at least as damped


def test_gains_that_make_the_loop_unstable_are_refused_with_one_line():
    model = Plant(BASE, None, start=START).model
    x0 = model.start(**START)
    limits = check_gains(ControlGains(), model, x0)
    assert (np.asarray(ControlGains().kp) < 0.5 * limits).all()
    with pytest.raises(InputError) as exc:
        check_gains(ControlGains(kp=(2.0, 50.0, 2.0)), model, x0)
    assert "l_Y" in str(exc.value) and "\n" not in str(exc.value)
    with pytest.raises(InputError) as exc:                  # pressure feedback beyond what the valve's lag allows
        check_gains(ControlGains(damping=(0.15, 0.15, 1.0)), model, x0)
    assert exc.value.key == "damping" and "l_S" in str(exc.value) and "\n" not in str(exc.value)
    with pytest.raises(InputError):
        ControlGains(kp=(-1.0, 2.0, 2.0))
    with pytest.raises(InputError):
        ControlOptions.of({"control": {"kq": 1.0}})
    given = ControlOptions.of({"control": {"damping": [0.1, 0.2, 0.0], "pressure_corner": 2.0,
                                           "governor": {"power": 0.75, "peak": 0.6, "load": 0.8, "window": 0.5}}})
    assert given.gains.damping == (0.1, 0.2, 0.0) and given.governor.window == 0.5
    with pytest.raises(InputError):
        ControlGains(damping=(0.1, -0.2, 0.0))


def traverse(rock_name: str, web: float = 60.0, sump_rate: float = 10.0):
    """A sump of ``web`` mm at ``sump_rate`` mm/s, then a 300 mm slew at the plan's 37.5 mm/s, governed (the section
    far away)."""
    start = np.array([-300.0, 1900.0, 1700.0])
    rock = dataclasses.replace(rh.load_rock(rock_name), face_x=head_front(BASE, *start[:2], start[2] + APPROACH))
    section = rh.load_section("rect-4.5x3.5")
    pose = Pose.of_section(section_floor(BASE, section), 0.0, 0.0)
    return run_cycle(BASE, rock, Path.traverse(start, web, 0.0, 37.5, sump_rate), section, pose)


@pytest.mark.slow
def test_the_governor_holds_the_head_power_and_hard_rock_takes_longer():
    # soft_fast: sandstone-60 with the sump's rate (a ceiling: the governor holds the sump too) doubled
    soft, hard = traverse("sandstone-60"), traverse("limestone-100")
    soft_fast = traverse("sandstone-60", sump_rate=20.0)
    for c in (soft, hard, soft_fast):
        s = c.summary
        assert np.isnan(s["stalled_at"]) and not c.warnings              # at 37.5 mm/s open loop it would stall
        # the targets: above the installed power (its mean over a turn of the head) under 1 % of the cycle,
        # and at least 60 % of it on average while cutting -- or, where the rock asks less than that at the plan's
        # own rates (sandstone with the sump at 10 mm/s: a third of its cutting time is the sump, whose thin chips
        # ask 3.8 times the traverse's energy per m^3 and stay under 64 % of the power), the cycle at the plan's pace
        assert s["time_over_power"] < 0.01 * s["cycle_time"], s
        assert (s["power_mean_cutting"] >= 0.6 * s["power_installed"]
                or (c is soft and s["cycle_time"] < 1.15 * s["plan_time"])), s
        # where the governor holds the feed (the traverse after the sump), the mean power is its own
        tab = c.table
        slewing = ((tab["tau"] > c.path.sump_end) & (tab["tau"] < c.path.end)).to_numpy()
        dt = np.diff(tab["t"].to_numpy(), prepend=0.0)[slewing]
        assert np.dot(tab["P_motor"].to_numpy()[slewing], dt) / dt.sum() >= 0.6 * s["power_installed"]
        assert s["p_Y_peak"] < BASE.actuators.drives.cylinder_pressure
        assert s["tracking_error_max"] < 40.0
    assert hard.summary["cycle_time"] > 1.2 * soft.summary["cycle_time"]
    se = [rock_se_opt(rh.load_rock(r), BASE)[0] for r in ("sandstone-60", "limestone-100")]
    print({k: (round(soft.summary[k], 3), round(hard.summary[k], 3)) for k in soft.summary},
          "cycle ratio", hard.summary["cycle_time"] / soft.summary["cycle_time"], "SE_opt ratio", se[1] / se[0])


def test_the_tracking_error_after_the_sump_is_taken_in_path_time():
    # a governed sump at a quarter of its rate: 4 x the path's sump in machine time, its error 50 mm, the traverse's
    # 5 mm; machine time against the path's sump_end would count the sump's last three quarters as the traverse
    path = Path.traverse(np.array([-300.0, 1900.0, 1700.0]), 20.0, 0.0, 37.5, 10.0)
    t = np.arange(0.0, 4 * path.sump_end + path.end, 0.01)
    tau = np.where(t < 4 * path.sump_end, t / 4, t - 3 * path.sump_end)
    tab = pd.DataFrame({"t": t, "tau": np.minimum(tau, path.end), "p_a_Y": 10.0, "p_b_Y": 2.0,
                        "tracking_error": np.where(tau < path.sump_end, 50.0, 5.0)})
    log = {"t": t, "t_end": None, "clearance": np.full(t.size, 100.0), "s": np.ones(t.size)}
    got = controller_figures(tab, path, log)
    assert got["tracking_error_max"] == 5.0 and got["tracking_error_sump_max"] == 50.0


def test_the_mean_over_a_turn_is_the_trailing_window_mean():
    rng = np.random.default_rng(1)
    t = np.cumsum(rng.uniform(0.001, 0.003, 400))
    x = rng.normal(size=400)
    window = 0.15
    got = trailing_mean(t, x, window)
    # by hand: the samples held from each time to the next, over [t - window, t] clipped at t[0]
    fine = np.linspace(t[0], t[-1], 200001)
    held = x[np.searchsorted(t, fine, side="right") - 1]
    for i in (1, 30, 100, 399):
        a = max(t[i] - window, t[0])
        m = (fine >= a) & (fine < t[i])
        assert got[i] == pytest.approx(held[m].mean(), abs=0.02), i
    assert trailing_mean(t, np.full(400, 3.0), window) == pytest.approx(np.full(400, 3.0))


def test_cut_command_refuses_a_bad_web_with_one_line(capsys, tmp_path):
    code, _, err = run(capsys, "cut", "-m", "transverse-72", "-r", "sandstone-60", "--section", "rect-4.5x3.5",
                       "--web", "5000", "--out", str(tmp_path / "out"))
    assert_clean_error(code, err, "web")
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_cut_command_writes_the_drive_table_and_the_summary(capsys, tmp_path):
    section = tmp_path / "small.section.toml"
    section.write_text(SMALL)
    code, out, err = run(capsys, "cut", "-m", "transverse-72", "-r", "sandstone-60", "--section", str(section), "--web",
                         "60", "--out", str(tmp_path / "out"))
    assert code == 0, err
    summary = pd.read_csv(tmp_path / "out" / "cut_summary.csv").iloc[0]
    for key in ("cycle_time", "plan_time", "volume", "specific_energy", "icr_achieved", "icr_predicted",
                "power_installed", "power_mean_cutting", "power_peak", "time_over_power", "p_Y_peak",
                "tracking_error_max", "overcut_max", "undercut_area", "coverage", "plan_coverage", "coverage_of_plan",
                "plan_missed", "plan_overcut", "plan_coverage_outline"):
        assert np.isfinite(summary[key]), key
    assert summary["overcut_max"] <= 25.0                            # the bound, default sensors
    assert f"coverage {summary['coverage']:.3f} of the section, {summary['coverage_of_plan']:.3f} of what" in out
    assert f"{summary['plan_missed']:.2%} of that left standing" in out
    table = pd.read_csv(tmp_path / "out" / "drive.csv")
    assert {"s", "s_governor", "s_guard", "ref_H", "e_l_Y", "tracking_error"} <= set(table.columns)


def toward_the_wall(sensors: SensorModel, web: float | None = None, H0: float = 380.0, H1: float = 600.0,
                    rate: float = 37.5, hold: float = 3.0):
    """A slew from ``H0`` to ``H1`` mm of the rack at ``rate`` mm/s, across the right wall of rect-4.5x3.5 (at H =
    446 mm; from 380, 156 mm of clearance; to 600, about 500 mm in the face beyond it), after a sump: with no rock
    in reach (``web`` None: the face 500 mm ahead, a 5 mm sump at 50 mm/s), or of ``web`` mm into sandstone-60 at
    10 mm/s, governed; run until ``hold`` s after the path would have reached the wall at full speed.  The guard
    must stop the feed before the line and hold it there.  Returns the cycle, every tenth state of its table,
    their true clearances (the same clearance on exact strokes) and the rock's face figures (as cut_summary)."""
    start = np.array([H0, 1900.0, 1675.0])
    section = rh.load_section("rect-4.5x3.5")
    floor = section_floor(BASE, section)
    pose = Pose.of_section(floor, 0.0, 0.0)
    if web is None:
        face_x, web, sump = head_front(BASE, *start[:2], 1700.0) + 500.0, 5.0, 50.0
    else:
        face_x, sump = head_front(BASE, *start[:2], start[2] + APPROACH), 10.0
    rock = dataclasses.replace(rh.load_rock("sandstone-60"), face_x=face_x)
    path = Path.traverse(start, web, H1, rate, sump)
    timeout = path.sump_end + (446.0 - H0) / rate + hold
    cycle = run_cycle(BASE, rock, path, section, pose, ControlOptions(sensors=sensors), timeout=timeout)
    exact = Guard(BASE, section, pose, GuardOptions(), PERFECT)
    tab = cycle.table.iloc[::10]
    true = np.array([exact.reference(np.array(row)) for row in tab[["H", "l_Y", "l_S"]].to_numpy()])
    return cycle, tab, true, face_figures(cycle.drive.surface, section.placed(floor))


@pytest.mark.parametrize("sensors", [PERFECT, SensorModel()], ids=["perfect", "default"])
def test_the_guard_stops_the_feed_before_the_design_line_and_holds_it_there(sensors):
    cycle, tab, true, _ = toward_the_wall(sensors)
    assert "given up" in cycle.warnings[0]                            # the path ends beyond the line: held
    assert tab["s_guard"].iloc[-1] == 0.0 and tab["tau"].iloc[-1] < cycle.path.end
    o = GuardOptions()
    assert true.min() >= o.stop                                       # no over-cut, not even within the margin
    assert true[-1] < o.standoff                                      # it went up to the line, not stopped far off
    # held, not hunting: once stopped the feed does not restart (at most the setpoint creeps onto its margin), and
    # the slew is at rest (the old guard's feed toggled between 0 and 1 and the slew's mode rang into a +-10 mm
    # limit cycle, -41 mm at worst)
    stopped = np.flatnonzero(tab["s_guard"].to_numpy() == 0.0)
    after = tab.iloc[stopped[stopped > 10][0]:]
    assert after["s_guard"].max() < 0.01
    assert np.abs(after["H_dot"].to_numpy()[-50:]).max() < 1.0


@pytest.mark.parametrize("sensors, rate, worst", [(PERFECT, 10.0, 0.0), (SensorModel(), 37.5, 25.0)],
                         ids=["perfect-slow", "default"])
def test_no_over_cut_on_the_rock_where_the_slew_runs_into_the_wall(sensors, rate, worst):
    """Cutting: a 30 mm sump into sandstone-60 near the right wall, then the governed slew into it; over-cut as
    the cut rock's surface shows it (cut_summary's overcut_max)."""
    cycle, tab, true, face = toward_the_wall(sensors, web=30.0, H0=420.0, H1=480.0, rate=rate, hold=4.0)
    assert tab["n_cutting"].max() > 0 and np.isnan(cycle.summary["stalled_at"])
    assert tab["s_guard"].iloc[-1] == 0.0                            # it reached the line and was held there
    assert face["overcut_max"] <= worst
    if worst == 0.0:
        assert true.min() >= 0.0                                      # not even the head's outline crossed
    print(face, true.min(), cycle.summary["tracking_error_max"])


def test_the_plans_figures_compare_the_cycles_cut_with_its_path_followed_exactly_cell_by_cell():
    """plan_figures against two independent cuts of a short cycle (a sump and a traverse, governed): the plant's
    cut is what the cutting kernel makes of the drive table's strokes (H, l_Y, l_S, theta3, every state) on the
    plant's grid, to the cell; and what the path cuts followed exactly is what the kernel makes of the
    controller's setpoints (the table's ref_H, ref_l_Y, ref_l_S held over each period, every state) with the head
    at the cycle's theta3, to 0.1 % of the cells.  coverage_of_plan and plan_missed from those two cuts agree."""
    from roadheader.control.cycle import _cells, plan_figures
    from roadheader.cutting.loads import LoadsRun
    from roadheader.dynamics.plant import head_reach

    start = np.array([-300.0, 1900.0, 1700.0])
    section = rh.load_section("rect-4.5x3.5")
    floor = section_floor(BASE, section)
    rock = dataclasses.replace(rh.load_rock("sandstone-60"), face_x=head_front(BASE, *start[:2], start[2] + APPROACH))
    path = Path.traverse(start, 60.0, -200.0, 37.5, 20.0)
    cycle = run_cycle(BASE, rock, path, section, Pose.of_section(floor, 0.0, 0.0), ControlOptions())
    tab, plant = cycle.table, cycle.drive.surface

    def recut(strokes):
        run = LoadsRun(BASE, {"t": tab["t"].to_numpy(), "theta3": tab["theta3"].to_numpy(),
                              **{k: tab[c].to_numpy() for k, c in zip(("H", "l_Y", "l_S"), strokes)}}, rock,
                       extent=head_reach(BASE, cycle.drive.model.limits))
        for _ in run:
            pass
        assert (run.surface.z0, run.surface.y0, run.surface.x.shape) == (plant.z0, plant.y0, plant.x.shape)
        return np.asarray(run.surface.x) > rock.face_x + 1.0

    placed = section.placed(floor)
    inside = _cells(plant, placed)[1]
    cut = np.asarray(plant.x) > rock.face_x + 1.0
    assert np.array_equal(recut(("H", "l_Y", "l_S")), cut)               # the plant cuts what its strokes cut
    exact = recut(("ref_H", "ref_l_Y", "ref_l_S")) & inside
    planned = np.count_nonzero(exact)
    assert planned > 10_000
    s = plan_figures(BASE, cycle, placed)
    # 72963 cells against 72944; coverage_of_plan 1.0528 against 1.0530, plan_missed 0.01786 against 0.01805 (the
    # start's sump and the governed traverse's transients: a short cycle, not the 99 % of a whole section)
    assert s["plan_coverage"] * np.count_nonzero(inside) == pytest.approx(planned, rel=1e-3)
    assert s["coverage_of_plan"] == pytest.approx(np.count_nonzero(cut & inside) / planned, rel=1e-3)
    assert s["plan_missed"] == pytest.approx(np.count_nonzero(exact & ~cut) / planned, abs=1e-3)


def test_what_a_path_cuts_followed_exactly_does_not_hang_on_its_sampling():
    """path_surface (what the plan covers, on the rock) on the plant's sampling: the traverse's face cut at the
    plant's step (DEFAULT_DT, the head at 40 rpm = 4.2 rad/s) against an eighth of it (the kernel sweeps the picks'
    footprints between the states): the same cells cut, to 0.15 % (at 5 ms 0.3 % short)."""
    from roadheader.control.cycle import path_surface
    from roadheader.dynamics.plant import DEFAULT_DT

    start = np.array([-300.0, 1900.0, 1700.0])
    rock = dataclasses.replace(rh.load_rock("sandstone-60"), face_x=head_front(BASE, *start[:2], start[2] + APPROACH))
    path = Path.traverse(start, 60.0, -200.0, 37.5, 20.0)
    cut = []
    for step in (DEFAULT_DT, DEFAULT_DT / 8):
        t = np.arange(0.0, path.end + 0.5 * step, step)
        s = path_surface(BASE, path, rock, t, t, 4.2 * t)
        cut.append(np.count_nonzero(s.x > s.face_x + 1.0))
    print(cut)
    assert cut[0] > 10_000 and cut[0] == pytest.approx(cut[1], rel=1.5e-3)


@pytest.mark.slow
@pytest.mark.parametrize("rock, sensors, power, worst", [("coal-20", SensorModel(), 0.9, 25.0),
                                                         ("sandstone-60", SensorModel(), 0.9, 25.0),
                                                         ("sandstone-60", PERFECT, 0.45, 0.0)],
                         ids=["coal-default", "sandstone-default", "sandstone-perfect-slow"])
def test_a_whole_small_section_has_no_over_cut_and_the_plans_coverage(rock, sensors, power, worst, tmp_path):
    """The automatic cycle of a 2.0 x 1.3 m rectangle (about the smallest transverse-72's head fits with room for
    its passes; plan 60 s) with a 60 mm web: over-cut on the rock at most 25 mm with the default sensors (the
    issue's bound), none with perfect sensors and a slow feed (the governor's power setpoint halved); the rock's
    coverage at least 99 % of what the plan covers (coverage_of_plan: the path followed exactly on the same rock,
    measured as the cycle's)."""
    path = tmp_path / "small.section.toml"
    path.write_text(SMALL)
    control = ControlOptions(sensors=sensors, governor=GovernorOptions(power=power))
    cut = rh.cut(BASE, rh.load_rock(rock), rh.load_section(str(path)), control=control, web=60.0)
    s = cut.summary
    assert not cut.warnings and np.isnan(s["stalled_at"])
    print(rock, {k: round(float(s[k]), 4) for k in ("cycle_time", "plan_time", "overcut_max", "coverage",
                                                     "plan_coverage", "coverage_of_plan", "plan_missed", "plan_overcut",
                                                     "tracking_error_max",
                                                     "clearance_min")})
    assert s["overcut_max"] <= worst
    # the 99 %, one-sided: the path's cut cells the cycle leaves standing (on its own timing, so that only
    # the tracking differs); the ratio bounded above too (the cycle cuts no more than a little beyond its path)
    assert s["plan_missed"] <= 0.01 and 0.99 <= s["coverage_of_plan"] <= 1.02
    # the plan's face-view outline overstates what its path cuts into a planar face (the boom's arc, not the web)
    assert s["plan_coverage_outline"] > s["plan_coverage"] + 0.03


def test_the_braking_speed_stops_within_the_distance():
    for d, T, a in [(10.0, 0.1, 250.0), (0.01, 0.01, 250.0), (300.0, 0.0, 100.0)]:
        v = braking_speed(d, T, a)
        assert v * T + v * v / (2 * a) == pytest.approx(d, rel=1e-12)
    assert braking_speed(0.0, 0.1, 250.0) == braking_speed(-3.0, 0.1, 250.0) == 0.0


class _Line:
    """A path in the guard's terms (``at``, the setpoints first): from ``start`` at ``rate`` ``(3,)`` mm/s."""

    def __init__(self, start, rate):
        self.start, self.rate = np.asarray(start, dtype=float), np.asarray(rate, dtype=float)

    def at(self, tau):
        return self.start + self.rate * tau, self.rate


def test_the_setpoint_decelerates_at_the_limit_and_stops_at_the_margin():
    """An ideal head on its setpoint (perfect sensors, no plant), the path slewing into the right wall of
    rect-4.5x3.5 at the plan's 37.5 mm/s: the setpoint's clearance falls to the margin and no further, its rate
    of approach never exceeds the braking law's (so its deceleration stays within ``decel``), and the factor
    rises no faster than the ramp."""
    section = rh.load_section("rect-4.5x3.5")
    pose = Pose.of_section(section_floor(BASE, section), 0.0, 0.0)
    o = GuardOptions()
    guard = Guard(BASE, section, pose, o, PERFECT, period=0.01)
    path = _Line([380.0, 1900.0, 1675.0], [37.5, 0.0, 0.0])
    tau, c, s = 0.0, [], []
    for i in range(600):
        q = path.at(tau)[0]
        s.append(guard.limit(Reading(0.01 * i, dict(zip(("H", "l_Y", "l_S"), q))), path, tau))
        c.append(guard.reference(q))
        tau += s[-1] * 0.01
    c, s = np.array(c), np.array(s)
    assert c.min() >= o.margin - 1e-6 and c[-1] < o.margin + 0.1 and s[-1] < 1e-3   # stopped at the margin
    v = -np.diff(c) / 0.01                                                           # mm/s towards the line
    allowed = np.array([braking_speed(x - o.margin, 0.01, o.decel) for x in c[:-1]])
    assert (v <= allowed * 1.05 + 1.0).all()
    assert np.diff(s).max() <= 0.01 / o.ramp + 1e-12


def test_the_guards_setpoint_clearances_in_one_call_are_each_ones_alone():
    """Guard.reference batches a period's setpoints into one kinematics call: each clearance bit for bit what the
    setpoint gives alone, which the cycle's tests hold to the head's true clearance."""
    section = rh.load_section("rect-4.5x3.5")
    guard = Guard(BASE, section, Pose.of_section(section_floor(BASE, section), 0.0, 0.0), GuardOptions(), PERFECT)
    q = np.array([[440.0, 1900.0, 1675.0], [-300.0, 1700.0, 1700.0], [0.0, 2100.0, 1650.0], [439.5, 1900.0, 1675.0]])
    batch = guard.reference(q)
    assert batch.shape == (4,) and batch.tolist() == [guard.reference(row) for row in q]
    assert isinstance(guard.reference(q[0]), float) and batch[0] < batch[1]   # the first nearest the right wall


def test_a_head_past_the_line_pulls_its_setpoint_inside_and_drops_the_integral_that_pushed_it():
    section = rh.load_section("rect-4.5x3.5")
    pose = Pose.of_section(section_floor(BASE, section), 0.0, 0.0)
    o = GuardOptions()
    guard = Guard(BASE, section, pose, o, PERFECT)
    ref = np.array([440.0, 1900.0, 1675.0])                     # about 20 mm inside the right wall
    head = ref + np.array([10.0, 0.0, 0.0])                     # 4 mm of the rack past the wall: ~13 mm beyond
    guard.update(Reading(0.0, dict(zip(("H", "l_Y", "l_S"), head))))
    assert guard.c < o.stop
    towards, away = np.array([50.0, 0.0, 0.0]), np.array([-50.0, 0.0, 0.0])   # the slew's, +H towards the wall
    moved = guard.clamp(ref, towards, (0.1, 0.1, 0.1))
    # to first order the setpoint's clearance rises by pull times the head's excursion past stop
    assert guard.reference(moved) - guard.reference(ref) == pytest.approx(o.pull * (o.stop - guard.c), rel=0.02)
    assert towards[0] == 0.0                                    # the integral that pushed the head out: dropped
    guard.clamp(ref, away, (0.1, 0.1, 0.1))
    assert away[0] == -50.0                                     # one that pulls it back: kept
    inside = Guard(BASE, section, pose, o, PERFECT)
    inside.update(Reading(0.0, dict(zip(("H", "l_Y", "l_S"), ref))))
    kept = np.array([50.0, -20.0, 0.0])
    assert (inside.clamp(ref, kept, (0.1, 0.1, 0.1)) == ref).all() and kept[0] == 50.0


def test_the_removal_profile_is_the_envelope_cap_beyond_the_face():
    """The head's envelope at one pose (H = 0: its axis along z) placed 60 mm into a planar face: the dexel sweep's
    volume against the closed-form integral over the head's stations of the circular segments beyond the face."""
    from roadheader.control.removal import head_profiles, removal_profile
    from roadheader.planning.workspace import head_centre

    strokes = np.array([[0.0, 1900.0, 1800.0]] * 2)
    o3 = head_centre(BASE, *strokes[:1].T)[0]
    heads = head_profiles(BASE, 1.0)
    face_x = o3[0] + max(rho.max() for _, rho in heads) - 60.0
    exact = 0.0
    for a, rho in heads:
        d = np.clip(o3[0] + rho - face_x, 0.0, None)
        segment = rho ** 2 * np.arccos(1 - d / rho) - (rho - d) * np.sqrt(2 * rho * d - d ** 2)
        exact += float(np.sum(0.5 * (segment[1:] + segment[:-1]) * np.diff(a)))
    errors = []
    for cell in (20.0, 10.0, 5.0):
        prof = removal_profile(BASE, np.array([0.0, 1.0]), strokes, face_x, cell=cell)
        errors.append(prof.volume[0] / exact - 1)
        assert prof.rate.max() == pytest.approx(0.0, abs=1e-6 * exact)         # standing still it removes nothing
    # each cell takes the largest front over its width: over by O(cell) (measured 5.4, 3.6, 1.0 %), converging
    assert errors[0] > errors[1] > errors[2] > 0 and errors[2] < 0.02, errors
