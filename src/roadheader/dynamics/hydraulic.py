"""The compiled forward dynamics: the right-hand side of the machine's equations of motion with its hydraulic
drives and head motor, and the fixed-step implicit integrator that steps it (MODEL.md "Forward dynamics").

State ``x`` ``(N_X,)`` (:data:`X`), SI units inside (m, s, Pa, N; the tables convert to mm and MPa):

- ``q`` = (H, l_Y, l_S) m and theta3 rad, the actuator coordinates; ``v`` their rates;
- ``p`` Pa (gauge): cap and rod side of each hydraulic actuator (slew, lift, sleeve: ``p_a, p_b`` pairs), then
  the supply line's ``p_s``;
- ``u`` the three valve spools' openings in [-1, 1] (the commands through the spools' first-order lag).

Mechanics (the actuator coordinates with the lift loop closed): ``M(q) a = Q_act - G(q) - h(q, v) - Q_cut``,
where ``M``, ``h`` (velocity terms) and ``G`` (gravity) are read off the inverse dynamics' own kernel
(:func:`~roadheader.dynamics.kernel.generalized_forces` on the kinematics kernel's link motion): at the state with
zero acceleration it gives ``G + h``, and with unit accelerations and no velocity each column of ``M``.  So the
forward model cannot disagree with :func:`~roadheader.dynamics.inverse.inverse_dynamics` about the bodies; what it
adds is the actuators.  ``Q_cut`` is the rock's wrench at O3 as generalized forces (the same kernel's cutting
part).

Hydraulics per actuator (zero-lapped 4/3 valve, opening u > 0 connects the supply to the cap side)::

    V_a = V0_a + A_a (x - x_min)              V_b = V0_b + A_b (x_max - x)
    dp_a/dt = beta / V_a (Q_a - A_a x_dot - Q_leak - Q_relief_a)
    dp_b/dt = beta / V_b (Q_b + A_b x_dot + Q_leak - Q_relief_b)
    edge flow  K_v |u| dp / (dp^2 + dp_l^2)^(1/4)        (K_v = valve_flow / sqrt(valve_dp): sqrt law, laminar
                                                          near dp = 0)
    F = p_a A_a - p_b A_b - F_c tanh(x_dot / v_f) - b x_dot  (+ the end stops past the limits)
    du/dt = 2 pi f_v (u_cmd - u)

The supply line ``dp_s/dt = beta / V_s (Q_pump - sum of the valves' supply flows - Q_relief_s)``, the pump's
flow falling from its largest to none over the compensator band below its setting (the supply pressure, or for a
load-sensing pump the highest working port's pressure plus the margin).  Reliefs (supply and every chamber) pass
``K_r smooth_plus(p - p_relief)`` to tank; a chamber of an actuator with shock reliefs of its own (at the cylinder,
``p_port`` > 0) passes ``k_port ramp(p - p_port)`` more, the ramp exactly 0 below ``p_port - w`` (:func:`_ramp`), so
that the valve changes nothing until it cracks.  Near absolute zero the oil's effective bulk modulus falls to a
hundredth of itself (``beta (x + b/100) / (x + b)``, x the absolute pressure, b = CAVITATION_BAND), so a chamber
slows to a crawl as it nears vacuum (the step's clamp holds it there) and recovers as oil flows back; the
integrator counts, per step, the chambers within the band (cavitating).

Head: ``T_motor(omega3)`` (Kloss's law; none when the motor is off), with the drive's reflected inertia added to
``M[3, 3]``.

Energy (``E`` ``(N_E,)`` J, :data:`ENERGY`), integrated with the states by the same quadrature: pump
``(p_s - p_t) Q_pump``, motor ``T_motor omega3``, compression ``sum V p p_dot / beta``, orifice, leakage, relief,
friction and end-stop losses, the rock's ``Q_cut . v``, and the return line's ``p_t (Q_returned - Q_pump)``.
With the kinetic ``v^T M v / 2`` and potential energy they balance (tests/test_forward.py).

Integrator: SDIRK2 (Alexander's two-stage, L-stable, stiffly accurate, order 2, ``gamma = 1 - 1/sqrt 2``), a
modified Newton on each stage with the iteration matrix ``I - gamma h J`` (J by finite differences) kept while
the Newton converges quickly; a step whose Newton fails is halved (up to :data:`MAX_HALVINGS` times).
"""

from __future__ import annotations

import math

import numpy as np

from ..compiled import Layout, inline, jit
from ..model.units import MM
from ..kinematics.kernel import _evaluate
from ..kinematics.layout import (
    ALPHA1, ALPHA3, HEAD, L_S, L_S_DDOT, L_S_DOT, L_Y, L_Y_DDOT, L_Y_DOT, LINK, N_BODIES, OMEGA1, OMEGA3, ORIGIN,
    ROTATION, STATES, THETA1, THETA3,
)
from .kernel import CUTTING, GRAVITY, INERTIA, generalized_forces

#: The state vector.
X = Layout(("q", 4), ("v", 4), ("p", 7), ("u", 3))
Q0, V0, P0, U0 = X.offsets
N_X = X.size
#: Per-actuator parameters (each 3: slew, lift, sleeve) and the global ones, packed in ``par`` (SI).
PARAMS = Layout(("area_a", 3), ("area_b", 3), ("x_min", 3), ("x_max", 3), ("dead_a", 3), ("dead_b", 3),
                ("k_valve", 3), ("w_valve", 3), ("leak", 3), ("f_coulomb", 3), ("f_viscous", 3),
                ("p_supply", 1), ("p_tank", 1), ("beta", 1), ("p_relief", 1), ("k_relief", 1), ("q_pump", 1),
                ("load_sensing", 1), ("margin", 1), ("band", 1), ("v_supply", 1), ("dp_laminar", 1), ("v_friction", 1),
                ("k_stop", 1), ("c_stop", 1), ("rho", 1), ("motor_on", 1), ("w_sync", 1), ("t_break", 1),
                ("s_break", 1), ("j_drive", 1), ("p_vacuum", 1), ("cb_a", 3), ("cb_b", 3), ("cb_ratio", 3),
                ("cb_band", 3), ("k_cb", 3), ("p_port", 3), ("k_port", 3))
(A_A, A_B, X_MIN, X_MAX, DEAD_A, DEAD_B, K_VALVE, W_VALVE, LEAK, F_COULOMB, F_VISCOUS, P_SUPPLY, P_TANK, BETA,
 P_RELIEF, K_RELIEF, Q_PUMP, LOAD_SENSING, MARGIN, BAND, V_SUPPLY, DP_LAMINAR, V_FRICTION, K_STOP, C_STOP, RHO,
 MOTOR_ON, W_SYNC, T_BREAK, S_BREAK, J_DRIVE, P_VACUUM, CB_A, CB_B, CB_RATIO, CB_BAND, K_CB, P_PORT,
 K_PORT) = PARAMS.offsets
#: What the right-hand side reports beside the derivatives (per state of a run): the valves' flows into the cap
#: sides (m^3/s), the net hydraulic forces on the rods (pressures times areas less friction, N), the end stops'
#: forces (N), the generalized forces of the rock (``Q_cut``, N and N m), the motor torque (N m), the pump's
#: flow (m^3/s), and the powers (W) that :data:`ENERGY` integrates.
#: The energy terms (J), in the order of ``AUX`` ``power``: sources first (pump, motor), then where it goes.
ENERGY = ("pump", "motor", "compression", "orifice", "counterbalance", "leakage", "relief", "friction", "end_stops",
          "cutting", "return_line")
E_PUMP, E_MOTOR, E_COMP, E_ORIFICE, E_CB, E_LEAK, E_RELIEF, E_FRICTION, E_STOPS, E_CUT, E_RETURN = range(len(ENERGY))
N_E = len(ENERGY)
AUX = Layout(("Q_a", 3), ("F", 3), ("F_stop", 3), ("Q_cut", 4), ("T_motor", 1), ("Q_pump", 1), ("power", N_E))
AUX_Q_A, AUX_F, AUX_F_STOP, AUX_Q_CUT, AUX_T_MOTOR, AUX_Q_PUMP, AUX_POWER = AUX.offsets
N_AUX = AUX.size
#: SDIRK2's gamma.
GAMMA = 1.0 - math.sqrt(0.5)
#: The most times a step whose Newton iteration fails is halved before the run stops with an error.
MAX_HALVINGS = 6
#: Newton: the most iterations per stage, and the iterations after which the iteration matrix is renewed.
NEWTON_MAX, NEWTON_SLOW = 10, 4
#: Steps after which the iteration matrix is renewed even when the Newton converges quickly.
JACOBIAN_AGE = 50
#: Per state component, the size below which Newton corrections are converged (SI: 10 nm, 1e-8 rad, 1 um/s,
#: 1 kPa, 1e-6 of a spool's travel: each far below what a step of the integrator resolves), and the relative part.
ATOL = np.array([1e-8] * 4 + [1e-6] * 4 + [1e3] * 7 + [1e-6] * 3)
RTOL = 1e-9
#: How the kernel ends a step: ok, or the Newton failed after every halving, or the kinematics failed (a
#: stroke out of the loop's reach or at its singular ends), or the right-hand side was not finite.
STEP_OK, STEP_NEWTON, STEP_KINEMATICS, STEP_NONFINITE = 0, 1, 2, 3
#: The right-hand side's flag (beside the kinematics' UNREACHABLE 1 and SINGULAR 2) for a non-finite mass matrix.
NONFINITE = 4
#: Unit accelerations per coordinate in the kinematics' units (theta1 rad/s^2 per m/s^2 of H is 1/rho, set in
#: the kernel; l_Y and l_S mm/s^2 per m/s^2; theta3 rad/s^2).
MM_PER_M = 1000.0
#: Pa above absolute zero over which the oil's effective bulk modulus falls to a hundredth (:func:`_beta`): the
#: smooth cavitation model (a clamp of the pressure rate, which this replaces, made the Newton iteration chatter
#: between the two regimes and fail when a chamber touched vacuum under the boom's ringing).
CAVITATION_BAND = 1e4
#: The counterbalance poppet's opening is clipped to [0, 1] smoothly over this part of its travel (:func:`_line`),
#: so that the Newton iteration sees no kink where it seats or opens fully.
CB_SMOOTH = 0.01
#: Pa either side of a cylinder's shock relief's setting over which its opening is rounded (:func:`_ramp`): a
#: corner the Newton iteration sees smooth, 1 % of transverse-72's lift's 2 MPa override.  Chosen, not measured.
PORT_CORNER = 2e4
#: The mass matrix is re-read from the kernel when a stroke has moved more than this (m, or rad for theta3) since
#: it was last: M changes over the machine's size (metres), so holding it over 0.1 um changes it by ~1e-7 of
#: itself, far below the step's own error, and spares its re-reading within a step's Newton iterations.
MASS_REUSE = 1e-7
#: The workspace of the mass matrix (held from call to call): the strokes it was read at, M, its inverse, and
#: whether it holds one (0: no; set it to 0 to have it re-read).
WS = Layout(("q", 4), ("M", 16), ("Minv", 16), ("valid", 1))
WS_Q, WS_M, WS_MINV, WS_VALID = WS.offsets
N_WS = WS.size
#: The integrator's running figures (``stats``): the step its iteration matrix is for, that matrix's age in steps,
#: a renewal asked, then counts of steps, Newton iterations, right-hand sides, renewals and halvings.
STATS = Layout(("h", 1), ("age", 1), ("asked", 1), ("steps", 1), ("newton", 1), ("rhs", 1), ("renewals", 1),
               ("halvings", 1))
S_H, S_AGE, S_ASKED, S_STEPS, S_NEWTON, S_RHS, S_RENEWALS, S_HALVINGS = STATS.offsets
#: The kinematics' packed sizes, as ints the kernels freeze.
N_STATES, N_LINK = STATES.size, LINK.size


@inline
def _orifice(k, u, dp, dp_l):
    """Flow of a metering edge opened ``u >= 0`` at pressure drop ``dp`` (Pa): ``k u dp / (dp^2 + dp_l^2)^(1/4)``
    (the square-root law beyond ``dp_l``, laminar below, smooth through 0)."""
    return k * u * dp / math.sqrt(math.sqrt(dp * dp + dp_l * dp_l))


@inline
def _line(kv, w, setting, p_c, p_pilot, dp, p_t, ratio, band, k_cb, dp_l):
    """The metering edge (``kv`` opened ``w``) to a chamber at ``p_c`` and, where its line has one (``setting`` >
    0, Pa), the counterbalance valve in series, at the line's drop ``dp`` (Pa, > 0 into the chamber): returns
    ``(k, w, f)`` for :func:`_orifice` and the share ``f`` of the line's loss in the counterbalance valve.

    The counterbalance valve (:class:`~roadheader.model.actuators.CylinderDrive`): its poppet opens ``x = clip(z,
    0, 1)``, ``z = ((p_c - p_t) + ratio (p_pilot - p_t) - setting) / band`` (smoothed over
    :data:`CB_SMOOTH`), its check ``sigma = (1 + dp / sqrt(dp^2 + dp_l^2)) / 2`` (open into the chamber), so it
    passes ``k_c = k_cb (x + (1 - x) sigma)``; the two orifices in series with the sqrt law make one of ``k_e w
    k_c / sqrt((k_e w)^2 + k_c^2)``, whose drop divides as ``1 / k^2``: the share ``(k_e w)^2 / ((k_e w)^2 + k_c^2)``
    is the counterbalance valve's (no oil volume between the two: the line is short against the chamber)."""
    if setting == 0.0:
        return kv, w, 0.0
    z = ((p_c - p_t) + ratio * (p_pilot - p_t) - setting) / band
    x = _plus(z, CB_SMOOTH) - _plus(z - 1.0, CB_SMOOTH)
    sigma = 0.5 * (1.0 + dp / math.sqrt(dp * dp + dp_l * dp_l))
    kc = k_cb * (x + (1.0 - x) * sigma)
    kw = kv * w
    s2 = kw * kw + kc * kc
    if kw * kc == 0.0:
        return 0.0, 1.0, 0.0
    return kw * kc / math.sqrt(s2), 1.0, kw * kw / s2


@inline
def _ramp(x, w):
    """``max(x, 0)`` rounded over ``|x| < w`` by the parabola ``(x + w)^2 / (4 w)`` (value and slope continuous): exactly
    0 below ``-w``, exactly ``x`` above ``w``."""
    if x <= -w:
        return 0.0
    if x >= w:
        return x
    return (x + w) * (x + w) / (4.0 * w)


@inline
def _beta(beta, p, p_vacuum):
    """The effective bulk modulus at pressure ``p`` (Pa): ``beta (x + b / 100) / (x + b)``, ``x`` the absolute
    pressure, b = :data:`CAVITATION_BAND`; it falls to a hundredth of beta at absolute zero (the released air and
    vapour take the volume), so a chamber's pressure slows to a crawl as it nears vacuum (the step's clamp holds it
    there) and rises again as soon as oil flows back in (beta within 1 % of itself above 1 MPa absolute)."""
    x = max(p - p_vacuum, 0.0)
    return beta * (x + 0.01 * CAVITATION_BAND) / (x + CAVITATION_BAND)


@inline
def _plus(x, eps):
    """``max(x, 0)``, smoothed over ``eps``: ``(x + sqrt(x^2 + eps^2)) / 2``."""
    return 0.5 * (x + math.sqrt(x * x + eps * eps))


@inline
def _strokes(states, k, x, rho):
    """Column ``k`` of the kinematics' ``states`` at the strokes of ``x`` (theta1 = H / rho, the lengths in mm)."""
    states[THETA1, k] = x[Q0] / rho
    states[L_Y, k] = x[Q0 + 1] * MM_PER_M
    states[L_S, k] = x[Q0 + 2] * MM_PER_M
    states[THETA3, k] = x[Q0 + 3]


@jit(nogil=True)
def _evaluate_links(geo, states, links, loop, flags):
    """The links of every state of ``states`` ``(N_STATES, n)``.  The count is read here, not passed: a constant
    argument from compiled code is typed as that literal value, and each value was a compile of its own (of the
    whole kinematics, inlined)."""
    empty = np.empty(0)
    _evaluate(0, states.shape[1], geo, states, empty, states[0], False, links, empty, empty, empty, loop, flags)


@jit(nogil=True)
def _mass(x, geo, mass, com, inertia, gravity, rho, j_drive, ws):
    """The mass matrix and its inverse at ``x``'s strokes into the workspace ``ws`` (:data:`WS`), from the inverse
    dynamics' kernel at four unit accelerations and no velocity (each gives a column).  Returns the kinematics'
    flags."""
    states = np.zeros((N_STATES, 4))
    for k in range(4):
        _strokes(states, k, x, rho)
    states[ALPHA1, 0] = 1.0 / rho
    states[L_Y_DDOT, 1] = MM_PER_M
    states[L_S_DDOT, 2] = MM_PER_M
    states[ALPHA3, 3] = 1.0
    links = np.empty((4, N_BODIES, N_LINK))
    loop = np.empty((9, 4))
    flags = np.zeros(4, dtype=np.int8)
    _evaluate_links(geo, states, links, loop, flags)
    Q = np.empty((4, 3, 4))
    # np.bool_: a bool, not the literal (each literal value is a compile of its own)
    generalized_forces(links, loop[7], loop[8], mass, com, inertia, gravity, np.zeros((1, 6)), np.bool_(False), Q)
    M = np.empty((4, 4))
    for i in range(4):
        s = rho if i == 0 else 1.0             # tau1 -> F_H = tau1 / rho
        for j in range(4):
            M[i, j] = Q[j, INERTIA, i] / s
    M[3, 3] += j_drive
    for i in range(4):
        for j in range(4):
            if not np.isfinite(M[i, j]):
                return NONFINITE
    Minv = np.linalg.inv(M)
    for i in range(4):
        ws[WS_Q + i] = x[Q0 + i]
        for j in range(4):
            ws[WS_M + 4 * i + j] = M[i, j]
            ws[WS_MINV + 4 * i + j] = Minv[i, j]
    ws[WS_VALID] = 1.0
    return flags[0] & 3


@jit(nogil=True)
def mechanics(x, wrench, geo, mass, com, inertia, gravity, rho, j_drive, ws, h):
    """The generalized forces ``h`` ``(3, 4)`` at state ``x`` with the rock's ``wrench`` ``(6,)`` at O3 (N, N m,
    inertial): rows gravity ``G``, velocity terms and cutting ``Q_cut`` (:data:`~roadheader.dynamics.kernel.PARTS`);
    coordinates (H, l_Y, l_S) m and theta3 rad, forces N and N m.  The mass matrix (and its inverse) is in the
    workspace ``ws``, re-read from the kernel when the strokes have moved by more than :data:`MASS_REUSE` since it
    was (an empty workspace, ``ws[WS_VALID] == 0``, always re-reads it).  Returns the kinematics' flags of the state
    (0: it can be taken)."""
    flag = 0
    fresh = ws[WS_VALID] == 0.0
    if not fresh:
        for i in range(4):
            if abs(x[Q0 + i] - ws[WS_Q + i]) > MASS_REUSE:
                fresh = True
    if fresh:
        flag = _mass(x, geo, mass, com, inertia, gravity, rho, j_drive, ws)
    states = np.zeros((N_STATES, 1))
    _strokes(states, 0, x, rho)
    states[OMEGA1, 0] = x[V0] / rho
    states[L_Y_DOT, 0] = x[V0 + 1] * MM_PER_M
    states[L_S_DOT, 0] = x[V0 + 2] * MM_PER_M
    states[OMEGA3, 0] = x[V0 + 3]
    links = np.empty((1, N_BODIES, N_LINK))
    loop = np.empty((9, 1))
    flags = np.zeros(1, dtype=np.int8)
    _evaluate_links(geo, states, links, loop, flags)
    Q = np.empty((1, 3, 4))
    w = np.empty((1, 6))
    for k in range(6):
        w[0, k] = wrench[k]
    generalized_forces(links, loop[7], loop[8], mass, com, inertia, gravity, w, np.bool_(True), Q)
    for i in range(4):
        s = rho if i == 0 else 1.0
        h[0, i] = Q[0, GRAVITY, i] / s
        h[1, i] = Q[0, INERTIA, i] / s
        h[2, i] = Q[0, CUTTING, i] / s
    return flag | (flags[0] & 3)


@jit(nogil=True)
def rhs(x, cmd, wrench, geo, par, mass, com, inertia, gravity, ws, dx, aux):
    """The derivatives ``dx`` ``(N_X,)`` of state ``x`` (module docstring) under valve commands ``cmd`` ``(3,)`` in
    [-1, 1] and the rock's ``wrench`` ``(6,)``; ``aux`` ``(N_AUX,)`` what else it found (:data:`AUX`); ``ws`` the
    mass matrix's workspace (:func:`mechanics`).  Returns the kinematics' flags (0: the state can be taken)."""
    h = np.empty((3, 4))
    flag = mechanics(x, wrench, geo, mass, com, inertia, gravity, par[RHO], par[J_DRIVE], ws, h)
    beta, p_t, dp_l, eps = par[BETA], par[P_TANK], par[DP_LAMINAR], 0.01 * par[DP_LAMINAR]
    p_s = x[P0 + 6]
    k_r, p_r = par[K_RELIEF], par[P_RELIEF]
    Qact = np.zeros(4)
    supply_draw = returned = 0.0
    p_load = p_t
    P_comp = P_orifice = P_cb = P_leak = P_relief = P_friction = P_stops = 0.0
    for k in range(3):
        xk, vk = x[Q0 + k], x[V0 + k]
        pa, pb, u = x[P0 + 2 * k], x[P0 + 2 * k + 1], x[U0 + k]
        Aa, Ab = par[A_A + k], par[A_B + k]
        Va = max(par[DEAD_A + k] + Aa * (xk - par[X_MIN + k]), 1e-3 * par[DEAD_A + k])
        Vb = max(par[DEAD_B + k] + Ab * (par[X_MAX + k] - xk), 1e-3 * par[DEAD_B + k])
        kv, w = par[K_VALVE + k], abs(u)
        if u >= 0.0:                                    # supply -> a, b -> tank
            dpa, dpb = p_s - pa, p_t - pb
        else:                                           # a -> tank, supply -> b
            dpa, dpb = p_t - pa, p_s - pb
        ratio, band, k_cb = par[CB_RATIO + k], par[CB_BAND + k], par[K_CB + k]
        ka, wa, fa = _line(kv, w, par[CB_A + k], pa, pb, dpa, p_t, ratio, band, k_cb, dp_l)
        kb, wb, fb = _line(kv, w, par[CB_B + k], pb, pa, dpb, p_t, ratio, band, k_cb, dp_l)
        Qa = _orifice(ka, wa, dpa, dp_l)                # into a
        Qb = _orifice(kb, wb, dpb, dp_l)                # into b
        P_orifice += Qa * dpa * (1.0 - fa) + Qb * dpb * (1.0 - fb)
        P_cb += Qa * dpa * fa + Qb * dpb * fb
        if u >= 0.0:
            q_in, q_out, p_port = Qa, -Qb, pa
        else:
            q_in, q_out, p_port = Qb, -Qa, pb
        if u != 0.0:
            p_load = max(p_load, p_port)
        supply_draw += q_in
        q_leak = par[LEAK + k] * (pa - pb)
        q_ra = k_r * _plus(pa - p_r, eps)
        q_rb = k_r * _plus(pb - p_r, eps)
        if par[P_PORT + k] > 0.0:                       # the cylinder's shock reliefs
            k_port, p_port = par[K_PORT + k], par[P_PORT + k]
            q_ra += k_port * _ramp(pa - p_port, PORT_CORNER)
            q_rb += k_port * _ramp(pb - p_port, PORT_CORNER)
        returned += q_out + q_ra + q_rb
        net_a = Qa - Aa * vk - q_leak - q_ra
        net_b = Qb + Ab * vk + q_leak - q_rb
        dx[P0 + 2 * k] = _beta(beta, pa, par[P_VACUUM]) / Va * net_a
        dx[P0 + 2 * k + 1] = _beta(beta, pb, par[P_VACUUM]) / Vb * net_b
        P_comp += pa * net_a + pb * net_b               # = V p p_dot / beta_eff, without dividing by it
        P_leak += q_leak * (pa - pb)
        P_relief += q_ra * (pa - p_t) + q_rb * (pb - p_t)
        friction = par[F_COULOMB + k] * math.tanh(vk / par[V_FRICTION]) + par[F_VISCOUS + k] * vk
        P_friction += friction * vk
        F = pa * Aa - pb * Ab - friction
        stop = 0.0
        over, under = xk - par[X_MAX + k], par[X_MIN + k] - xk
        if over > 0.0:
            stop = -max(par[K_STOP] * over + par[C_STOP] * vk, 0.0)
        elif under > 0.0:
            stop = max(par[K_STOP] * under - par[C_STOP] * vk, 0.0)
        P_stops -= stop * vk
        Qact[k] = F + stop
        aux[AUX_Q_A + k], aux[AUX_F + k], aux[AUX_F_STOP + k] = Qa, F, stop
        dx[U0 + k] = par[W_VALVE + k] * (min(max(cmd[k], -1.0), 1.0) - u)
    # the power unit
    p_set = par[P_SUPPLY]
    if par[LOAD_SENSING] != 0.0:
        p_set = min(p_set, p_load + par[MARGIN])
    q_pump = par[Q_PUMP] * min(max((p_set - p_s) / par[BAND], 0.0), 1.0)
    q_rs = k_r * _plus(p_s - p_r, eps)
    returned += q_rs
    net_s = q_pump - supply_draw - q_rs
    dx[P0 + 6] = _beta(beta, p_s, par[P_VACUUM]) / par[V_SUPPLY] * net_s
    P_comp += p_s * net_s
    P_relief += q_rs * (p_s - p_t)
    # the head motor (Kloss)
    T_m = 0.0
    if par[MOTOR_ON] != 0.0:
        s = 1.0 - x[V0 + 3] / par[W_SYNC]
        sb = par[S_BREAK]
        T_m = 2.0 * par[T_BREAK] * s * sb / (s * s + sb * sb)
    Qact[3] = T_m
    # the bodies: M a = Q_act - G - h - Q_cut
    rhs_m = np.empty(4)
    for i in range(4):
        rhs_m[i] = Qact[i] - h[0, i] - h[1, i] - h[2, i]
    P_cut = 0.0
    for i in range(4):
        a = 0.0
        for j in range(4):
            a += ws[WS_MINV + 4 * i + j] * rhs_m[j]
        dx[Q0 + i] = x[V0 + i]
        dx[V0 + i] = a
        aux[AUX_Q_CUT + i] = h[2, i]
        P_cut += h[2, i] * x[V0 + i]
    aux[AUX_T_MOTOR], aux[AUX_Q_PUMP] = T_m, q_pump
    pw = AUX_POWER
    aux[pw + E_PUMP] = (p_s - p_t) * q_pump
    aux[pw + E_MOTOR] = T_m * x[V0 + 3]
    aux[pw + E_COMP], aux[pw + E_ORIFICE], aux[pw + E_CB], aux[pw + E_LEAK] = P_comp, P_orifice, P_cb, P_leak
    aux[pw + E_RELIEF], aux[pw + E_FRICTION], aux[pw + E_STOPS] = P_relief, P_friction, P_stops
    aux[pw + E_CUT] = P_cut
    aux[pw + E_RETURN] = p_t * (returned - q_pump)
    return flag


@jit(nogil=True)
def _jacobian(x, cmd, wrench, geo, par, mass, com, inertia, gravity, ws, f0, J):
    """``J`` ``(N_X, N_X)``: the right-hand side's Jacobian at ``x`` by forward differences (``f0`` its value).  The
    mass matrix is held over the strokes' small steps (:data:`MASS_REUSE`): J is the modified Newton's iteration
    matrix, which need not be exact."""
    xp = x.copy()
    f = np.empty(N_X)
    aux = np.empty(N_AUX)
    for j in range(N_X):
        d = 1e-7 * max(abs(x[j]), ATOL[j] * 1e3)
        xp[j] = x[j] + d
        rhs(xp, cmd, wrench, geo, par, mass, com, inertia, gravity, ws, f, aux)
        for i in range(N_X):
            J[i, j] = (f[i] - f0[i]) / d
        xp[j] = x[j]


@jit(nogil=True)
def _stage(base, hg, Y, cmd, wrench, geo, par, mass, com, inertia, gravity, ws, W, f, aux, stats):
    """Solve ``Y = base + hg f(Y)`` by the modified Newton with ``W ~ (I - hg J)^-1``, from ``Y`` as given.
    Returns the iterations taken (``NEWTON_MAX + 1``: not converged; ``-1``: the kinematics failed); ``f`` and
    ``aux`` are the right-hand side at the solution.  (Taking ``f = (Y - base) / hg`` instead saves an evaluation
    but carries the Newton's residual divided by ``hg`` into the next stage: it made the method first order.)"""
    g = np.empty(N_X)
    for it in range(1, NEWTON_MAX + 1):
        stats[S_RHS] += 1
        flag = rhs(Y, cmd, wrench, geo, par, mass, com, inertia, gravity, ws, f, aux)
        if flag & NONFINITE:                            # the iterates diverged: not converged (a new matrix, a
            ws[WS_VALID] = 0.0                          # shorter step), never a state of the run
            return NEWTON_MAX + 1
        if flag != 0:
            return -1
        for i in range(N_X):
            g[i] = Y[i] - base[i] - hg * f[i]
        done = True
        for i in range(N_X):
            d = 0.0
            for j in range(N_X):
                d -= W[i, j] * g[j]
            Y[i] += d
            if not abs(d) <= ATOL[i] + RTOL * abs(Y[i]):   # NaN: not converged
                done = False
        stats[S_NEWTON] += 1
        if done:
            stats[S_RHS] += 1
            flag = rhs(Y, cmd, wrench, geo, par, mass, com, inertia, gravity, ws, f, aux)
            if flag & NONFINITE:
                ws[WS_VALID] = 0.0
                return NEWTON_MAX + 1
            if flag != 0:
                return -1
            return it
    return NEWTON_MAX + 1


@jit(nogil=True)
def _renew(x, fx, hg, cmd, wrench, geo, par, mass, com, inertia, gravity, ws, W, stats):
    """The iteration matrix's inverse ``W`` for stages of ``hg = gamma h``, at ``x`` (``fx`` the derivative there)."""
    J = np.empty((N_X, N_X))
    _jacobian(x, cmd, wrench, geo, par, mass, com, inertia, gravity, ws, fx, J)
    for i in range(N_X):
        for j in range(N_X):
            J[i, j] = (1.0 if i == j else 0.0) - hg * J[i, j]
            if not np.isfinite(J[i, j]):
                return False
    W[:, :] = np.linalg.inv(J)
    stats[S_RENEWALS] += 1
    stats[S_RHS] += N_X
    stats[S_AGE] = 0.0
    stats[S_ASKED] = 0.0
    return True


@jit(nogil=True)
def _clamp(x, par):
    """Pressures below absolute zero (a step's overshoot) set to it.  Returns how many chambers are cavitating:
    within :data:`CAVITATION_BAND` of absolute zero."""
    n = 0
    for i in range(P0, P0 + 7):
        if x[i] < par[P_VACUUM]:
            x[i] = par[P_VACUUM]
        if x[i] < par[P_VACUUM] + CAVITATION_BAND:
            n += 1
    return n


@jit(nogil=True)
def _step(x, fx, h, cmd, wrench, geo, par, mass, com, inertia, gravity, ws, W, stats, E, aux_out):
    """One SDIRK2 step of ``h`` s from ``x`` (updated; ``fx`` its derivative, updated too), halving where the
    Newton fails.  ``W`` (the iteration matrix's inverse) and ``stats`` (:data:`STATS`) are kept from step to step;
    ``E`` ``(N_E,)`` accumulates the energies; ``aux_out`` gets the right-hand side's report at the step's end.
    Returns (status, cavitation clamps)."""
    pieces, done_h = 1, 0.0
    clamps = 0
    Y1, Y2 = np.empty(N_X), np.empty(N_X)
    f1 = np.empty(N_X)
    a1 = np.empty(N_AUX)
    base = np.empty(N_X)
    while done_h < h * (1 - 1e-12):
        hs = h / pieces
        hg = GAMMA * hs
        # a step within 1e-6 of the matrix's keeps it (the grid's steps differ in their last bits)
        if not abs(stats[S_H] - hs) <= 1e-6 * hs or stats[S_AGE] >= JACOBIAN_AGE or stats[S_ASKED] != 0.0:
            if not _renew(x, fx, hg, cmd, wrench, geo, par, mass, com, inertia, gravity, ws, W, stats):
                return STEP_NONFINITE, clamps
            stats[S_H] = hs
        ok = True
        for attempt in range(2):
            for i in range(N_X):                        # predictor: the derivative at the step's start
                Y1[i] = x[i] + hg * fx[i]
            n1 = _stage(x, hg, Y1, cmd, wrench, geo, par, mass, com, inertia, gravity, ws, W, f1, a1, stats)
            if n1 < 0:
                return STEP_KINEMATICS, clamps
            ok = n1 <= NEWTON_MAX
            if ok:
                for i in range(N_X):
                    base[i] = x[i] + (1 - GAMMA) * hs * f1[i]
                    Y2[i] = x[i] + hs * f1[i]
                n2 = _stage(base, hg, Y2, cmd, wrench, geo, par, mass, com, inertia, gravity, ws, W, fx, aux_out,
                            stats)
                if n2 < 0:
                    return STEP_KINEMATICS, clamps
                ok = n2 <= NEWTON_MAX
            if ok:
                if max(n1, n2) > NEWTON_SLOW:
                    stats[S_ASKED] = 1.0
                break
            # fx was overwritten by the failed second stage: the derivative at x again
            stats[S_RHS] += 1
            rhs(x, cmd, wrench, geo, par, mass, com, inertia, gravity, ws, fx, a1)
            if not _renew(x, fx, hg, cmd, wrench, geo, par, mass, com, inertia, gravity, ws, W, stats):
                return STEP_NONFINITE, clamps
            stats[S_H] = hs
        if not ok:
            if pieces >= 2 ** MAX_HALVINGS:
                return STEP_NEWTON, clamps
            pieces *= 2
            stats[S_HALVINGS] += 1
            stats[S_RHS] += 1
            rhs(x, cmd, wrench, geo, par, mass, com, inertia, gravity, ws, fx, a1)
            continue
        for k in range(N_E):
            E[k] += hs * ((1 - GAMMA) * a1[AUX_POWER + k] + GAMMA * aux_out[AUX_POWER + k])
        x[:] = Y2
        below = False
        for i in range(P0, P0 + 7):
            below = below or x[i] < par[P_VACUUM]
        clamps += _clamp(x, par)
        if below:                                        # the clamp moved the state: its derivative again
            stats[S_RHS] += 1
            rhs(x, cmd, wrench, geo, par, mass, com, inertia, gravity, ws, fx, aux_out)
        done_h += hs
        stats[S_AGE] += 1.0
        stats[S_STEPS] += 1
    return STEP_OK, clamps


@jit(nogil=True)
def integrate(x, t, cmd, wrench, geo, par, mass, com, inertia, gravity, ws, W, stats, E, fx, xs, accel, auxs,
              energies, clamps):
    """Steps from ``t[0]`` through ``t[1:]`` (s, ``(n,)``), from ``x`` (updated to the last state; ``fx`` ``(N_X,)``
    its derivative, or NaN in its first entry: not known yet), the commands ``cmd`` ``(n, 3)`` held from each time
    to the next, the rock's ``wrench`` ``(6,)`` held throughout.  Writes per time ``xs`` ``(n, N_X)``, ``accel``
    ``(n, 4)``, ``auxs`` ``(n, N_AUX)``, ``energies`` ``(n, N_E)`` and ``clamps`` ``(n,)`` (row 0: the start).  The
    accelerations do not depend on the commands (only the spools' rates do), so a state's are those its step
    ended with.  Returns (status, the row it stopped at)."""
    aux = np.empty(N_AUX)
    if not fx[0] == fx[0]:
        stats[S_RHS] += 1
        if rhs(x, cmd[0], wrench, geo, par, mass, com, inertia, gravity, ws, fx, aux) != 0:
            return STEP_KINEMATICS, 0
        auxs[0] = aux
    xs[0] = x
    accel[0] = fx[V0:V0 + 4]
    energies[0] = E
    clamps[0] = 0
    for i in range(1, t.shape[0]):
        status, c = _step(x, fx, t[i] - t[i - 1], cmd[i - 1], wrench, geo, par, mass, com, inertia, gravity, ws, W,
                          stats, E, aux)
        if status != STEP_OK:
            return status, i
        xs[i] = x
        accel[i] = fx[V0:V0 + 4]
        auxs[i] = aux
        energies[i] = E
        clamps[i] = c
    return STEP_OK, t.shape[0]


@jit(nogil=True)
def head_link(x, accel, geo, rho_mm, out):
    """The head link ``out`` ``(24,)`` (:data:`~roadheader.kinematics.layout.LINK`, mm) at state ``x`` with
    accelerations ``accel`` ``(4,)``, computed from the strokes in mm and the slew as ``H / rho`` as
    :func:`~roadheader.kinematics.forward.forward` computes it from a table's columns (so that the cutting kernel
    sees, bit for bit, the head that ``roadheader loads --states`` of the written table sees)."""
    states = np.zeros((N_STATES, 1))
    links = np.empty((1, N_BODIES, N_LINK))
    loop = np.empty((9, 1))
    flags = np.zeros(1, dtype=np.int8)
    empty = np.empty(0)
    # x / MM, as the table's columns are made (not x * 1000: 1e-3 is not exact, and the two differ in the last bit)
    states[THETA1, 0] = x[Q0] / MM / rho_mm
    states[OMEGA1, 0] = x[V0] / MM / rho_mm
    states[ALPHA1, 0] = accel[0] / MM / rho_mm
    states[L_Y, 0], states[L_Y_DOT, 0], states[L_Y_DDOT, 0] = x[Q0 + 1] / MM, x[V0 + 1] / MM, accel[1] / MM
    states[L_S, 0], states[L_S_DOT, 0], states[L_S_DDOT, 0] = x[Q0 + 2] / MM, x[V0 + 2] / MM, accel[2] / MM
    states[THETA3, 0], states[OMEGA3, 0], states[ALPHA3, 0] = x[Q0 + 3], x[V0 + 3], accel[3]
    _evaluate(0, 1, geo, states, empty, states[0], False, links, empty, empty, empty, loop, flags)
    for k in range(N_LINK):
        out[k] = links[0, HEAD, k]
    return flags[0] & 3


@jit(nogil=True)
def kinetic_potential(xs, geo, par, mass, com, inertia, gravity, out):
    """Per state of ``xs`` ``(n, N_X)``: the kinetic energy ``v^T M v / 2`` (J, the drive's reflected inertia in it)
    and the potential energy ``-sum m_b g . c_b`` (J, the centres of mass from O1) into ``out`` ``(n, 2)``."""
    h = np.empty((3, 4))
    w = np.zeros(6)
    ws = np.zeros(N_WS)
    states = np.zeros((N_STATES, 1))
    links = np.empty((1, N_BODIES, N_LINK))
    loop = np.empty((9, 1))
    flags = np.zeros(1, dtype=np.int8)
    rho = par[RHO]
    for n in range(xs.shape[0]):
        x = xs[n]
        ws[WS_VALID] = 0.0                               # the exact mass matrix of each state
        mechanics(x, w, geo, mass, com, inertia, gravity, rho, par[J_DRIVE], ws, h)
        ke = 0.0
        for i in range(4):
            for j in range(4):
                ke += 0.5 * x[V0 + i] * ws[WS_M + 4 * i + j] * x[V0 + j]
        _strokes(states, 0, x, rho)
        _evaluate_links(geo, states, links, loop, flags)
        pe = 0.0
        for b in range(N_BODIES):
            for d in range(3):
                c = links[0, b, ORIGIN + d] / MM_PER_M
                for e in range(3):
                    c += links[0, b, ROTATION + 3 * d + e] * com[b, e]
                pe -= mass[b] * gravity[d] * c
        out[n, 0], out[n, 1] = ke, pe
