"""The compiled kernel: loop, chain of links and picks of states x picks in one numba-compiled pass.

Why numba: the work is a few dozen lines of scalar arithmetic per (state, pick)
that must run at compiled speed over 10^8 pick-states, on 1 or 2 threads, and
install on a fresh machine from PyPI alone.  numba compiles the Python below with
LLVM, threads it with ``prange``, and caches the machine code beside the package
(or, where that is not writable, in numba's user cache; where neither is, it
compiles at each start instead of failing).

The arithmetic is that of :mod:`~roadheader.kinematics.chain` (the readable NumPy
form, which the tests hold this to, 1e-12 relative) written on scalars:
the loop closure (closed form, or theta2 given by the caller for Newton), the six
links by the rigid-body recursion, then every pick carried by the head link.
The options and helpers are :mod:`roadheader.compiled`'s.

How it keeps up with C (benchmarks/bench_kernel.py times it against a hand-written
C version, gcc -O3 -march=native): the per-state work is one loop whose helpers
take only scalars and tuples (an array passed to a helper costs an atomic
reference count per call); stores use constant inner indices (a tuple indexed by
a loop variable is spilled to memory); the pick loop runs on flat arrays with
unsigned indices (a signed index is checked for wraparound, which stops LLVM
vectorizing the loop).

Layout (:mod:`~roadheader.kinematics.layout`, every packed array defined once): ``geo`` from :func:`pack`
(:data:`~roadheader.kinematics.layout.GEOMETRY`); ``states`` ``(12, n_states)`` in
:data:`~roadheader.kinematics.layout.STATES` order; ``r1`` ``(n_picks, 3)``; outputs ``links``
``(n_states, 6, 24)`` (bodies :data:`~roadheader.kinematics.layout.BODIES`, fields
:data:`~roadheader.kinematics.layout.LINK`: origin 3, rotation 9 row-major, omega 3, alpha 3, velocity 3,
acceleration 3), ``position``, ``velocity``, ``acceleration`` ``(n_states, n_picks, 3)`` (the drivers take
``r1`` and these three as their flat C-order views: :func:`run` passes them so; numba would compile any other
shape without complaint, so call the drivers through :func:`run`, or as
:func:`~roadheader.kinematics.model.forward_kinematics` does), ``loop`` ``(9, n_states)``
(:data:`~roadheader.kinematics.layout.LOOP`: theta2, omega2, alpha2, theta4, omega4, alpha4, b1,
dtheta2/dl_Y, dtheta4/dl_Y), and ``flags`` ``(n_states,)`` int8, a bit set: :data:`UNREACHABLE`,
:data:`SINGULAR`, :data:`INVALID` (a state value non-finite, beyond :mod:`~roadheader.model.bounds`, or
outside ``[limits]``; such states are still evaluated, their NaN propagating).
"""

from __future__ import annotations

import math
import os
import threading

import numba
import numpy as np
from numba.np.unsafe.ndarray import to_fixed_tuple

from ..compiled import cross, half_open, inline, jit, rot, rot_z
from ..model import bounds
from ..model.geometry import Geometry
from .layout import (
    ACCELERATION, ALPHA, ALPHA1, ALPHA3, BARREL, BOOM, GEOMETRY, G_A, G_BOUNDS, G_BRANCH, G_COS_PHI, G_D, G_HI,
    G_LIMIT_L_S, G_LIMIT_L_Y, G_LIMIT_THETA1, G_LO, G_L_J, G_L_Z, G_R2, G_R3, G_R4, G_SIN_PHI, HEAD,
    LOOP_ALPHA2, LOOP_ALPHA4, LOOP_B1, LOOP_DTHETA2, LOOP_DTHETA4, LOOP_OMEGA2, LOOP_OMEGA4, LOOP_THETA2,
    LOOP_THETA4, L_S, L_S_DDOT, L_S_DOT, L_Y, L_Y_DDOT, L_Y_DOT, OMEGA, OMEGA1, OMEGA3, ORIGIN, ROD, ROTATION,
    SLEEVE, THETA1, THETA3, TURNTABLE, VELOCITY,
)
from .loop import SINGULAR_TOLERANCE

OK, UNREACHABLE, SINGULAR, INVALID = 0, 1, 2, 4
#: Unsigned index constants: numba checks every signed array index for a negative value (wraparound).
U1, U2, U3 = np.uint64(1), np.uint64(2), np.uint64(3)
#: The geometry vector's length, a compile-time constant for ``to_fixed_tuple``.
GEO_SIZE = GEOMETRY.size
#: Bound per state row (:data:`~roadheader.kinematics.layout.STATES`: angle, rate, acceleration of slew, lift,
#: sleeve, head).
STATE_BOUNDS = np.array([bounds.MAX_ANGLE, bounds.MAX_ANGULAR_RATE, bounds.MAX_ANGULAR_ACCEL,
                         bounds.MAX_LENGTH, bounds.MAX_LINEAR_RATE, bounds.MAX_LINEAR_ACCEL,
                         bounds.MAX_LENGTH, bounds.MAX_LINEAR_RATE, bounds.MAX_LINEAR_ACCEL,
                         bounds.MAX_ANGLE, bounds.MAX_ANGULAR_RATE, bounds.MAX_ANGULAR_ACCEL])


def pack(geom: Geometry, limits: np.ndarray) -> np.ndarray:
    """The kernel's geometry vector (float64, :data:`~roadheader.kinematics.layout.GEOMETRY`) of ``geom``,
    with ``limits`` ``(3, 2)`` (l_Y, l_S, theta1; +-inf where none)."""
    c = geom.loop
    lim = np.asarray(limits, dtype=float).reshape(3, 2)
    values = {"l_Z": geom.l_Z, "l_J": geom.l_J, "r2": geom.r2, "r3": geom.r3, "r4": geom.r4, "d": c.d, "K0": c.K0,
              "A": c.A, "cos_phi": math.cos(c.phi), "sin_phi": math.sin(c.phi), "branch": c.branch,
              "lo": c.interval[0], "hi": c.interval[1], "bounds": STATE_BOUNDS, "limit_l_Y": lim[0],
              "limit_l_S": lim[1], "limit_theta1": lim[2]}
    geo = np.empty(GEOMETRY.size)
    for name, _ in GEOMETRY:
        geo[GEOMETRY.slice(name)] = values[name]
    return geo


@inline
def _carry(o, w, al, v, a, r0, r1, r2):
    """A child's origin velocity and acceleration at rho = (r0, r1, r2) from the parent's origin
    (the parent's o, omega, alpha, v, a)."""
    c0, c1, c2 = cross(w[0], w[1], w[2], r0, r1, r2)
    d0, d1, d2 = cross(w[0], w[1], w[2], c0, c1, c2)
    e0, e1, e2 = cross(al[0], al[1], al[2], r0, r1, r2)
    return ((o[0] + r0, o[1] + r1, o[2] + r2), (v[0] + c0, v[1] + c1, v[2] + c2),
            (a[0] + e0 + d0, a[1] + e1 + d1, a[2] + e2 + d2))


@inline
def _spin(w, al, u0, u1, u2, rate, accel):
    """A revolute child's omega, alpha: the parent's plus rate u, accel u + omega_p x (rate u)."""
    c0, c1, c2 = cross(w[0], w[1], w[2], rate * u0, rate * u1, rate * u2)
    return ((w[0] + rate * u0, w[1] + rate * u1, w[2] + rate * u2),
            (al[0] + accel * u0 + c0, al[1] + accel * u1 + c1, al[2] + accel * u2 + c2))


@inline
def _slide(w, v, a, u0, u1, u2, rate, accel):
    """A prismatic child's extra velocity rate u and acceleration 2 omega_p x (rate u) + accel u."""
    c0, c1, c2 = cross(w[0], w[1], w[2], rate * u0, rate * u1, rate * u2)
    return ((v[0] + rate * u0, v[1] + rate * u1, v[2] + rate * u2),
            (a[0] + 2 * c0 + accel * u0, a[1] + 2 * c1 + accel * u1, a[2] + 2 * c2 + accel * u2))


@inline
def _loop_closure(g, lY, lYd, lYdd, th2, use_given):
    """The loop (loop.py): flag bits, then theta2, cos, sin, omega2, alpha2, theta4, cos, sin, omega4, alpha4,
    b1, dtheta2/dl_Y, dtheta4/dl_Y.  ``g`` is the packed geometry as a tuple; ``th2`` used if ``use_given``."""
    r3x, r3y = g[G_R3], g[G_R3 + 1]  # r3[2] and d[2] cancel: the cylinder moves in a plane normal to z
    dx, dy = g[G_D], g[G_D + 1]
    A, cphi, sphi, branch, lo, hi = g[G_A], g[G_COS_PHI], g[G_SIN_PHI], g[G_BRANCH], g[G_LO], g[G_HI]
    flag = OK
    # x = K3 / A and sqrt(1 - x^2) as loop.closure: exact near the ends
    below, above = (hi - lY) * (hi + lY) / A, (lY - lo) * (lY + lo) / A
    x = (above - below) / 2
    if lY <= 0.0 or lY < lo or lY > hi:  # NaN compares false: it propagates instead
        flag |= UNREACHABLE
        x = math.nan
    root = math.sqrt(below * above)  # = |b1| / (|d_xy| |r3_xy|), 0 at the singular ends
    if use_given:
        c2, s2 = math.cos(th2), math.sin(th2)
    else:  # cos and sin of phi + branch acos(x)
        c2 = cphi * x - branch * sphi * root
        s2 = sphi * x + branch * cphi * root
        th2 = half_open(math.atan2(s2, c2))
    R2r3x, R2r3y = c2 * r3x - s2 * r3y, s2 * r3x + c2 * r3y
    g1x, g1y = -s2 * r3x - c2 * r3y, c2 * r3x - s2 * r3y       # R2 Sz r3
    b1 = dx * g1x + dy * g1y
    b2 = -(dx * R2r3x + dy * R2r3y)                            # d . R2 Sz^2 r3
    if root <= SINGULAR_TOLERANCE:
        flag |= SINGULAR
        b1 = math.nan
    cx, cy = dx + R2r3x, dy + R2r3y                            # the cylinder O4 -> O5, length l_Y
    th4 = half_open(math.atan2(cy, cx))
    ln = math.sqrt(cx * cx + cy * cy)
    c4, s4 = cx / ln, cy / ln
    G1 = -s4 * g1x + c4 * g1y                                  # e2 . R4^T R2 Sz r3
    G2 = s4 * R2r3x - c4 * R2r3y                               # e2 . R4^T R2 Sz^2 r3
    w2 = lY * lYd / b1
    a2 = (lY * lYdd + lYd * lYd - b2 * w2 * w2) / b1
    w4 = w2 * G1 / lY
    a4 = (a2 * G1 + w2 * w2 * G2 - 2 * lYd * w4) / lY
    k2 = lY / b1
    return flag, th2, c2, s2, w2, a2, th4, c4, s4, w4, a4, b1, k2, k2 * G1 / lY


@inline
def _chain(g, th1, w1, a1, c2, s2, w2, a2, lS, lSd, lSdd, th3, w3, a3, c4, s4, w4, a4, lY, lYd, lYdd):
    """The six links (chain.py) in :data:`~roadheader.kinematics.layout.BODIES` order, each as (origin, rotation
    9-tuple row-major, omega, alpha, v, a)."""
    l_Z, l_J = g[G_L_Z], g[G_L_J]
    c1, s1 = math.cos(th1), math.sin(th1)
    zero = (0.0, 0.0, 0.0)
    R1 = (c1, 0.0, s1, 0.0, 1.0, 0.0, -s1, 0.0, c1)
    w_t, al_t = (0.0, w1, 0.0), (0.0, a1, 0.0)
    turntable = (zero, R1, w_t, al_t, zero, zero)
    zt0, zt1, zt2 = s1, 0.0, c1                                # the turntable's z axis
    o, v, a = _carry(zero, w_t, al_t, zero, zero, c1 * l_Z, 0.0, -s1 * l_Z)
    Rb = rot_z(R1, c2, s2)
    w_b, al_b = _spin(w_t, al_t, zt0, zt1, zt2, w2, a2)
    boom = (o, Rb, w_b, al_b, v, a)
    L = l_J + lS
    o, v, a = _carry(o, w_b, al_b, v, a, L * Rb[0], L * Rb[3], L * Rb[6])
    v, a = _slide(w_b, v, a, Rb[0], Rb[3], Rb[6], lSd, lSdd)
    sleeve = (o, Rb, w_b, al_b, v, a)
    r0, r1_, r2_ = rot(Rb, g[G_R2], g[G_R2 + 1], g[G_R2 + 2])
    o, v, a = _carry(o, w_b, al_b, v, a, r0, r1_, r2_)
    w_h, al_h = _spin(w_b, al_b, Rb[2], Rb[5], Rb[8], w3, a3)
    head = (o, rot_z(Rb, math.cos(th3), math.sin(th3)), w_h, al_h, v, a)
    r0, r1_, r2_ = rot(R1, g[G_R4], g[G_R4 + 1], g[G_R4 + 2])
    o, v, a = _carry(zero, w_t, al_t, zero, zero, r0, r1_, r2_)
    Rc = rot_z(R1, c4, s4)
    w_c, al_c = _spin(w_t, al_t, zt0, zt1, zt2, w4, a4)
    barrel = (o, Rc, w_c, al_c, v, a)
    o, v, a = _carry(o, w_c, al_c, v, a, lY * Rc[0], lY * Rc[3], lY * Rc[6])
    v, a = _slide(w_c, v, a, Rc[0], Rc[3], Rc[6], lYd, lYdd)
    rod = (o, Rc, w_c, al_c, v, a)
    return turntable, boom, sleeve, head, barrel, rod


@inline
def _within(g, th1, w1, a1, lY, lYd, lYdd, lS, lSd, lSdd, th3, w3, a3):
    """Every state value finite and within the physical bounds, and the strokes within ``[limits]``."""
    b = G_BOUNDS
    return (abs(th1) <= g[b + THETA1] and abs(w1) <= g[b + OMEGA1] and abs(a1) <= g[b + ALPHA1]
            and abs(lY) <= g[b + L_Y] and abs(lYd) <= g[b + L_Y_DOT] and abs(lYdd) <= g[b + L_Y_DDOT]
            and abs(lS) <= g[b + L_S] and abs(lSd) <= g[b + L_S_DOT] and abs(lSdd) <= g[b + L_S_DDOT]
            and abs(th3) <= g[b + THETA3] and abs(w3) <= g[b + OMEGA3] and abs(a3) <= g[b + ALPHA3]
            and g[G_LIMIT_L_Y] <= lY <= g[G_LIMIT_L_Y + 1] and g[G_LIMIT_L_S] <= lS <= g[G_LIMIT_L_S + 1]
            and g[G_LIMIT_THETA1] <= th1 <= g[G_LIMIT_THETA1 + 1])


@inline
def _evaluate(lo, hi, geo, states, r1, theta2_given, use_given, links, position, velocity, acceleration, loop, flags):
    """States ``lo .. hi - 1``: loop, links, picks; returns how many were flagged.

    The whole per-state work is in this one loop, with only scalars passed to the helpers: an array passed to
    a helper per state would cost numba an atomic reference count per array per call.
    """
    g = to_fixed_tuple(geo, GEO_SIZE)
    flagged = 0
    for i in range(lo, hi):
        th1, w1, a1 = states[THETA1, i], states[OMEGA1, i], states[ALPHA1, i]
        lY, lYd, lYdd = states[L_Y, i], states[L_Y_DOT, i], states[L_Y_DDOT, i]
        lS, lSd, lSdd = states[L_S, i], states[L_S_DOT, i], states[L_S_DDOT, i]
        th3, w3, a3 = states[THETA3, i], states[OMEGA3, i], states[ALPHA3, i]
        flag, th2, c2, s2, w2, a2, th4, c4, s4, w4, a4, b1, k2, k4 = _loop_closure(
            g, lY, lYd, lYdd, theta2_given[i], use_given)
        if not _within(g, th1, w1, a1, lY, lYd, lYdd, lS, lSd, lSdd, th3, w3, a3):
            flag |= INVALID
        flags[i] = flag
        flagged += flag != OK
        (loop[LOOP_THETA2, i], loop[LOOP_OMEGA2, i], loop[LOOP_ALPHA2, i], loop[LOOP_THETA4, i],
         loop[LOOP_OMEGA4, i], loop[LOOP_ALPHA4, i], loop[LOOP_B1, i], loop[LOOP_DTHETA2, i],
         loop[LOOP_DTHETA4, i]) = th2, w2, a2, th4, w4, a4, b1, k2, k4
        bodies = _chain(g, th1, w1, a1, c2, s2, w2, a2, lS, lSd, lSdd, th3, w3, a3, c4, s4, w4, a4, lY, lYd, lYdd)
        # Unrolled at compile time: each body's stores use constant indices.
        for b, body in numba.literal_unroll(((TURNTABLE, bodies[TURNTABLE]), (BOOM, bodies[BOOM]),
                                             (SLEEVE, bodies[SLEEVE]), (HEAD, bodies[HEAD]),
                                             (BARREL, bodies[BARREL]), (ROD, bodies[ROD]))):
            o, R, w, al, v, a = body
            links[i, b, ORIGIN], links[i, b, ORIGIN + 1], links[i, b, ORIGIN + 2] = o
            (links[i, b, ROTATION], links[i, b, ROTATION + 1], links[i, b, ROTATION + 2], links[i, b, ROTATION + 3],
             links[i, b, ROTATION + 4], links[i, b, ROTATION + 5], links[i, b, ROTATION + 6],
             links[i, b, ROTATION + 7], links[i, b, ROTATION + 8]) = R
            links[i, b, OMEGA], links[i, b, OMEGA + 1], links[i, b, OMEGA + 2] = w
            links[i, b, ALPHA], links[i, b, ALPHA + 1], links[i, b, ALPHA + 2] = al
            links[i, b, VELOCITY], links[i, b, VELOCITY + 1], links[i, b, VELOCITY + 2] = v
            links[i, b, ACCELERATION], links[i, b, ACCELERATION + 1], links[i, b, ACCELERATION + 2] = a
        # the picks, carried by the head link (points fixed in the head)
        # Flat arrays and unsigned indices: a constant stride and no negative-index checks let LLVM
        # vectorize this loop over the picks (r1 is (3 p,), the outputs (3 n p,)).
        (o0, o1, o2), R, (w0, w1_, w2_), (al0, al1, al2), (v0, v1, v2), (a0, a1_, a2_) = bodies[HEAD]
        p = np.uint64(r1.shape[0]) // U3
        base = np.uint64(i) * p * U3
        for j in range(p):
            s = U3 * j
            q = base + s
            x0, x1, x2 = rot(R, r1[s], r1[s + U1], r1[s + U2])
            c0, c1, c2_ = cross(w0, w1_, w2_, x0, x1, x2)
            d0, d1, d2 = cross(w0, w1_, w2_, c0, c1, c2_)
            e0, e1, e2 = cross(al0, al1, al2, x0, x1, x2)
            position[q], position[q + U1], position[q + U2] = o0 + x0, o1 + x1, o2 + x2
            velocity[q], velocity[q + U1], velocity[q + U2] = v0 + c0, v1 + c1, v2 + c2_
            acceleration[q] = a0 + e0 + d0
            acceleration[q + U1] = a1_ + e1 + d1
            acceleration[q + U2] = a2_ + e2 + d2
    return flagged


@jit()
def _evaluate_block(lo, hi, geo, states, r1, theta2_given, use_given, links, position, velocity, acceleration,
                    loop, flags):
    # A function of its own, called once per block of states: numba's parfor analysis cannot follow the
    # tuple arithmetic inlined into a prange body.
    return _evaluate(lo, hi, geo, states, r1, theta2_given, use_given, links, position, velocity, acceleration,
                     loop, flags)


#: States per block of the parallel driver.
BLOCK = 64


# Two drivers of the one body: serial for small batches (no thread start-up), parallel for big ones.
# They must be distinct functions: numba's on-disk cache is keyed by the function, and one
# function compiled both ways would load the serial code for the parallel driver.
@jit(nogil=True)
def forward_serial(geo, states, r1, theta2_given, use_given, links, position, velocity, acceleration, loop, flags):
    return _evaluate(0, states.shape[1], geo, states, r1, theta2_given, use_given, links, position, velocity,
                     acceleration, loop, flags)


@jit(nogil=True, parallel=True)
def forward_parallel(geo, states, r1, theta2_given, use_given, links, position, velocity, acceleration, loop, flags):
    n = states.shape[1]
    blocks = (n + BLOCK - 1) // BLOCK
    flagged = 0
    for b in numba.prange(blocks):
        flagged += _evaluate_block(b * BLOCK, min(n, (b + 1) * BLOCK), geo, states, r1, theta2_given, use_given,
                                   links, position, velocity, acceleration, loop, flags)
    return flagged


#: Below this many pick-states a call runs on one thread whatever ``threads`` says.
PARALLEL_MIN = 20_000
#: One parallel launch at a time: numba's threading layers differ in whether concurrent launches from
#: several Python threads are safe (the default "workqueue" layer is not), so a thread that finds the
#: pool busy runs its batch serially instead of waiting or crashing.
_PARALLEL = threading.Lock()


def available_threads() -> int:
    """The most threads the kernel can use here (numba's pool, itself bounded by the cores)."""
    return min(numba.config.NUMBA_NUM_THREADS, os.cpu_count() or 1)


def run(geo, states, r1, theta2_given, threads: int, links, position, velocity, acceleration, loop, flags) -> int:
    """Evaluate into the given output arrays (see the module docstring for shapes); returns the number flagged."""
    use_given = theta2_given is not None
    given = theta2_given if use_given else states[0]
    args = (geo, states, r1.reshape(-1), given, use_given, links, position.reshape(-1), velocity.reshape(-1),
            acceleration.reshape(-1), loop, flags)
    if threads > 1 and states.shape[1] * max(r1.shape[0], 1) >= PARALLEL_MIN and _PARALLEL.acquire(blocking=False):
        try:
            numba.set_num_threads(min(threads, available_threads()))
            return forward_parallel(*args)
        finally:
            _PARALLEL.release()
    return forward_serial(*args)
