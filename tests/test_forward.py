"""Forward dynamics with the hydraulic drives (dynamics/forward.py, dynamics/hydraulic.py, dynamics/drive.py):
each check compares the model with an independent computation -- the inverse dynamics (itself checked against
Pinocchio), the orifice law and the hydraulic natural frequency by hand, the energy balance, SciPy's Radau, the
open-loop cutting loads of the same states."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import roadheader as rh
from roadheader.cutting.loads import cutting_loads
from roadheader.dynamics import hydraulic as hk
from roadheader.dynamics.drive import drive
from roadheader.dynamics.forward import MPA, Commands, ForwardModel
from roadheader.dynamics.plant import head_reach
from roadheader.errors import InputError, OutOfBoundsError
from roadheader.model.actuators import CylinderDrive
from roadheader.model.bodies import Dynamics

BASE = rh.load_machine("transverse-72")


#: A drive's keys without shock reliefs of its own (the [hydraulics] table's alone).
TABLE_RELIEFS = dict(relief_pressure=None, relief_override=None, relief_flow=None)


def variant(machine=BASE, *, gravity=None, **hydraulics):
    """``machine`` with some [hydraulics] keys changed (``lift={...}`` etc. change a drive's keys)."""
    h = machine.actuators.hydraulics
    changes = {}
    for key, value in hydraulics.items():
        if key in ("slew", "lift", "sleeve"):
            changes[key] = dataclasses.replace(getattr(h, key), **value)
        else:
            changes[key] = value
    act = dataclasses.replace(machine.actuators, hydraulics=dataclasses.replace(h, **changes))
    dyn = machine.dynamics if gravity is None else Dynamics(machine.dynamics.bodies, gravity=gravity)
    return machine.replace(actuators=act, dynamics=dyn)


def ideal(machine=BASE, **kw):
    """No leakage and no friction on any drive."""
    free = dict(leakage=0.0, friction_coulomb=0.0, friction_viscous=0.0)
    return variant(machine, slew=free, lift=free, sleeve=free, **kw)


def random_commands(rng, duration, k=12):
    t = np.sort(rng.uniform(0, duration, k))
    t[0] = 0.0
    return Commands(t, rng.uniform(-0.6, 0.6, (k, 3)))


def test_round_trip_with_the_inverse_dynamics():
    """A forward run's states through inverse_dynamics give back the forward model's net actuator forces."""
    rng = np.random.default_rng(7)
    d = drive(BASE, random_commands(rng, 3.0), duration=3.0)
    tab = d.table
    states = {k: tab[k].to_numpy() for k in ("H", "H_dot", "H_ddot", "l_Y", "l_Y_dot", "l_Y_ddot", "l_S", "l_S_dot",
                                               "l_S_ddot", "theta3", "omega3", "alpha3")}
    inv = rh.inverse_dynamics(BASE, states)
    assert abs(tab["H_dot"]).max() > 20 and abs(tab["l_Y_dot"]).max() > 10 and abs(tab["l_S_dot"]).max() > 10
    for X in ("H", "Y", "S"):
        forward_force = tab[f"F_{X}"].to_numpy() + tab[f"F_stop_{X}"].to_numpy()
        peak = np.abs(forward_force).max()
        np.testing.assert_allclose(inv[f"F_{X}"], forward_force, rtol=0, atol=1e-6 * peak)
    # the head: the motor's torque (off: none) less what spins the drive's reflected inertia
    head = tab["T_motor"].to_numpy() - BASE.actuators.drives.drive_inertia * tab["alpha3"].to_numpy()
    assert np.abs(head).max() > 10.0
    np.testing.assert_allclose(inv["T3"], head, rtol=0, atol=1e-6 * np.abs(head).max())


def test_mass_matrix_is_symmetric_positive_definite_and_gives_the_bodies_kinetic_energy():
    """v^T M v / 2 against the bodies' own kinetic energy from the link motion (m v_c^2 + omega I omega) / 2."""
    m = ForwardModel.of(BASE)
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = m.start(rng.uniform(-1000, 1000), rng.uniform(1700, 2250), rng.uniform(1450, 1950), rng.uniform(-3, 3))
        v = rng.normal(0, [0.05, 0.03, 0.03, 3.0])
        x[hk.V0:hk.V0 + 4] = v
        M = m.mass_matrix(x)
        np.testing.assert_allclose(M, M.T, rtol=1e-12, atol=1e-9)
        assert np.linalg.eigvalsh(M).min() > 0
        res = rh.forward(rh.load_machine("transverse-72"), {"H": x[0] * 1e3, "H_dot": v[0] * 1e3, "l_Y": x[1] * 1e3,
                                                             "l_Y_dot": v[1] * 1e3, "l_S": x[2] * 1e3,
                                                             "l_S_dot": v[2] * 1e3, "theta3": x[3], "omega3": v[3]})
        links = res.links.pack()[0]
        ke = 0.5 * BASE.actuators.drives.drive_inertia * v[3] ** 2
        for b, body in enumerate(BASE.dynamics.bodies):
            R = links[b, 3:12].reshape(3, 3)
            w = links[b, 12:15]
            vc = links[b, 18:21] * 1e-3 + np.cross(w, R @ body.com * 1e-3)
            Iw = R @ body.tensor @ R.T
            ke += 0.5 * body.mass * vc @ vc + 0.5 * w @ Iw @ w
        assert 0.5 * v @ M @ v == pytest.approx(ke, rel=1e-9)


def test_static_hold_drifts_only_by_the_leakage():
    """At rest with the valves closed: no drift beyond the integrator's tolerance without leakage; with leakage,
    the drift the leak flow explains."""
    closed = Commands(np.array([0.0]), np.zeros((1, 3)))
    d = drive(ideal(), closed, duration=60.0, dt=0.01)
    for s in ("H", "l_Y", "l_S"):
        assert np.ptp(d.table[s]) < 1e-3, s                       # mm over 60 s
    leaky = drive(BASE, closed, duration=60.0, dt=0.01)
    assert np.ptp(leaky.table["l_Y"]) > 10 * np.ptp(d.table["l_Y"])


def test_steady_speed_against_the_orifice_law_by_hand():
    """A constant opening, no load (no gravity), no friction: the sleeve's speed is K u sqrt((A_a p_s - A_b p_t) /
    (A_a^3 + A_b^3)), from Q_a = K u sqrt(p_s - p_a) = A_a v, Q_b = K u sqrt(p_b - p_t) = A_b v, p_a A_a = p_b A_b."""
    m = ideal(gravity=[0.0, 0.0, 0.0])
    u = 0.4
    d = drive(m, Commands(np.array([0.0]), np.array([[0.0, 0.0, u]])), duration=1.5, start={"l_S": 1450.0})
    h = m.actuators.hydraulics
    Aa, Ab = (a * 1e-6 for a in h.sleeve.areas)
    K = h.sleeve.valve_flow / 6e4 / np.sqrt(h.sleeve.valve_dp * MPA)
    p_s, p_t = d.table["p_s"].iloc[-1] * MPA, h.tank_pressure * MPA
    v = K * u * np.sqrt((Aa * p_s - Ab * p_t) / (Aa**3 + Ab**3))
    assert d.table["l_S_dot"].iloc[-1] == pytest.approx(v * 1e3, rel=2e-3)
    assert h.supply_pressure * MPA - p_s < h.compensator_band * MPA   # the pump keeps the supply


def test_hydraulic_natural_frequency_of_the_lift():
    """A small valve pulse on the lift, the boom at rest: it rings at sqrt(beta (A_a^2/V_a + A_b^2/V_b) / m_eff),
    m_eff the mass reflected to the cylinder (the mass matrix, the freely turning head eliminated)."""
    m = ideal()
    cmd = Commands(np.array([0.0, 0.05, 0.08]), np.array([[0, 0, 0], [0, 0.05, 0], [0, 0, 0]], dtype=float))
    d = drive(m, cmd, duration=1.6, dt=0.0005)
    model = ForwardModel.of(m)
    x = d.x[-1].copy()
    M = model.mass_matrix(x)
    m_eff = M[1, 1] - M[1, 3] ** 2 / M[3, 3]
    h = m.actuators.hydraulics
    Aa, Ab = (a * 1e-6 for a in h.lift.areas)
    lY, (lo, hi) = x[1], model.limits[1] * 1e-3
    Va, Vb = h.lift.dead_volume_a * 1e-3 + Aa * (lY - lo), h.lift.dead_volume_b * 1e-3 + Ab * (hi - lY)
    omega = np.sqrt(h.bulk_modulus * MPA * (Aa**2 / Va + Ab**2 / Vb) / m_eff)
    t, v = d.table["t"].to_numpy(), d.table["l_Y_dot"].to_numpy()
    after = t > 0.2
    crossings = t[after][1:][np.diff(np.sign(v[after])) != 0]
    measured = np.pi / np.diff(crossings).mean()
    assert measured == pytest.approx(omega, rel=0.05)


@pytest.mark.slow
def test_energy_balances_with_and_without_the_rock():
    rng = np.random.default_rng(11)
    d = drive(BASE, random_commands(rng, 4.0), duration=4.0)
    e = d.energy.iloc[-1]
    assert e["pump"] > 1e4
    assert abs(e["residual"]) < 1e-3 * e["pump"]
    sump = Commands(np.array([0.0, 0.5]), np.array([[0, 0, 0], [0, 0, 0.6]], dtype=float))
    c = drive(BASE, sump, rh.load_rock("sandstone-60"), duration=2.5, start={"H": 0.0, "l_Y": 1900.0, "l_S": 1400.0})
    e = c.energy.iloc[-1]
    assert e["cutting"] > 1e4                                    # it cut
    assert abs(e["residual"]) < 1e-3 * (e["pump"] + e["motor"])


@pytest.mark.slow
def test_the_rock_in_the_loop_gives_the_open_loop_loads_of_its_states_and_hard_rock_slows_the_machine():
    sump = Commands(np.array([0.0, 0.3]), np.array([[0, 0, 0], [0, 0, 0.15]], dtype=float))
    start = {"H": 0.0, "l_Y": 1900.0, "l_S": 1400.0}
    soft = drive(BASE, sump, rh.load_rock("sandstone-60"), duration=3.0, start=start)
    tab = soft.table
    states = {k: tab[k].to_numpy() for k in ("H", "H_dot", "H_ddot", "l_Y", "l_Y_dot", "l_Y_ddot", "l_S", "l_S_dot",
                                               "l_S_ddot", "theta3", "omega3", "alpha3")}
    columns = {"t": tab["t"].to_numpy(), **states}
    # on the drive's grid (the strokes' reach): the same kernel, states and steps give the same loads
    loads = cutting_loads(BASE, columns, rh.load_rock("sandstone-60"), extent=head_reach(BASE, soft.model.limits))
    assert tab["n_cutting"].max() > 0 and soft.summary["stalled_at_s"] is None
    np.testing.assert_allclose(loads.T3_cut, tab["T3_cut"], rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(loads.P_cut, tab["P_cut"], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(loads.dV, tab["dV"], rtol=1e-9, atol=1e-6)
    # on loads' own grid (the path's reach), a point on a cell's edge may round the other way at the odd state
    own = cutting_loads(BASE, columns, rh.load_rock("sandstone-60"))
    same = np.isclose(own.T3_cut, tab["T3_cut"], rtol=1e-9, atol=1e-6)
    assert same.mean() > 0.995
    assert own.summary.energy == pytest.approx(soft.summary["cutting_energy_kernel_kJ"] * 1e3, rel=1e-3)
    hard = drive(BASE, sump, rh.load_rock("limestone-100"), duration=3.0, start=start)
    h = hard.table
    common = min(len(h), len(tab)) - 1
    in_rock = (tab["n_cutting"] > 0).to_numpy()[:common] & (h["n_cutting"] > 0).to_numpy()[:common]
    assert in_rock.sum() > 100
    assert h["omega3"].to_numpy()[:common][in_rock].mean() < tab["omega3"].to_numpy()[:common][in_rock].mean()
    assert h["l_S"].iloc[common] < tab["l_S"].iloc[common]


@pytest.mark.slow
def test_a_head_that_pulls_out_stops_the_run_with_its_cut_state():
    fast = Commands(np.array([0.0, 0.3]), np.array([[0, 0, 0], [0, 0, 0.6]], dtype=float))
    d = drive(BASE, fast, rh.load_rock("sandstone-60"), duration=4.0, start={"H": 0.0, "l_Y": 1900.0, "l_S": 1400.0})
    assert d.summary["stalled_at_s"] is not None and d.table["t"].iloc[-1] == d.summary["stalled_at_s"]
    assert "stalled" in d.warnings[0] and "breakdown torque" in d.warnings[0]
    assert d.table["n_cutting"].iloc[-1] > 0                           # the last state was cut too


@pytest.mark.slow
def test_two_integrators_agree_on_a_cutting_run():
    """SDIRK2 at the run's step against SciPy's Radau at tight tolerance, the rock's wrench of each step held over
    it for both (the coupling is the drive's; what is compared is the integration)."""
    sump = Commands(np.array([0.0, 0.2]), np.array([[0, 0, 0], [0.2, -0.1, 0.6]], dtype=float))
    d = drive(BASE, sump, rh.load_rock("sandstone-60"), duration=1.4, start={"H": 0.0, "l_Y": 1900.0, "l_S": 1400.0})
    model = d.model
    t = d.table["t"].to_numpy()
    assert d.table["n_cutting"].max() > 0
    W = d.wrench                                                  # the rock's wrench at each state, held after it
    x = d.x[0].copy()
    for i in range(t.size - 1):
        f = model.function(sump, W[i])
        sol = solve_ivp(f, (t[i], t[i + 1]), x, method="Radau", rtol=1e-9, atol=hk.ATOL * 1e-2)
        x = sol.y[:, -1]
    # against each state's range over the run: SDIRK2 at 2 ms resolves the boom's ringing (19 Hz sleeve, omega h =
    # 0.24) to a phase error of a few 1e-3 per period, which the comparison sees
    scale = np.ptp(d.x, axis=0) + hk.ATOL * 1e3
    err = np.abs(x - d.x[-1]) / scale
    assert err[hk.Q0:hk.Q0 + 3].max() < 5e-3
    assert err[hk.P0:hk.P0 + 7].max() < 2e-2


def test_relief_caps_the_chambers_and_the_end_stops_hold():
    # the pump set above the relief: the supply relief caps it (a relief passes relief_flow at its override: sized,
    # as reliefs are, for more than the pump's flow, since a cylinder driven into its stop surges back)
    m = variant(supply_pressure=30.0, relief_pressure=22.0, relief_override=1.0, relief_flow=500.0, lift=TABLE_RELIEFS)
    push = Commands(np.array([0.0]), np.array([[0.0, 0.0, 1.0]]))
    d = drive(m, push, duration=3.0, start={"l_S": 1800.0})
    p = d.table[[f"p_{s}_{X}" for s in "ab" for X in "HYS"] + ["p_s"]].to_numpy()
    assert p.max() <= 22.0 + 1.0 + 1e-6
    assert d.table["p_s"].max() > 22.0                              # it did rise to the relief
    # the sleeve driven full into its end: the stop holds
    assert d.table["l_S"].max() < 2000.0 + 1.0
    assert d.summary["time_at_relief_s"] > 0
    # an external load pushing a closed valve's cylinder: 100 kN down on the head, the lift valve closed (SciPy's
    # Radau on the model's right-hand side: the load is a constant wrench)
    model = ForwardModel.of(BASE)
    x0 = model.start(0.0, 1900.0, 1700.0)
    f = model.function(Commands(np.array([0.0]), np.zeros((1, 3))), wrench=[0.0, -1.0e5, 0.0, 0.0, 0.0, 0.0])
    sol = solve_ivp(f, (0.0, 0.4), x0, method="Radau", rtol=1e-6, atol=hk.ATOL * 10, max_step=0.01)
    p_cap = sol.y[hk.P0 + 2] / MPA
    relief, override, _ = BASE.actuators.hydraulics.port_relief("lift")
    assert p_cap.max() > relief                                       # the lift's shock relief opened
    assert p_cap.max() <= relief + override
    assert sol.y[hk.Q0 + 1, -1] < x0[hk.Q0 + 1] - 1e-3                # and the boom gave way through it


def test_bad_inputs_get_one_line():
    with pytest.raises(OutOfBoundsError, match=r"row 2 .*u_Y = 1\.5 is outside \[-1, 1\]"):
        Commands(np.array([0.0, 1.0]), np.array([[0, 0, 0], [0, 1.5, 0]], dtype=float))
    with pytest.raises(OutOfBoundsError, match="u_H = nan"):
        Commands(np.array([0.0]), np.array([[np.nan, 0, 0]]))
    with pytest.raises(InputError, match=r"has no \[hydraulics\]"):
        ForwardModel.of(BASE.replace(actuators=dataclasses.replace(BASE.actuators, hydraulics=None)))
    with pytest.raises(InputError, match="bulk_modulus = 1 MPa is no liquid"):
        variant(bulk_modulus=1.0)
    with pytest.raises(InputError, match="rod = 120 mm must be smaller than bore"):
        CylinderDrive(bore=100.0, rod=120.0)
    with pytest.raises(OutOfBoundsError, match=r"the head starts inside the rock: a pick is 20\d\.\d mm deep"):
        drive(BASE, Commands(np.array([0.0]), np.zeros((1, 3))), rh.load_rock("sandstone-60"), duration=0.1,
              start={"l_S": 1700.0})
    with pytest.raises(OutOfBoundsError, match=r"start l_S = 2500 mm is outside its stroke \[1400, 2000\]"):
        drive(BASE, Commands(np.array([0.0]), np.zeros((1, 3))), duration=0.1, start={"l_S": 2500.0})


def counterbalanced(machine=BASE, setting=25.0, **lift):
    """``machine``'s lift with a counterbalance valve in each line at ``setting`` MPa (no friction, no leakage)."""
    return ideal(variant(machine, lift=dict(counterbalance_a=setting, counterbalance_b=setting, **lift)))


def run_from(machine, x, u, duration, dt=0.002, wrench=np.zeros(6), with_energy=False):
    """The compiled integrator from state ``x`` under the commands ``u`` held: (t, states, cavitation clamps), and
    ``with_energy`` the energy terms ``(n, N_E)`` J."""
    model = ForwardModel.of(machine)
    n = int(round(duration / dt)) + 1
    t = np.linspace(0.0, duration, n)
    xs, acc, auxs = np.empty((n, hk.N_X)), np.empty((n, 4)), np.empty((n, hk.N_AUX))
    energies, clamps, stats = np.empty((n, hk.N_E)), np.zeros(n, dtype=np.int64), np.zeros(hk.STATS.size)
    stats[hk.S_H] = np.nan
    status, row = hk.integrate(x.copy(), t, np.tile(np.asarray(u, dtype=float), (n, 1)), wrench, model.geo, model.par,
                               model.mass, model.com, model.inertia, model.gravity, np.zeros(hk.WS.size),
                               np.empty((hk.N_X, hk.N_X)), stats, np.zeros(hk.N_E), np.full(hk.N_X, np.nan), xs, acc,
                               auxs, energies, clamps)
    assert status == hk.STEP_OK and row == n
    return (t, xs, clamps, energies) if with_energy else (t, xs, clamps)


def held_by_the_cap(model, l_Y=2000.0):
    """At rest at ``l_Y`` mm, the pump's supply lost (at the tank's pressure), the rod side at the tank's pressure
    and the cap side holding gravity alone (as a counterbalance valve leaves them)."""
    x = model.start(0.0, l_Y, 1700.0)
    G = model.forces(x)[1][0, 1]
    p_t, Aa, Ab = model.par[hk.P_TANK], model.par[hk.A_A + 1], model.par[hk.A_B + 1]
    x[hk.P0 + 3], x[hk.P0 + 2], x[hk.P0 + 6] = p_t, (G + p_t * Ab) / Aa, p_t
    return x


def test_a_counterbalance_valve_holds_the_boom_with_its_valve_open_and_no_pilot():
    """The pump lost (its flow ~0), the lift's valve opened fully to lower: without counterbalance valves the cap
    drains to tank and the boom falls (about 40 mm of l_Y in 1 s, the rod side cavitating); with them the cap
    side's 3.6 MPa is below the setting and the rod side gives no pilot, so the boom stays."""
    lowered = [0.0, -1.0, 0.0]
    dead = dict(pump_flow=1e-6)
    off = ideal(variant(**dead))
    t, xs, clamps = run_from(off, held_by_the_cap(ForwardModel.of(off)), lowered, 1.0)
    fall = (xs[0, hk.Q0 + 1] - xs[:, hk.Q0 + 1]).max() * 1e3
    assert fall > 20.0 and clamps.sum() > 0
    on = counterbalanced(variant(**dead))
    t, xs, clamps = run_from(on, held_by_the_cap(ForwardModel.of(on)), lowered, 1.0)
    assert np.abs(xs[:, hk.Q0 + 1] - xs[0, hk.Q0 + 1]).max() * 1e3 < 0.05 and clamps.sum() == 0


def test_lowering_through_counterbalance_valves_against_the_orifice_law_by_hand():
    """From the load-holding state, the valve opened u = -0.3: the rod side's pressure pilots the cap side's valve
    fully open, and the boom lowers at the speed of the two lines, each the metering edge (``K u``) and a valve
    (check into the rod side, the poppet out of the cap side; ``K_c``) in series, ``K_e = K u K_c / sqrt((K u)^2
    + K_c^2)``: ``A_a v = K_e sqrt(p_a - p_t)``, ``A_b v = K_e sqrt(p_s - p_b)``, ``p_a A_a - p_b A_b = G`` give
    ``v = K_e sqrt((G + A_b p_s - A_a p_t) / (A_a^3 + A_b^3))``; no chamber cavitates, and the valves' loss is in
    the energy balance."""
    m = counterbalanced()
    model = ForwardModel.of(m)
    u = 0.3
    t, xs, clamps = run_from(m, held_by_the_cap(model), [0.0, -u, 0.0], 3.0)
    assert clamps.sum() == 0 and xs[:, hk.P0 + 2:hk.P0 + 4].min() > 0.0
    x = xs[-1]
    G = model.forces(x)[1][:2, 1].sum()                  # gravity and the (small) velocity terms
    h = m.actuators.hydraulics
    Aa, Ab = (a * 1e-6 for a in h.lift.areas)
    K = h.lift.valve_flow / 6e4 / np.sqrt(h.lift.valve_dp * MPA)
    Kc = h.lift.counterbalance_flow / 6e4 / np.sqrt(h.lift.valve_dp * MPA)
    Ke = K * u * Kc / np.hypot(K * u, Kc)
    p_s, p_t = x[hk.P0 + 6], h.tank_pressure * MPA
    v = Ke * np.sqrt((G + Ab * p_s - Aa * p_t) / (Aa**3 + Ab**3))
    assert -x[hk.V0 + 1] == pytest.approx(v, rel=3e-3)
    # the cap side's valve is piloted fully open: p_a + ratio p_b (over the tank) beyond setting + band
    pa, pb = x[hk.P0 + 2] - p_t, x[hk.P0 + 3] - p_t
    assert pa + h.lift.pilot_ratio * pb > (h.lift.counterbalance_a + h.lift.counterbalance_band) * MPA
    # slower than the same opening without the valves, by the series loss
    free = ideal()
    t, ys, _ = run_from(free, held_by_the_cap(ForwardModel.of(free)), [0.0, -u, 0.0], 3.0)
    assert -ys[-1, hk.V0 + 1] > -x[hk.V0 + 1] * 1.02


@pytest.mark.slow
def test_energy_balances_with_the_counterbalance_valves():
    rng = np.random.default_rng(11)
    m = variant(lift=dict(counterbalance_a=25.0, counterbalance_b=25.0))
    d = drive(m, random_commands(rng, 4.0), duration=4.0)
    e = d.energy.iloc[-1]
    assert e["counterbalance"] > 1e2
    assert abs(e["residual"]) < 1e-3 * e["pump"]


def port_reliefs(machine=BASE, **lift):
    """``machine``'s lift with the shock reliefs ``relief_pressure``, ``relief_override``, ``relief_flow``."""
    return variant(machine, lift=lift)


def test_a_port_relief_passes_its_flow_by_the_law():
    """At rest with the valve closed, the lift's cap side above its shock reliefs' cracking pressure (and below the
    table's 25 MPa): the chamber's pressure falls by ``beta / V_a (Q_leak + Q_relief)`` with ``Q_relief =
    relief_flow (p - relief_pressure) / relief_override`` (by hand: 24 MPa against 23 MPa and 800 L/min at 2 MPa
    over it, 400 L/min); below it nothing at all passes; the other actuators have none."""
    m = ideal(port_reliefs(relief_pressure=23.0, relief_override=2.0, relief_flow=800.0))
    model = ForwardModel.of(m)
    h = m.actuators.hydraulics
    assert h.port_relief("lift") == (23.0, 2.0, 800.0) and h.port_relief("slew") is None
    assert h.lowest_relief("lift") == 23.0 and h.lowest_relief("slew") == 25.0
    x = model.start(0.0, 1900.0, 1700.0)
    Aa = h.lift.areas[0] * 1e-6
    Va = h.lift.dead_volume_a * 1e-3 + Aa * (x[hk.Q0 + 1] - model.par[hk.X_MIN + 1])
    for p, flow in ((24.0, 400.0), (22.9, 0.0)):
        x[hk.P0 + 2] = p * MPA
        dx, _ = model.rhs(0.0, x)
        q = -dx[hk.P0 + 2] * Va / model.par[hk.BETA] * 6e4                     # L/min out of the cap side
        assert q == pytest.approx(flow, abs=1e-3 * 400.0)
    # below the setting the right-hand side is the one without the valves, to the last bit
    bare = ForwardModel.of(ideal(port_reliefs(**TABLE_RELIEFS)))
    assert (model.rhs(0.0, x)[0] == bare.rhs(0.0, x)[0]).all()
    with pytest.raises(InputError, match=r"^hydraulics.lift.relief_pressure = 20 MPa is below supply_pressure = 21"):
        port_reliefs(relief_pressure=20.0)
    with pytest.raises(InputError, match="relief_flow"):
        CylinderDrive(relief_flow=-1.0)
    with pytest.raises(InputError, match="relief_override or relief_flow without relief_pressure"):
        port_reliefs(relief_pressure=None, relief_flow=500.0)


def shock(machine, speed=0.25, duration=0.15):
    """The boom falling at ``speed`` m/s onto its lift's closed valve (the head's bounce out of the rock, as the
    whole section's cycle has it): (t, states, energies)."""
    model = ForwardModel.of(machine)
    x = model.start(0.0, 1900.0, 1700.0)
    x[hk.V0 + 1] = -speed
    t, xs, clamps, e = run_from(machine, x, [0.0, 0.0, 0.0], duration, with_energy=True)
    return t, xs, e


def test_the_lifts_port_relief_holds_a_shock_within_its_full_flow_pressure_and_the_energy_balances():
    """The cap side's oil stops the falling boom: with the [hydraulics] reliefs (25 MPa cracking, 1 MPa at 250 L/min)
    it rises above the cylinders' 25 MPa rating; with the shock reliefs of transverse-72's lift (23 MPa, 1000 L/min
    at 25 MPa) it stays
    below it and below ``23 + 2 A_a v / 1000 L/min`` (the whole of the falling cap's flow through them), and the boom
    gives way further; the reliefs' loss is in the energy balance.  (250 mm/s: the whole section's cycle saw the
    lift fall at up to 190 mm/s under the rock's pulse.)"""
    rating = BASE.actuators.drives.cylinder_pressure
    bare = variant(lift=TABLE_RELIEFS)
    assert bare.actuators.hydraulics.port_relief("lift") is None
    _, xs0, _ = shock(bare)
    assert xs0[:, hk.P0 + 2].max() / MPA > rating
    m = BASE                                                                    # the preset's shock reliefs
    crack, override, flow = m.actuators.hydraulics.port_relief("lift")
    t, xs, e = shock(m)
    Aa = m.actuators.hydraulics.lift.areas[0] * 1e-6
    peak = xs[:, hk.P0 + 2].max() / MPA
    assert crack < peak <= crack + override * Aa * 0.25 * 6e4 / flow and peak < rating
    assert xs[:, hk.Q0 + 1].min() < xs0[:, hk.Q0 + 1].min()                    # it yields
    model = ForwardModel.of(m)
    kp = np.empty((t.size, 2))
    hk.kinetic_potential(xs, model.geo, model.par, model.mass, model.com, model.inertia, model.gravity, kp)
    sinks = kp[-1] - kp[0]
    residual = e[-1, hk.E_PUMP] + e[-1, hk.E_MOTOR] - sinks.sum() - e[-1, hk.E_COMP:].sum()
    assert e[-1, hk.E_RELIEF] > 100.0                                           # J: the shock went through them
    assert abs(residual) < 1e-3 * (e[-1, hk.E_RELIEF] + abs(sinks).sum())


def test_two_integrators_agree_through_the_lifts_shock_relief():
    """The compiled SDIRK2 at 2 ms against SciPy's Radau at tight tolerance on the same right-hand side, over the
    falling boom's shock while the preset's shock reliefs pass oil (their corner and slope are what is new to the
    integration).  Over the shock until the relief closes and the rod side's first cavitation ends (45 ms): after
    that the compiled integrator's cavitation clamp, which the right-hand side SciPy sees does not have, shifts the
    boom's phase (0.17 MPa of the cap's pressure 40 ms later), as without the reliefs."""
    t, xs, _ = shock(BASE, duration=0.045)
    crack, _, _ = BASE.actuators.hydraulics.port_relief("lift")
    assert xs[:, hk.P0 + 2].max() / MPA > crack                                 # they opened
    model = ForwardModel.of(BASE)
    f = model.function(Commands(np.array([0.0]), np.zeros((1, 3))))
    sol = solve_ivp(f, (t[0], t[-1]), xs[0], method="Radau", t_eval=t, rtol=1e-9, atol=hk.ATOL * 1e-2)
    scale = np.ptp(xs, axis=0) + hk.ATOL * 1e3
    err = np.abs(sol.y.T - xs) / scale
    assert err[:, hk.Q0:hk.Q0 + 3].max() < 5e-3
    assert err[:, hk.P0 + 2].max() < 2e-3                                       # the cap side, through the reliefs
    # the lift's rod side cavitates (clamped in one, not in the other): the rest of the chambers
    assert np.delete(err[:, hk.P0:hk.P0 + 7], 3, axis=1).max() < 2e-2
