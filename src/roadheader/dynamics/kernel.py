"""The compiled inverse dynamics: the actuators' generalized forces at every state, from the motion of the six
bodies, their mass properties, gravity and the rock's forces on the picks.

Method (Kane's equations / virtual power; MODEL.md "Bodies and forces").  Every body b needs the net external
force and moment (about its centre of mass c_b)

    F_b = m_b (a_c - g),           M_b = I_b alpha_b + omega_b x (I_b omega_b)

(I_b in inertial axes), split into a *gravity* part (``-m_b g``, no moment) and an *inertia* part (the rest).
The generalized force of actuator k is ``Q_k = sum_b F_b . dv_c/dq_dot_k + M_b . d omega_b/dq_dot_k``, and for
the joints of this chain the partial velocities make that a sum of moments about the joint points, all axes
being the turntable's z (z1) except the slew's (y)::

    Q_theta1 = y  . sum_{all b} [(c_b - O1) x F_b + M_b]
    Q_lY     = dtheta2/dl_Y z1 . sum_{boom, sleeve, head} [(c_b - O2) x F_b + M_b]
             + dtheta4/dl_Y z1 . sum_{barrel, rod} [(c_b - O4) x F_b + M_b]  +  x_cyl . F_rod
    Q_lS     = x_boom . (F_sleeve + F_head)
    Q_theta3 = z1 . [(c_head - O3) x F_head + M_head]

The loop enters only through dtheta2/dl_Y and dtheta4/dl_Y: the boom and both cylinder parts move with l_Y.
The rock's forces on the picks, reduced to a force ``Fr`` and a moment ``M3`` about O3 (:func:`pick_wrench`),
are forces the actuators must overcome: their *cutting* part is ``Q_k = -sum_j F_j . dv_j/dq_dot_k``::

    Q_theta1 = -y . ((O3 - O1) x Fr + M3)          Q_lS     = -x_boom . Fr
    Q_lY     = -dtheta2/dl_Y z1 . ((O3 - O2) x Fr + M3)      Q_theta3 = -z1 . M3

Units inside: m, kg, s, N (the packed links are in mm and are scaled on the way in).  Outputs
``Q`` ``(n, 3, 4)``: parts (gravity, inertia, cutting) x actuators (theta1 N m, l_Y N, l_S N, theta3 N m).
"""

from __future__ import annotations

import numpy as np

from ..compiled import cross, inline, jit, rot, rot_t
from ..model.bodies import BODY_NAMES, Dynamics

#: Parts of every generalized force, in the order of the kernel's output.
PARTS = ("gravity", "inertia", "cutting")
#: The actuators' coordinates, in the order of the kernel's output.
ACTUATORS = ("theta1", "l_Y", "l_S", "theta3")
TURNTABLE, BOOM, SLEEVE, HEAD, BARREL, ROD = range(len(BODY_NAMES))
MM = 1e-3


def pack_bodies(dynamics: Dynamics) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass ``(6,)`` kg, centre of mass ``(6, 3)`` m (body frame) and inertia about it ``(6, 3, 3)`` kg m^2 (body
    axes), bodies in :data:`BODY_NAMES` order; a massless body is all zeros."""
    mass, com, inertia = np.zeros(6), np.zeros((6, 3)), np.zeros((6, 3, 3))
    for b, body in enumerate(dynamics.bodies):
        if body is not None:
            mass[b], com[b], inertia[b] = body.mass, body.com * MM, body.tensor
    return mass, com, inertia


@inline
def _mv(I, b, x0, x1, x2):
    """I[b] (3, 3) times x."""
    return (I[b, 0, 0] * x0 + I[b, 0, 1] * x1 + I[b, 0, 2] * x2, I[b, 1, 0] * x0 + I[b, 1, 1] * x1 + I[b, 1, 2] * x2,
            I[b, 2, 0] * x0 + I[b, 2, 1] * x1 + I[b, 2, 2] * x2)


@inline
def _moment(c, P, F, M):
    """(c - P) x F + M."""
    k0, k1, k2 = cross(c[0] - P[0], c[1] - P[1], c[2] - P[2], F[0], F[1], F[2])
    return k0 + M[0], k1 + M[1], k2 + M[2]


@inline
def _add(a, b):
    return a[0] + b[0], a[1] + b[1], a[2] + b[2]


@inline
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@jit(nogil=True)
def generalized_forces(links, dtheta2, dtheta4, mass, com, inertia, gravity, wrench, has_wrench, Q):
    """The generalized forces of every state (module docstring) into ``Q`` ``(n, 3, 4)``.

    ``links`` ``(n, 6, 24)`` packed link motion (mm, rad, s; :mod:`~roadheader.kinematics.kernel`);
    ``dtheta2``, ``dtheta4`` ``(n,)`` rad/mm, the loop's velocity ratios; ``mass``, ``com``, ``inertia`` from
    :func:`pack_bodies`; ``gravity`` ``(3,)`` m/s^2; ``wrench`` ``(n, 6)``: ``Fr`` N and ``M3`` N m about O3
    (inertial), read only when ``has_wrench``.
    """
    n = links.shape[0]
    zero = (0.0, 0.0, 0.0)
    for i in range(n):
        O1 = (links[i, 0, 0] * MM, links[i, 0, 1] * MM, links[i, 0, 2] * MM)
        O2 = (links[i, 1, 0] * MM, links[i, 1, 1] * MM, links[i, 1, 2] * MM)
        O3 = (links[i, 3, 0] * MM, links[i, 3, 1] * MM, links[i, 3, 2] * MM)
        O4 = (links[i, 4, 0] * MM, links[i, 4, 1] * MM, links[i, 4, 2] * MM)
        z1 = (links[i, 0, 5], links[i, 0, 8], links[i, 0, 11])     # the turntable's z: every pivot axis
        x_boom = (links[i, 1, 3], links[i, 1, 6], links[i, 1, 9])
        x_cyl = (links[i, 4, 3], links[i, 4, 6], links[i, 4, 9])
        # Per part (gravity, inertia): moments about O1 (all), O2 (boom side), O4 (cylinder side), O3 (head),
        # and the sliding bodies' forces.
        for part in range(2):
            S1 = S2 = S3 = S4 = Fs = Fr = zero
            for b in range(6):
                m = mass[b]
                R = (links[i, b, 3], links[i, b, 4], links[i, b, 5], links[i, b, 6], links[i, b, 7], links[i, b, 8],
                     links[i, b, 9], links[i, b, 10], links[i, b, 11])
                o = (links[i, b, 0] * MM, links[i, b, 1] * MM, links[i, b, 2] * MM)
                rc = rot(R, com[b, 0], com[b, 1], com[b, 2])
                c = (o[0] + rc[0], o[1] + rc[1], o[2] + rc[2])
                if part == 0:
                    F = (-m * gravity[0], -m * gravity[1], -m * gravity[2])
                    M = zero
                else:
                    w = (links[i, b, 12], links[i, b, 13], links[i, b, 14])
                    al = (links[i, b, 15], links[i, b, 16], links[i, b, 17])
                    a = (links[i, b, 21] * MM, links[i, b, 22] * MM, links[i, b, 23] * MM)
                    e0, e1, e2 = cross(al[0], al[1], al[2], rc[0], rc[1], rc[2])
                    k0, k1, k2 = cross(w[0], w[1], w[2], rc[0], rc[1], rc[2])
                    d0, d1, d2 = cross(w[0], w[1], w[2], k0, k1, k2)
                    F = (m * (a[0] + e0 + d0), m * (a[1] + e1 + d1), m * (a[2] + e2 + d2))
                    # In body axes: I alpha + omega x (I omega), then back to inertial axes.
                    wb = rot_t(R, w[0], w[1], w[2])
                    ab = rot_t(R, al[0], al[1], al[2])
                    Iw = _mv(inertia, b, wb[0], wb[1], wb[2])
                    Ia = _mv(inertia, b, ab[0], ab[1], ab[2])
                    g0, g1, g2 = cross(wb[0], wb[1], wb[2], Iw[0], Iw[1], Iw[2])
                    M = rot(R, Ia[0] + g0, Ia[1] + g1, Ia[2] + g2)
                S1 = _add(S1, _moment(c, O1, F, M))
                if b == BOOM or b == SLEEVE or b == HEAD:
                    S2 = _add(S2, _moment(c, O2, F, M))
                if b == SLEEVE or b == HEAD:
                    Fs = _add(Fs, F)
                if b == HEAD:
                    S3 = _moment(c, O3, F, M)
                if b == BARREL or b == ROD:
                    S4 = _add(S4, _moment(c, O4, F, M))
                if b == ROD:
                    Fr = F
            Q[i, part, 0] = S1[1]
            # (dtheta/dl_Y are per mm: per m they are 1000 times as large)
            Q[i, part, 1] = (dtheta2[i] * _dot(z1, S2) + dtheta4[i] * _dot(z1, S4)) / MM + _dot(x_cyl, Fr)
            Q[i, part, 2] = _dot(x_boom, Fs)
            Q[i, part, 3] = _dot(z1, S3)
        if has_wrench:
            Fr = (wrench[i, 0], wrench[i, 1], wrench[i, 2])
            M3 = (wrench[i, 3], wrench[i, 4], wrench[i, 5])
            Q[i, 2, 0] = -_moment(O3, O1, Fr, M3)[1]
            Q[i, 2, 1] = -dtheta2[i] * _dot(z1, _moment(O3, O2, Fr, M3)) / MM
            Q[i, 2, 2] = -_dot(x_boom, Fr)
            Q[i, 2, 3] = -_dot(z1, M3)
        else:
            Q[i, 2, 0] = Q[i, 2, 1] = Q[i, 2, 2] = Q[i, 2, 3] = 0.0


@jit(nogil=True)
def pick_wrench(head, r1, F, out):
    """The rock's forces on the picks as one wrench at O3, per state, into ``out`` ``(n, 6)``: ``Fr = sum F_j``
    (N) and ``M3 = sum (R r1_j) x F_j`` (N m), inertial.

    ``head`` ``(n, 24)`` the head link (packed, mm); ``r1`` ``(p, 3)`` mm, head frame; ``F`` ``(n, p, 3)`` N,
    inertial.  ``M3`` comes from ``W = sum_j r1_j F_j^T`` (9 multiply-adds per pick) and ``A = R W``:
    ``M3 = (A_12 - A_21, A_20 - A_02, A_01 - A_10)``.
    """
    n, p = F.shape[0], F.shape[1]
    for i in range(n):
        w00 = w01 = w02 = w10 = w11 = w12 = w20 = w21 = w22 = 0.0
        f0 = f1 = f2 = 0.0
        for j in range(p):
            a0, a1, a2 = F[i, j, 0], F[i, j, 1], F[i, j, 2]
            x0, x1, x2 = r1[j, 0], r1[j, 1], r1[j, 2]
            w00 += x0 * a0
            w01 += x0 * a1
            w02 += x0 * a2
            w10 += x1 * a0
            w11 += x1 * a1
            w12 += x1 * a2
            w20 += x2 * a0
            w21 += x2 * a1
            w22 += x2 * a2
            f0 += a0
            f1 += a1
            f2 += a2
        # A = R W (row d of R times column e of W); R is row-major in head[i, 3:12]
        A01 = head[i, 3] * w01 + head[i, 4] * w11 + head[i, 5] * w21
        A02 = head[i, 3] * w02 + head[i, 4] * w12 + head[i, 5] * w22
        A10 = head[i, 6] * w00 + head[i, 7] * w10 + head[i, 8] * w20
        A12 = head[i, 6] * w02 + head[i, 7] * w12 + head[i, 8] * w22
        A20 = head[i, 9] * w00 + head[i, 10] * w10 + head[i, 11] * w20
        A21 = head[i, 9] * w01 + head[i, 10] * w11 + head[i, 11] * w21
        out[i, 0], out[i, 1], out[i, 2] = f0, f1, f2
        out[i, 3], out[i, 4], out[i, 5] = (A12 - A21) * MM, (A20 - A02) * MM, (A01 - A10) * MM
