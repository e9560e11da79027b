"""The compiled kernel: the whole forward kinematics of states x picks in one numba-compiled pass.

Why numba: the kernel is a few dozen lines of scalar arithmetic per (state, pick)
that must run at compiled speed over 10^8 pick-states, on 1 or 2 threads, and
build on a fresh machine from PyPI alone.  numba compiles the Python below with
LLVM (wheels on PyPI, no compiler needed at install time), threads it with
``prange``, and caches the machine code beside the package, so there is no
second language, build backend or extension to maintain.  The NumPy modules
(:mod:`~roadheader.loop`, :mod:`~roadheader.picks`) stay the readable
reference; the tests check this kernel against them to 1e-12 relative.

The kernel is written from the chain rule on the pose, not from the paper's
m/n terms, so that the comparison checks two independent derivations.  With
``p3 = R3 r1``, ``q = (l_J + l_S) e1 + r2 + p3`` (boom frame) and
``u = l_Z e1 + R2 q`` (turntable frame)::

    q'  = l_S_dot e1 + omega3 Sz p3
    q'' = l_S_ddot e1 + alpha3 Sz p3 + omega3^2 Sz^2 p3
    u'  = R2 (omega2 Sz q + q')
    u'' = R2 (alpha2 Sz q + omega2^2 Sz^2 q + 2 omega2 Sz q' + q'')
    r = R1 u,  v = R1 (omega1 Sy u + u'),  a = R1 (alpha1 Sy u + omega1^2 Sy^2 u + 2 omega1 Sy u' + u'')

(R3 commutes with Sz, so d/dt R3 r1 = omega3 Sz R3 r1.)  The loop is the closed
form of :mod:`~roadheader.loop`, or theta2 supplied by the caller (Newton).

Layout: ``states`` is ``(12, n_states)`` in :data:`~roadheader.kinematics.STATE_ORDER`;
``r1`` ``(n_picks, 3)``; outputs ``position``, ``velocity``, ``acceleration``
``(n_states, n_picks, 3)``, ``loop`` ``(7, n_states)`` = theta2, omega2,
alpha2, theta4, omega4, alpha4, b1, and ``flags`` ``(n_states,)`` int8 =
0 ok, 1 unreachable l_Y, 2 singular pose.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numba
import numpy as np

from .loop import SINGULAR_TOLERANCE

if TYPE_CHECKING:
    from .machine import Geometry

OK, UNREACHABLE, SINGULAR = 0, 1, 2


def pack_geometry(geom: Geometry) -> np.ndarray:
    """The kernel's geometry vector (float64, length 18): l_Z, l_J, r2, r3, d, K0, A, phi, branch, scale, lo, hi."""
    c = geom.loop
    return np.array([geom.l_Z, geom.l_J, *geom.r2, *geom.r3, *c.d, c.K0, c.A, c.phi, c.branch, c.d_xy * c.r3_xy,
                     *c.interval])


@numba.njit(inline="always")
def _state(i, geo, states, r1, theta2_given, use_given, position, velocity, acceleration, loop, flags):
    """State ``i``: its loop, then every pick of it; returns 1 if the state was flagged, else 0."""
    l_Z, l_J = geo[0], geo[1]
    r2x, r2y, r2z = geo[2], geo[3], geo[4]
    r3x, r3y = geo[5], geo[6]  # r3[2] and d[2] cancel: the cylinder moves in a plane normal to z
    dx, dy = geo[8], geo[9]
    K0, A, phi, branch, scale, lo, hi = geo[11], geo[12], geo[13], geo[14], geo[15], geo[16], geo[17]
    n_picks = r1.shape[0]
    nan = math.nan
    th1, w1, a1 = states[0, i], states[1, i], states[2, i]
    lY, lYd, lYdd = states[3, i], states[4, i], states[5, i]
    lS, lSd, lSdd = states[6, i], states[7, i], states[8, i]
    th3, w3, a3 = states[9, i], states[10, i], states[11, i]
    flag = OK
    # --- loop closure (loop.py): theta2, theta4 and their rates
    if use_given:
        th2 = theta2_given[i]
    elif lY < lo or lY > hi:  # NaN compares false: it propagates instead
        flag = UNREACHABLE
        th2 = nan
    else:
        x = min(max((lY * lY - K0) / A, -1.0), 1.0)
        th2 = phi + branch * math.acos(x)
        th2 = math.pi - (math.pi - th2) % (2 * math.pi)
    c2, s2 = math.cos(th2), math.sin(th2)
    R2r3x, R2r3y = c2 * r3x - s2 * r3y, s2 * r3x + c2 * r3y
    g1x, g1y = -s2 * r3x - c2 * r3y, c2 * r3x - s2 * r3y       # R2 Sz r3
    b1 = dx * g1x + dy * g1y
    b2 = -(dx * R2r3x + dy * R2r3y)                            # d . R2 Sz^2 r3
    if abs(b1) <= SINGULAR_TOLERANCE * scale:
        flag = SINGULAR
        b1 = nan
    th4 = math.atan2(dy + R2r3y, dx + R2r3x)
    c4, s4 = math.cos(th4), math.sin(th4)
    G1 = -s4 * g1x + c4 * g1y                                  # e2 . R4^T R2 Sz r3
    G2 = s4 * R2r3x - c4 * R2r3y                               # e2 . R4^T R2 Sz^2 r3
    w2 = lY * lYd / b1
    a2 = (lY * lYdd + lYd * lYd - b2 * w2 * w2) / b1
    w4 = w2 * G1 / lY
    a4 = (a2 * G1 + w2 * w2 * G2 - 2 * lYd * w4) / lY
    loop[0, i], loop[1, i], loop[2, i] = th2, w2, a2
    loop[3, i], loop[4, i], loop[5, i], loop[6, i] = th4, w4, a4, b1
    flags[i] = flag
    # --- picks
    c1, s1 = math.cos(th1), math.sin(th1)
    c3, s3 = math.cos(th3), math.sin(th3)
    lx = l_J + lS + r2x
    for j in range(n_picks):
        px = c3 * r1[j, 0] - s3 * r1[j, 1]
        py = s3 * r1[j, 0] + c3 * r1[j, 1]
        pz = r1[j, 2]
        qx, qy, qz = lx + px, r2y + py, r2z + pz
        qdx, qdy = lSd - w3 * py, w3 * px                      # q' (z part 0)
        qddx = lSdd - a3 * py - w3 * w3 * px
        qddy = a3 * px - w3 * w3 * py
        # boom frame -> turntable frame
        ux = l_Z + c2 * qx - s2 * qy
        uy = s2 * qx + c2 * qy
        uz = qz
        tx, ty = -w2 * qy + qdx, w2 * qx + qdy                 # omega2 Sz q + q'
        udx, udy = c2 * tx - s2 * ty, s2 * tx + c2 * ty
        ex = -a2 * qy - w2 * w2 * qx - 2 * w2 * qdy + qddx
        ey = a2 * qx - w2 * w2 * qy + 2 * w2 * qdx + qddy
        uddx, uddy = c2 * ex - s2 * ey, s2 * ex + c2 * ey
        # turntable frame -> inertial frame; Sy w = [w_z, 0, -w_x], Sy^2 w = [-w_x, 0, -w_z]
        vx, vy, vz = w1 * uz + udx, udy, -w1 * ux
        ax = a1 * uz - w1 * w1 * ux + uddx
        ay = uddy
        az = -a1 * ux - w1 * w1 * uz - 2 * w1 * udx
        position[i, j, 0] = c1 * ux + s1 * uz
        position[i, j, 1] = uy
        position[i, j, 2] = -s1 * ux + c1 * uz
        velocity[i, j, 0] = c1 * vx + s1 * vz
        velocity[i, j, 1] = vy
        velocity[i, j, 2] = -s1 * vx + c1 * vz
        acceleration[i, j, 0] = c1 * ax + s1 * az
        acceleration[i, j, 1] = ay
        acceleration[i, j, 2] = -s1 * ax + c1 * az
    return 1 if flag != OK else 0


# Two drivers of the one body: serial for small batches (no thread start-up), parallel for big ones.
# They must be distinct functions: numba's on-disk cache is keyed by the function, and one
# function compiled both ways would load the serial code for the parallel driver.
@numba.njit(cache=True, nogil=True)
def forward_serial(geo, states, r1, theta2_given, use_given, position, velocity, acceleration, loop, flags):
    flagged = 0
    for i in range(states.shape[1]):
        flagged += _state(i, geo, states, r1, theta2_given, use_given, position, velocity, acceleration, loop, flags)
    return flagged


@numba.njit(cache=True, nogil=True, parallel=True)
def forward_parallel(geo, states, r1, theta2_given, use_given, position, velocity, acceleration, loop, flags):
    flagged = 0
    for i in numba.prange(states.shape[1]):
        flagged += _state(i, geo, states, r1, theta2_given, use_given, position, velocity, acceleration, loop, flags)
    return flagged

#: Below this many pick-states a call runs on one thread whatever ``threads`` says.
PARALLEL_MIN = 20_000


def run(geo, states, r1, theta2_given, threads: int, position, velocity, acceleration, loop, flags) -> int:
    """Evaluate into the given output arrays (see the module docstring for shapes); returns the number flagged."""
    use_given = theta2_given is not None
    given = theta2_given if use_given else states[0]
    if threads > 1 and states.shape[1] * r1.shape[0] >= PARALLEL_MIN:
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        return forward_parallel(geo, states, r1, given, use_given, position, velocity, acceleration, loop, flags)
    return forward_serial(geo, states, r1, given, use_given, position, velocity, acceleration, loop, flags)
