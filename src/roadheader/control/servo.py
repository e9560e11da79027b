"""Per-actuator position loops: setpoints and their rates (mm, mm/s) to valve commands in [-1, 1].

For actuator X (slew H, lift l_Y, sleeve l_S), with the position error ``e = x_ref - x`` (mm, measured) and its
integral::

    u = (v_ref + kp e + ki int e dt) / g_X          clipped to [-1, 1]; the integral held while u saturates

``g_X`` (mm/s per unit opening) is the valve's no-load flow gain: a zero-lapped valve at opening u moving a
cylinder with no load at ``v = g u``, where (the two metering edges in series, ``Q = K_v u sqrt(dp)``, the rod
sides' force balance ``p_a A_a = p_b A_b``)::

    g_extend  = K_v sqrt((p_s A_a - p_t A_b) / (A_a^3 + A_b^3))
    g_retract = K_v sqrt((p_s A_b - p_t A_a) / (A_a^3 + A_b^3))

so ``v_ref / g`` is the rate feedforward (the load's share of the pressure drop is left to the feedback: the
integral takes the gravity and the rock's mean force).

Dynamic pressure feedback (Merritt, *Hydraulic Control Systems*, 1967, sec. 7.3; Jelali & Kroll, *Hydraulic Servo-
systems*, 2003, sec. 8.4): the rate asked is lowered by ``c F_hp``, ``F = p_a A_a - p_b A_b`` the cylinder's force
from its two pressure transducers (N) and ``F_hp`` its part above ``pressure_corner`` Hz (a first-order high pass,
so that gravity and the rock's mean force load no steady error on the stroke).  A closed critical-centre valve
leaves the oil column undamped (the boom rang at its lift mode, ~7 Hz, +-2.5 mm and 0.3..22 MPa under the head's
pulsing load); the feedback acts as the leakage flow ``Q = c A_a F`` across the piston would, which damps the load
mass on the oil spring by (Merritt's ``zeta_h = K_ce / A sqrt(beta M / V)``, here with ``k_h`` the column's stiffness)::

    zeta_pf = c sqrt(k_h m) / 2          so       c = 2 zeta_pf / sqrt(k_h m)

with ``zeta_pf`` the ``[control] damping`` asked of each actuator and ``k_h``, ``m`` of the linearised loop at the
state the servo is tuned at (the cycle's start).  Unlike a real leak it costs no oil at rest (the high pass).

Stability (:func:`loop_gain_limit`): the loop from the opening to the stroke, linearised about a state::

    G_X(s) = g / s * w_v / (s + w_v) * w_h^2 / (s^2 + 2 zeta w_h s + w_h^2)
    F = m (x'' + 2 zeta w_h x')                            (the cylinder's force, for the pressure feedback)

(the spool's first-order lag ``w_v = 2 pi valve_bandwidth``; the hydraulic resonance ``w_h = sqrt(k_h / m)`` with
the oil column's stiffness ``k_h = beta (A_a^2 / V_a + A_b^2 / V_b)`` and ``m`` the mass the mass matrix reflects
to the cylinder, the freely turning head eliminated, as tests/test_forward.py measures it; ``zeta = b / (2 m
w_h)`` with ``b`` the friction's slope at the state's rate ``v`` (at least :data:`FRICTION_RATES` ``v_f``), viscous plus
Coulomb ``F_c / v_f sech^2(v / v_f)``; in motion the viscous part and the rock damp it).
It is sampled with a zero-order hold at the controller's period and closed by the servo's law
(:func:`closed_loop`); ``kp`` above ``kp_margin`` (default 1/2) of the largest stable one is refused with one line.
The linear step response (:func:`step_response`) is what tests/test_control.py holds the plant's to.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import checks
from ..dynamics import hydraulic as hk
from ..dynamics.forward import ForwardModel
from ..errors import InputError, fmt
from ..model.units import MM
from .interface import PRESSURES

#: The actuators a servo drives, in valve order, and their stroke names.
AXES = ("H", "l_Y", "l_S")
#: The friction's slope is taken at a rate of at least this many ``friction_velocity``: a loop that moves the
#: stroke leaves the Coulomb friction's smooth sign, whose slope at rest would damp the resonance far more than
#: in motion.  Chosen, not derived: with 2, transverse-72's linearised slew and lift loops are stable below kp
#: = 7.2 and 4.6 1/s, and the plant's (tests/test_control.py) settle a 20 mm step at kp = 4 and ring at kp = 6.
FRICTION_RATES = 2.0


@dataclass(frozen=True)
class ControlGains:
    """The servo loops (``[control]``): ``kp`` (1/s) position gain per actuator (H, l_Y, l_S): mm/s of rate asked per
    mm of error, the loop's crossover; ``ki`` (1/s^2) the integral gain; ``period`` (s) the controller's sample
    time; ``kp_margin`` the largest fraction of the gain margin a ``kp`` may take.

    ``damping`` the damping ratio the pressure feedback adds to each actuator's hydraulic mode (module
    docstring); ``pressure_corner`` Hz the high pass of the cylinder forces it feeds back.

    Defaults (chosen, not measured): ``kp`` 2 1/s on every stroke (a 0.5 s time constant; on transverse-72 at
    rest a third or less of the stability limit, see :func:`check_gains`), ``ki = kp^2 / 40`` (the PI's zero
    at a twentieth of the crossover: it takes the load's mean force, and a step overshoots little), 100 Hz;
    ``damping`` 0.15 on the slew and the lift, none on the sleeve, ``pressure_corner`` 3 Hz.  On transverse-72's
    sampled linearised loops (:func:`closed_loop`, kp 2, 2 samples' delay) the slew's mode goes from 4.4 Hz at zeta
    0.11 to 4.2 Hz at 0.28, the lift's from 7.0 Hz at 0.04 to 7.1 Hz at 0.22 (the high pass's phase lead at the
    modes offsets some of the spool's 20 Hz lag); the sleeve's 18.5 Hz mode at the valve's own bandwidth is damped
    less by any feedback (0.22 -> 0.17 at 0.15).  Not more, nor a lower corner: the head's cutting load pulses at
    its lacing's 2 Hz (3 starts at 40 rpm) by up to ~800 kN on the lift, and feedback that passes them makes the
    boom give way to them (with 0.3 at 1 Hz the lift yielded 8 mm under each pulse, the head 90 mm off its path in
    limestone-100; 0.15 at 3 Hz: 33 mm).
    """

    kp: tuple[float, float, float] = (2.0, 2.0, 2.0)
    ki: tuple[float, float, float] = (0.1, 0.1, 0.1)
    period: float = 0.01
    kp_margin: float = 0.5
    damping: tuple[float, float, float] = (0.15, 0.15, 0.0)
    pressure_corner: float = 3.0

    def __post_init__(self):
        for name in ("kp", "ki", "damping"):
            v = checks.real_array(getattr(self, name), name, ndim=1, finite=True)
            if v.shape != (3,) or (v < 0).any():
                given = ", ".join(fmt(float(a)) for a in v)
                raise InputError(f"control.{name} must be 3 values >= 0 (H, l_Y, l_S), got {given}", key=name)
            object.__setattr__(self, name, tuple(float(a) for a in v))
        object.__setattr__(self, "period", checks.real(self.period, "control.period", unit="s", lo=1e-4, hi=0.1))
        object.__setattr__(self, "pressure_corner", checks.real(self.pressure_corner, "control.pressure_corner",
                                                                unit="Hz", lo=0.0, hi=0.5 / self.period))
        object.__setattr__(self, "kp_margin", checks.real(self.kp_margin, "control.kp_margin", unit="", lo=0.0, lo_open=True,
                                                          hi=1.0))


@dataclass(frozen=True)
class Linearised:
    """One actuator's linear model about a state (module docstring): ``g`` mm/s per unit opening (extending),
    ``w_v``, ``w_h`` rad/s, ``zeta``, ``m`` kg, ``k_h`` N/m."""

    g: float
    w_v: float
    w_h: float
    zeta: float
    m: float
    k_h: float

    def state_space(self):
        """``(A, B, C)`` of ``G(s)`` without the delay: states (stroke mm, rate mm/s, accel mm/s^2, spool), input
        the opening, output the stroke."""
        wv, wh, z = self.w_v, self.w_h, self.zeta
        A = np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, -wh ** 2, -2 * z * wh, wh ** 2 * self.g], [0, 0, 0, -wv]],
                     dtype=float)
        B = np.array([[0.0], [0.0], [0.0], [wv]])
        C = np.array([[1.0, 0.0, 0.0, 0.0]])
        return A, B, C


def no_load_gains(model: ForwardModel) -> np.ndarray:
    """``(3, 2)`` mm/s per unit opening, extending and retracting, of slew, lift and sleeve (module docstring)."""
    par = model.par
    Aa, Ab, Kv = (par[hk.PARAMS.slice(k)] for k in ("area_a", "area_b", "k_valve"))
    F = stall_forces(min(par[hk.P_SUPPLY], par[hk.P_RELIEF]), par[hk.P_TANK], Aa, Ab)
    den = Aa ** 3 + Ab ** 3
    return np.stack([Kv * np.sqrt(F[:, 0] / den), Kv * np.sqrt(F[:, 1] / den)], axis=1) / MM


def stall_forces(p_s, p_t, area_a, area_b) -> np.ndarray:
    """``(3, 2)``: the force each cylinder stalls at extending (supply ``p_s`` on the cap side ``area_a``, tank
    ``p_t`` on the rod side ``area_b``) and retracting (the sides swapped), of slew, lift and sleeve ``(3,)`` areas;
    Pa and m^2 give N, MPa and mm^2 too."""
    return np.stack([p_s * area_a - p_t * area_b, p_s * area_b - p_t * area_a], axis=1)


def linearise(model: ForwardModel, x: np.ndarray) -> list[Linearised]:
    """The three actuators' :class:`Linearised` at state ``x`` (SI, :data:`~roadheader.dynamics.hydraulic.X`)."""
    par = model.par
    M = model.mass_matrix(x)
    g = no_load_gains(model)
    beta = par[hk.BETA]
    out = []
    for k in range(3):
        m = M[k, k] - M[k, 3] ** 2 / M[3, 3]
        Aa, Ab = par[hk.A_A + k], par[hk.A_B + k]
        q, lo, hi = x[hk.Q0 + k], par[hk.X_MIN + k], par[hk.X_MAX + k]
        Va, Vb = par[hk.DEAD_A + k] + Aa * (q - lo), par[hk.DEAD_B + k] + Ab * (hi - q)
        k_h = beta * (Aa ** 2 / Va + Ab ** 2 / Vb)
        w_h = float(np.sqrt(k_h / m))
        v = max(abs(x[hk.V0 + k]), FRICTION_RATES * par[hk.V_FRICTION])
        b = par[hk.F_VISCOUS + k] + par[hk.F_COULOMB + k] / par[hk.V_FRICTION] / np.cosh(v / par[hk.V_FRICTION]) ** 2
        zeta = float(b / (2 * m * w_h))
        out.append(Linearised(float(g[k, 0]), float(par[hk.W_VALVE + k]), w_h, zeta, float(m), float(k_h)))
    return out


def closed_loop(lin: Linearised, kp: float, ki: float, period: float, delay: int = 0, c: float = 0.0,
                corner: float = 0.0):
    """The sampled closed loop of one actuator: ``(F, G, H)`` with ``z_{k+1} = F z_k + G r``, stroke ``y_k = H z_k``
    (``r`` a constant setpoint, mm): ``G(s)`` discretised with a zero-order hold over ``period`` s
    (:func:`scipy.signal.cont2discrete`), the measured stroke ``delay`` samples late, the force (module docstring)
    measured at once, and the servo's law ``u_k = (kp e_k + ki I_k - c (F_k - L_k)) / g``, ``I_{k+1} = I_k + period
    e_k``, ``L_{k+1} = L_k + a (F_k - L_k)`` (``c`` mm/s per N, ``L`` the force's low pass at ``corner`` Hz, ``a = 1
    - exp(-2 pi corner period)``; :meth:`Servo.command` without feedforward).  ``z``: the plant's four states, the
    integral, ``L``, the delayed strokes."""
    from scipy.signal import cont2discrete

    A, B, C = lin.state_space()
    Ad, Bd, Cd, _, _ = cont2discrete((A, B, C, np.zeros((1, 1))), period, method="zoh")
    n = A.shape[0]
    N = n + 2 + delay                      # plant, integral, force low pass, the delayed strokes
    F, G, H = np.zeros((N, N)), np.zeros(N), np.zeros(N)
    y = np.zeros(N)                         # the measured stroke as a row of z
    if delay:
        y[n + 1 + delay] = 1.0
        F[n + 2, :n] = Cd[0]
        for j in range(1, delay):
            F[n + 2 + j, n + 1 + j] = 1.0
    else:
        y[:n] = Cd[0]
    force = np.zeros(N)                     # N: m (x'' + 2 zeta w_h x') of the plant's mm units
    force[1], force[2] = lin.m * 2 * lin.zeta * lin.w_h / 1e3, lin.m / 1e3
    unit = np.eye(N)
    a = 1.0 - np.exp(-2 * np.pi * corner * period)
    F[:n, :n] = Ad
    F[:n] += np.outer(Bd[:, 0], (-kp * y + ki * unit[n] - c * (force - unit[n + 1])) / lin.g)
    G[:n] = Bd[:, 0] * kp / lin.g
    F[n] += -period * y
    F[n, n] += 1.0
    G[n] = period
    F[n + 1] = a * force + (1.0 - a) * unit[n + 1]
    H[:n] = Cd[0]
    return F, G, H


def pressure_gain(lin: Linearised, zeta: float) -> float:
    """The pressure feedback's ``c`` (mm/s per N) that adds ``zeta`` to the damping of ``lin``'s hydraulic mode:
    ``2 zeta / sqrt(k_h m)`` (module docstring)."""
    return 2e3 * zeta / np.sqrt(lin.k_h * lin.m)


def step_response(lin: Linearised, gains: ControlGains, k: int, steps: int, delay: int = 0) -> np.ndarray:
    """The stroke's response ``(steps,)`` (per unit setpoint step, from rest) of actuator ``k``'s sampled loop, its
    pressure feedback as ``gains`` asks."""
    F, G, H = closed_loop(lin, gains.kp[k], gains.ki[k], gains.period, delay, pressure_gain(lin, gains.damping[k]),
                          gains.pressure_corner)
    z, out = np.zeros(F.shape[0]), np.empty(steps)
    for i in range(steps):
        out[i] = H @ z
        z = F @ z + G
    return out


def frequency_response(lin: Linearised, gains: ControlGains, k: int, freq: np.ndarray, delay: int = 0) -> np.ndarray:
    """The stroke's response per unit setpoint ``(n,)`` complex (gain and phase) of actuator ``k``'s sampled loop
    (:func:`closed_loop`, its pressure feedback as ``gains`` asks) to setpoint sines of ``freq`` ``(n,)`` Hz:
    ``H (z I - F)^-1 G`` at ``z = exp(2 pi i f period)``."""
    F, G, H = closed_loop(lin, gains.kp[k], gains.ki[k], gains.period, delay, pressure_gain(lin, gains.damping[k]),
                          gains.pressure_corner)
    z = np.exp(2j * np.pi * np.asarray(freq, dtype=float) * gains.period)
    eye = np.eye(F.shape[0])
    return np.array([H @ np.linalg.solve(zk * eye - F, G) for zk in z])


def loop_gain_limit(lin: Linearised, period: float, delay: int = 0, c: float = 0.0, corner: float = 0.0) -> float:
    """The largest stable ``kp`` (1/s) of the proportional sampled loop (:func:`closed_loop`, ``ki = 0``, the
    pressure feedback ``c``, ``corner``): the spectral radius of ``F`` crosses 1 there (bisection on a log scale, to
    0.1 %; 0 when the loop is unstable at any gain, as too much pressure feedback makes it)."""
    def stable(kp):
        F = closed_loop(lin, kp, 0.0, period, delay, c, corner)[0]
        loop = np.delete(np.delete(F, 4, axis=0), 4, axis=1)       # without the (unused, ki = 0) integral
        return np.abs(np.linalg.eigvals(loop)).max() < 1.0

    lo, hi = 1e-3, 1e4
    if not stable(lo):
        return 0.0
    while hi / lo > 1.001:
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return float(lo)


def check_gains(gains: ControlGains, model: ForwardModel, x: np.ndarray, delay: int = 0,
                lins: list[Linearised] | None = None) -> np.ndarray:
    """The three stability limits of ``kp`` (1/s) at state ``x`` (:func:`loop_gain_limit`, the measurement
    ``delay`` samples late); :class:`InputError` (one line) when a ``kp`` exceeds ``kp_margin`` of its own.
    ``lins``: :func:`linearise` of ``model`` at ``x`` when the caller has it (it builds the servo on the same)."""
    lins = linearise(model, x) if lins is None else lins
    limits = np.array([loop_gain_limit(lin, gains.period, delay, pressure_gain(lin, z), gains.pressure_corner)
                       for lin, z in zip(lins, gains.damping)])
    for k, (kp, lim) in enumerate(zip(gains.kp, limits)):
        if kp > gains.kp_margin * lim:
            loop = (f"the linearised loop (hydraulic resonance {lins[k].w_h / 2 / np.pi:.3g} Hz, damping "
                    f"{lins[k].zeta:.2g}, pressure feedback adding {gains.damping[k]:g}, valve lag, {gains.period:g} s "
                    f"samples, {delay} samples' delay)")
            if lim == 0.0:
                raise InputError(f"control.damping = {gains.damping[k]:g} for {AXES[k]} makes its loop unstable at any "
                                 f"kp: {loop} has no stable gain; give less damping", key="damping")
            raise InputError(f"control.kp = {kp:g} 1/s for {AXES[k]} makes its loop unstable or nearly so: {loop} is "
                             f"stable below {lim:.3g} 1/s; give at most {gains.kp_margin * lim:.3g}", key="kp")
    return limits


@dataclass
class Servo:
    """The three PI position loops with rate feedforward and dynamic pressure feedback (module docstring), stepped
    once per ``gains.period``: ``g`` ``(3, 2)`` the no-load gains (mm/s per unit opening, extending, retracting),
    ``c`` ``(3,)`` the pressure feedback (mm/s per N), ``areas`` ``(3, 2)`` the cap and rod side areas (mm^2)."""

    gains: ControlGains
    g: np.ndarray
    c: np.ndarray
    areas: np.ndarray
    integral: np.ndarray = field(default_factory=lambda: np.zeros(3))
    low: np.ndarray | None = None          # the forces' low pass (N); None until the first reading

    def __post_init__(self):
        # what command() reads every period, once: the gains as arrays, the low pass's step factor, the
        # extending and retracting gains apart
        self._kp, self._ki = np.asarray(self.gains.kp), np.asarray(self.gains.ki)
        self._a = 1.0 - np.exp(-2 * np.pi * self.gains.pressure_corner * self.gains.period)
        self._g_extend, self._g_retract = self.g[:, 0].copy(), self.g[:, 1].copy()

    @classmethod
    def of(cls, gains: ControlGains, model: ForwardModel, x: np.ndarray,
           lins: list[Linearised] | None = None) -> Servo:
        """The servo of ``model``, its pressure feedback tuned on the linearised loops at state ``x`` (SI;
        ``lins`` those loops, :func:`linearise`, when the caller has them)."""
        lins = linearise(model, x) if lins is None else lins
        c = np.array([pressure_gain(lin, z) for lin, z in zip(lins, gains.damping)])
        par = model.par
        areas = np.stack([par[hk.PARAMS.slice("area_a")], par[hk.PARAMS.slice("area_b")]], axis=1) / MM ** 2
        return cls(gains, no_load_gains(model), c, areas)

    def forces(self, values: dict[str, float]) -> np.ndarray:
        """The cylinders' forces ``(3,)`` N from a reading's chamber pressures ``values["p_a_H"]`` ... ``["p_b_S"]``
        (MPa, ``N/mm^2``; :class:`~roadheader.control.interface.Reading`)."""
        p = np.array([values[k] for k in PRESSURES]).reshape(3, 2)
        return p[:, 0] * self.areas[:, 0] - p[:, 1] * self.areas[:, 1]

    def command(self, ref: np.ndarray, rate: np.ndarray, measured: np.ndarray, force: np.ndarray) -> np.ndarray:
        """Valve commands ``(3,)`` in [-1, 1] for setpoints ``ref`` (mm), their rates ``rate`` (mm/s), the
        measured strokes ``measured`` (mm) and cylinder forces ``force`` (N, :meth:`forces`), each ``(3,)``."""
        if self.low is None:
            self.low = np.array(force, dtype=float)
        e = ref - measured
        v = rate + self._kp * e + self._ki * self.integral - self.c * (force - self.low)
        self.low += self._a * (force - self.low)
        u = v / np.where(v >= 0, self._g_extend, self._g_retract)
        free = np.abs(u) < 1.0
        self.integral += np.where(free, e, 0.0) * self.gains.period       # held while saturated (anti-windup)
        return np.clip(u, -1.0, 1.0)
