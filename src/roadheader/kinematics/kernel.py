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
``fastmath={"contract"}`` lets LLVM fuse multiply-adds (as gcc -O3 does in C);
no other fast-math flag is set, so NaN and infinities keep their meaning.

Layout: ``geo`` from :func:`pack`; ``states`` ``(12, n_states)`` in
:data:`~roadheader.kinematics.forward.STATE_ORDER`; ``r1`` ``(n_picks, 3)``;
outputs ``links`` ``(n_states, 6, 24)`` (per body: origin 3, rotation 9 row-major,
omega 3, alpha 3, velocity 3, acceleration 3), ``position``, ``velocity``,
``acceleration`` ``(n_states, n_picks, 3)``, ``loop`` ``(9, n_states)`` =
theta2, omega2, alpha2, theta4, omega4, alpha4, b1, dtheta2/dl_Y, dtheta4/dl_Y,
and ``flags`` ``(n_states,)`` int8, a bit set: :data:`UNREACHABLE`, :data:`SINGULAR`,
:data:`INVALID` (a state value non-finite, beyond :mod:`~roadheader.model.bounds`,
or outside ``[limits]``; such states are still evaluated, their NaN propagating).
"""

from __future__ import annotations

import math
import os
import threading

import numba
import numpy as np

from ..model import bounds
from ..model.geometry import Geometry
from .loop import SINGULAR_TOLERANCE

OK, UNREACHABLE, SINGULAR, INVALID = 0, 1, 2, 4
#: Per-body fields of the packed link array, and their slices.
LINK_SIZE = 24
ORIGIN, ROTATION, OMEGA, ALPHA, VELOCITY, ACCELERATION = (slice(0, 3), slice(3, 12), slice(12, 15), slice(15, 18),
                                                          slice(18, 21), slice(21, 24))
LOOP_ROWS = 9
#: Bound per state row (STATE_ORDER: angle, rate, acceleration of slew, lift, sleeve, head).
STATE_BOUNDS = np.array([bounds.MAX_ANGLE, bounds.MAX_ANGULAR_RATE, bounds.MAX_ANGULAR_ACCEL,
                         bounds.MAX_LENGTH, bounds.MAX_LINEAR_RATE, bounds.MAX_LINEAR_ACCEL,
                         bounds.MAX_LENGTH, bounds.MAX_LINEAR_RATE, bounds.MAX_LINEAR_ACCEL,
                         bounds.MAX_ANGLE, bounds.MAX_ANGULAR_RATE, bounds.MAX_ANGULAR_ACCEL])
GEO_SIZE = 39


def pack(geom: Geometry, limits: np.ndarray) -> np.ndarray:
    """The kernel's geometry vector (float64, :data:`GEO_SIZE`): l_Z, l_J, r2, r3, r4, d, K0, A, cos phi,
    sin phi, branch, lo, hi, the 12 state bounds, and ``limits`` ``(3, 2)`` (l_Y, l_S, theta1; +-inf where
    none)."""
    c = geom.loop
    return np.array([geom.l_Z, geom.l_J, *geom.r2, *geom.r3, *geom.r4, *c.d, c.K0, c.A, math.cos(c.phi),
                     math.sin(c.phi), c.branch, *c.interval, *STATE_BOUNDS, *np.asarray(limits).ravel()])


def _jit(**options):
    """numba.njit with the machine code cached on disk when some cache directory is writable.

    numba raises at decoration time when it finds no writable place for its cache (a read-only install and
    no writable home, as in some containers); then the kernels compile at each start instead.
    """
    def wrap(f):
        try:
            return numba.njit(cache=True, **options)(f)
        except RuntimeError as exc:
            if "cannot cache" not in str(exc):
                raise
            return numba.njit(cache=False, **options)(f)
    return wrap


_inline = numba.njit(inline="always", fastmath={"contract"}, error_model="numpy")
_kernel_options = dict(nogil=True, fastmath={"contract"}, error_model="numpy")


@_inline
def _half_open(angle):
    """atan2's [-pi, pi] made (-pi, pi], as wrap_angle reports angles."""
    return angle + 2 * math.pi if angle <= -math.pi else angle


@_inline
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@_inline
def _rot(R, x0, x1, x2):
    """R (9-tuple, row-major) times x."""
    return (R[0] * x0 + R[1] * x1 + R[2] * x2, R[3] * x0 + R[4] * x1 + R[5] * x2,
            R[6] * x0 + R[7] * x1 + R[8] * x2)


@_inline
def _rot_z(R, c, s):
    """R Rz(angle) for R a 9-tuple, cos and sin of the angle."""
    return (R[0] * c + R[1] * s, R[1] * c - R[0] * s, R[2],
            R[3] * c + R[4] * s, R[4] * c - R[3] * s, R[5],
            R[6] * c + R[7] * s, R[7] * c - R[6] * s, R[8])


@_inline
def _store(L, i, b, o, R, w, al, v, a):
    for k in range(3):
        L[i, b, k] = o[k]
        L[i, b, 12 + k] = w[k]
        L[i, b, 15 + k] = al[k]
        L[i, b, 18 + k] = v[k]
        L[i, b, 21 + k] = a[k]
    for k in range(9):
        L[i, b, 3 + k] = R[k]


@_inline
def _carry(o, w, al, v, a, r0, r1, r2):
    """A child's origin velocity and acceleration at rho = (r0, r1, r2) from the parent's origin
    (the parent's o, omega, alpha, v, a)."""
    c0, c1, c2 = _cross(w[0], w[1], w[2], r0, r1, r2)
    d0, d1, d2 = _cross(w[0], w[1], w[2], c0, c1, c2)
    e0, e1, e2 = _cross(al[0], al[1], al[2], r0, r1, r2)
    return ((o[0] + r0, o[1] + r1, o[2] + r2), (v[0] + c0, v[1] + c1, v[2] + c2),
            (a[0] + e0 + d0, a[1] + e1 + d1, a[2] + e2 + d2))


@_inline
def _spin(w, al, u0, u1, u2, rate, accel):
    """A revolute child's omega, alpha: the parent's plus rate u, accel u + omega_p x (rate u)."""
    c0, c1, c2 = _cross(w[0], w[1], w[2], rate * u0, rate * u1, rate * u2)
    return ((w[0] + rate * u0, w[1] + rate * u1, w[2] + rate * u2),
            (al[0] + accel * u0 + c0, al[1] + accel * u1 + c1, al[2] + accel * u2 + c2))


@_inline
def _slide(w, v, a, u0, u1, u2, rate, accel):
    """A prismatic child's extra velocity rate u and acceleration 2 omega_p x (rate u) + accel u."""
    c0, c1, c2 = _cross(w[0], w[1], w[2], rate * u0, rate * u1, rate * u2)
    return ((v[0] + rate * u0, v[1] + rate * u1, v[2] + rate * u2),
            (a[0] + 2 * c0 + accel * u0, a[1] + 2 * c1 + accel * u1, a[2] + 2 * c2 + accel * u2))


@_inline
def _state(i, geo, states, theta2_given, use_given, links, loop, flags):
    """The loop and the six links of state ``i`` into ``loop[:, i]``, ``links[i]``, ``flags[i]``."""
    l_Z, l_J = geo[0], geo[1]
    r3x, r3y = geo[5], geo[6]  # r3[2] and d[2] cancel: the cylinder moves in a plane normal to z
    dx, dy = geo[11], geo[12]
    A, cphi, sphi, branch, lo, hi = geo[15], geo[16], geo[17], geo[18], geo[19], geo[20]
    flag = OK
    for k in range(12):  # finite, within the physical bounds
        x = states[k, i]
        if not abs(x) <= geo[21 + k]:
            flag |= INVALID
    th1, w1, a1 = states[0, i], states[1, i], states[2, i]
    lY, lYd, lYdd = states[3, i], states[4, i], states[5, i]
    lS, lSd, lSdd = states[6, i], states[7, i], states[8, i]
    th3, w3, a3 = states[9, i], states[10, i], states[11, i]
    if not (geo[33] <= lY <= geo[34] and geo[35] <= lS <= geo[36] and geo[37] <= th1 <= geo[38]):
        flag |= INVALID
    # --- loop closure (loop.py): theta2, theta4 and their rates; x = K3 / A and sqrt(1 - x^2) as loop.closure
    below, above = (hi - lY) * (hi + lY) / A, (lY - lo) * (lY + lo) / A
    x = (above - below) / 2
    if lY <= 0.0 or lY < lo or lY > hi:  # NaN compares false: it propagates instead
        flag |= UNREACHABLE
        x = math.nan
    root = math.sqrt(below * above)  # = |b1| / (|d_xy| |r3_xy|), 0 at the singular ends
    if use_given:
        th2 = theta2_given[i]
        c2, s2 = math.cos(th2), math.sin(th2)
    else:  # cos and sin of phi + branch acos(x)
        c2 = cphi * x - branch * sphi * root
        s2 = sphi * x + branch * cphi * root
        th2 = _half_open(math.atan2(s2, c2))
    R2r3x, R2r3y = c2 * r3x - s2 * r3y, s2 * r3x + c2 * r3y
    g1x, g1y = -s2 * r3x - c2 * r3y, c2 * r3x - s2 * r3y       # R2 Sz r3
    b1 = dx * g1x + dy * g1y
    b2 = -(dx * R2r3x + dy * R2r3y)                            # d . R2 Sz^2 r3
    if root <= SINGULAR_TOLERANCE:
        flag |= SINGULAR
        b1 = math.nan
    cx, cy = dx + R2r3x, dy + R2r3y                            # the cylinder O4 -> O5, length l_Y
    th4 = _half_open(math.atan2(cy, cx))
    ln = math.sqrt(cx * cx + cy * cy)
    c4, s4 = cx / ln, cy / ln
    G1 = -s4 * g1x + c4 * g1y                                  # e2 . R4^T R2 Sz r3
    G2 = s4 * R2r3x - c4 * R2r3y                               # e2 . R4^T R2 Sz^2 r3
    w2 = lY * lYd / b1
    a2 = (lY * lYdd + lYd * lYd - b2 * w2 * w2) / b1
    w4 = w2 * G1 / lY
    a4 = (a2 * G1 + w2 * w2 * G2 - 2 * lYd * w4) / lY
    k2 = lY / b1
    loop[0, i], loop[1, i], loop[2, i] = th2, w2, a2
    loop[3, i], loop[4, i], loop[5, i], loop[6, i] = th4, w4, a4, b1
    loop[7, i], loop[8, i] = k2, k2 * G1 / lY
    flags[i] = flag
    # --- the chain (chain.py): turntable, boom, sleeve, head, barrel, rod
    c1, s1 = math.cos(th1), math.sin(th1)
    zero = (0.0, 0.0, 0.0)
    R1 = (c1, 0.0, s1, 0.0, 1.0, 0.0, -s1, 0.0, c1)
    w_t, al_t = (0.0, w1, 0.0), (0.0, a1, 0.0)
    _store(links, i, 0, zero, R1, w_t, al_t, zero, zero)
    zt0, zt1, zt2 = s1, 0.0, c1                                # the turntable's z axis
    o, v, a = _carry(zero, w_t, al_t, zero, zero, c1 * l_Z, 0.0, -s1 * l_Z)
    Rb = _rot_z(R1, c2, s2)
    w_b, al_b = _spin(w_t, al_t, zt0, zt1, zt2, w2, a2)
    _store(links, i, 1, o, Rb, w_b, al_b, v, a)
    L = l_J + lS
    o, v, a = _carry(o, w_b, al_b, v, a, L * Rb[0], L * Rb[3], L * Rb[6])
    v, a = _slide(w_b, v, a, Rb[0], Rb[3], Rb[6], lSd, lSdd)
    _store(links, i, 2, o, Rb, w_b, al_b, v, a)
    r0, r1_, r2_ = _rot(Rb, geo[2], geo[3], geo[4])
    o, v, a = _carry(o, w_b, al_b, v, a, r0, r1_, r2_)
    w_h, al_h = _spin(w_b, al_b, Rb[2], Rb[5], Rb[8], w3, a3)
    _store(links, i, 3, o, _rot_z(Rb, math.cos(th3), math.sin(th3)), w_h, al_h, v, a)
    r0, r1_, r2_ = _rot(R1, geo[8], geo[9], geo[10])
    o, v, a = _carry(zero, w_t, al_t, zero, zero, r0, r1_, r2_)
    Rc = _rot_z(R1, c4, s4)
    w_c, al_c = _spin(w_t, al_t, zt0, zt1, zt2, w4, a4)
    _store(links, i, 4, o, Rc, w_c, al_c, v, a)
    o, v, a = _carry(o, w_c, al_c, v, a, lY * Rc[0], lY * Rc[3], lY * Rc[6])
    v, a = _slide(w_c, v, a, Rc[0], Rc[3], Rc[6], lYd, lYdd)
    _store(links, i, 5, o, Rc, w_c, al_c, v, a)
    return flag


@_inline
def _picks(i, links, r1, position, velocity, acceleration):
    """Every pick of state ``i``, carried by the head link (a point fixed in the head)."""
    H = links[i, 3]
    o0, o1, o2 = H[0], H[1], H[2]
    R = (H[3], H[4], H[5], H[6], H[7], H[8], H[9], H[10], H[11])
    w0, w1, w2, al0, al1, al2 = H[12], H[13], H[14], H[15], H[16], H[17]
    v0, v1, v2, a0, a1, a2 = H[18], H[19], H[20], H[21], H[22], H[23]
    for j in range(r1.shape[0]):
        x0, x1, x2 = _rot(R, r1[j, 0], r1[j, 1], r1[j, 2])
        c0, c1, c2 = _cross(w0, w1, w2, x0, x1, x2)
        d0, d1, d2 = _cross(w0, w1, w2, c0, c1, c2)
        e0, e1, e2 = _cross(al0, al1, al2, x0, x1, x2)
        position[i, j, 0], position[i, j, 1], position[i, j, 2] = o0 + x0, o1 + x1, o2 + x2
        velocity[i, j, 0], velocity[i, j, 1], velocity[i, j, 2] = v0 + c0, v1 + c1, v2 + c2
        acceleration[i, j, 0] = a0 + e0 + d0
        acceleration[i, j, 1] = a1 + e1 + d1
        acceleration[i, j, 2] = a2 + e2 + d2


@numba.njit(fastmath={"contract"}, error_model="numpy")
def _evaluate(i, geo, states, r1, theta2_given, use_given, links, position, velocity, acceleration, loop, flags):
    """State ``i`` whole: 1 if it was flagged.  A function of its own (LLVM inlines it), so that the
    parallel driver's loop body is one call: numba's parfor analysis does not follow the tuple arithmetic."""
    flagged = _state(i, geo, states, theta2_given, use_given, links, loop, flags) != OK
    _picks(i, links, r1, position, velocity, acceleration)
    return 1 if flagged else 0


# Two drivers of the one body: serial for small batches (no thread start-up), parallel for big ones.
# They must be distinct functions: numba's on-disk cache is keyed by the function, and one
# function compiled both ways would load the serial code for the parallel driver.
@_jit(**_kernel_options)
def forward_serial(geo, states, r1, theta2_given, use_given, links, position, velocity, acceleration, loop, flags):
    flagged = 0
    for i in range(states.shape[1]):
        flagged += _evaluate(i, geo, states, r1, theta2_given, use_given, links, position, velocity, acceleration,
                             loop, flags)
    return flagged


@_jit(parallel=True, **_kernel_options)
def forward_parallel(geo, states, r1, theta2_given, use_given, links, position, velocity, acceleration, loop, flags):
    flagged = 0
    for i in numba.prange(states.shape[1]):
        flagged += _evaluate(i, geo, states, r1, theta2_given, use_given, links, position, velocity, acceleration,
                             loop, flags)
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
    args = (geo, states, r1, given, use_given, links, position, velocity, acceleration, loop, flags)
    if threads > 1 and states.shape[1] * max(r1.shape[0], 1) >= PARALLEL_MIN and _PARALLEL.acquire(blocking=False):
        try:
            numba.set_num_threads(min(threads, available_threads()))
            return forward_parallel(*args)
        finally:
            _PARALLEL.release()
    return forward_serial(*args)
