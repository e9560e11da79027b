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

import numba
import numpy as np

from ..compiled import cross, inline, jit, rot, rot_t
from ..kinematics.layout import (
    ACCELERATION, ALPHA, BARREL, BOOM, FORCE, HEAD, MOMENT, N_BODIES, OMEGA, ORIGIN, ROD, ROTATION, SLEEVE,
    TURNTABLE,
)
from ..model.bodies import Dynamics
from ..model.units import MM

#: Parts of every generalized force, in the order of the kernel's output.
PARTS = ("gravity", "inertia", "cutting")
#: The actuators' coordinates, in the order of the kernel's output.
ACTUATORS = ("theta1", "l_Y", "l_S", "theta3")
#: Their indices in ``Q`` ``(n, len(PARTS), len(ACTUATORS))``.
GRAVITY, INERTIA, CUTTING = range(len(PARTS))
Q_THETA1, Q_L_Y, Q_L_S, Q_THETA3 = range(len(ACTUATORS))


def pack_bodies(dynamics: Dynamics) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass ``(6,)`` kg, centre of mass ``(6, 3)`` m (body frame) and inertia about it ``(6, 3, 3)`` kg m^2 (body
    axes), bodies in :data:`~roadheader.kinematics.layout.BODIES` order; a massless body is all zeros."""
    mass, com, inertia = np.zeros(N_BODIES), np.zeros((N_BODIES, 3)), np.zeros((N_BODIES, 3, 3))
    for b, body in enumerate(dynamics.bodies):
        if body is not None:
            mass[b], com[b], inertia[b] = body.mass, body.com * MM, body.tensor
    return mass, com, inertia


@inline
def _mv(I, x0, x1, x2):
    """I (9-tuple, row-major) times x."""
    return (I[0] * x0 + I[1] * x1 + I[2] * x2, I[3] * x0 + I[4] * x1 + I[5] * x2, I[6] * x0 + I[7] * x1 + I[8] * x2)


@inline
def _add(a, b):
    return a[0] + b[0], a[1] + b[1], a[2] + b[2]


@inline
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@inline
def _about(N, P, F):
    """A moment N about the origin, moved to P: N - P x F."""
    k0, k1, k2 = cross(P[0], P[1], P[2], F[0], F[1], F[2])
    return N[0] - k0, N[1] - k1, N[2] - k2


@inline
def _vector(links, i, b, field, scale):
    """Body b's 3-vector ``field`` (a :data:`~roadheader.kinematics.layout.LINK` offset) at state i, times
    ``scale``."""
    return links[i, b, field] * scale, links[i, b, field + 1] * scale, links[i, b, field + 2] * scale


@inline
def _rotation(links, i, b):
    """Body b's rotation at state i, a row-major 9-tuple."""
    return (links[i, b, ROTATION], links[i, b, ROTATION + 1], links[i, b, ROTATION + 2], links[i, b, ROTATION + 3],
            links[i, b, ROTATION + 4], links[i, b, ROTATION + 5], links[i, b, ROTATION + 6],
            links[i, b, ROTATION + 7], links[i, b, ROTATION + 8])


@inline
def _axis(links, i, b, k):
    """Body b's axis k (column k of its rotation) at state i, inertial."""
    return links[i, b, ROTATION + k], links[i, b, ROTATION + 3 + k], links[i, b, ROTATION + 6 + k]


@inline
def _inertia_moment(R, w, al, I):
    """I alpha + omega x (I omega), inertial axes: computed in body axes (``I`` a 9-tuple, kg m^2 about the
    centre of mass) and turned back by ``R``."""
    wb = rot_t(R, w[0], w[1], w[2])
    ab = rot_t(R, al[0], al[1], al[2])
    Iw = _mv(I, wb[0], wb[1], wb[2])
    Ia = _mv(I, ab[0], ab[1], ab[2])
    h0, h1, h2 = cross(wb[0], wb[1], wb[2], Iw[0], Iw[1], Iw[2])
    return rot(R, Ia[0] + h0, Ia[1] + h1, Ia[2] + h2)


@inline
def _forces(o, R, w, al, a, m, com, g):
    """One body's needed forces and their moments about the inertial origin, for gravity (``Fg``, ``Ng``) and
    for inertia (``Fi``, ``Ni``, without the rotational term, which :func:`_inertia_moment` adds per group of
    bodies that turn together).  ``o`` m, ``R``, ``w``, ``al``, ``a`` m/s^2: the body's motion; ``m`` kg,
    ``com`` m (body frame); ``g`` m/s^2."""
    rc = rot(R, com[0], com[1], com[2])
    c = (o[0] + rc[0], o[1] + rc[1], o[2] + rc[2])
    e0, e1, e2 = cross(al[0], al[1], al[2], rc[0], rc[1], rc[2])
    k0, k1, k2 = cross(w[0], w[1], w[2], rc[0], rc[1], rc[2])
    d0, d1, d2 = cross(w[0], w[1], w[2], k0, k1, k2)
    Fg = (-m * g[0], -m * g[1], -m * g[2])
    Fi = (m * (a[0] + e0 + d0), m * (a[1] + e1 + d1), m * (a[2] + e2 + d2))
    return Fg, cross(c[0], c[1], c[2], Fg[0], Fg[1], Fg[2]), Fi, cross(c[0], c[1], c[2], Fi[0], Fi[1], Fi[2])


@jit(nogil=True)
def generalized_forces(links, dtheta2, dtheta4, mass, com, inertia, gravity, wrench, has_wrench, Q):
    """The generalized forces of every state (module docstring) into ``Q`` ``(n, 3, 4)``.

    ``links`` ``(n, 6, 24)`` packed link motion (mm, rad, s; :mod:`~roadheader.kinematics.kernel`);
    ``dtheta2``, ``dtheta4`` ``(n,)`` rad/mm, the loop's velocity ratios; ``mass``, ``com``, ``inertia`` from
    :func:`pack_bodies`; ``gravity`` ``(3,)`` m/s^2; ``wrench`` ``(n, 6)``: ``Fr`` N and ``M3`` N m about O3
    (inertial), read only when ``has_wrench``.

    Each body's wrench is summed about the inertial origin, per group of bodies a joint carries, and moved to
    the joint's point once per state (``N - P x F``; O1 is the origin itself).  Bodies that turn together
    (boom and sleeve; barrel and rod) have their inertia tensors added (same axes) and one rotational term.
    """
    n = links.shape[0]
    g = (gravity[0], gravity[1], gravity[2])
    m = (mass[0], mass[1], mass[2], mass[3], mass[4], mass[5])
    c = [(com[b, 0], com[b, 1], com[b, 2]) for b in range(N_BODIES)]
    C = (c[0], c[1], c[2], c[3], c[4], c[5])
    I = [(inertia[b, 0, 0], inertia[b, 0, 1], inertia[b, 0, 2], inertia[b, 1, 0], inertia[b, 1, 1], inertia[b, 1, 2],
          inertia[b, 2, 0], inertia[b, 2, 1], inertia[b, 2, 2]) for b in range(N_BODIES)]
    I_t, I_h = I[TURNTABLE], I[HEAD]
    I_bs = (I[BOOM][0] + I[SLEEVE][0], I[BOOM][1] + I[SLEEVE][1], I[BOOM][2] + I[SLEEVE][2],
            I[BOOM][3] + I[SLEEVE][3], I[BOOM][4] + I[SLEEVE][4], I[BOOM][5] + I[SLEEVE][5],
            I[BOOM][6] + I[SLEEVE][6], I[BOOM][7] + I[SLEEVE][7], I[BOOM][8] + I[SLEEVE][8])
    I_c = (I[BARREL][0] + I[ROD][0], I[BARREL][1] + I[ROD][1], I[BARREL][2] + I[ROD][2], I[BARREL][3] + I[ROD][3],
           I[BARREL][4] + I[ROD][4], I[BARREL][5] + I[ROD][5], I[BARREL][6] + I[ROD][6], I[BARREL][7] + I[ROD][7],
           I[BARREL][8] + I[ROD][8])
    zero = (0.0, 0.0, 0.0)
    for i in range(n):
        # per part: (force, moment about the origin) of the boom side (boom, sleeve, head), the sleeve's
        # (sleeve, head), the head, the cylinder (barrel, rod), the rod, and all
        gB = gS = gH = gC = gR = gA = (zero, zero)
        iB = iS = iH = iC = iR = iA = (zero, zero)
        for b in range(N_BODIES):
            u = np.uint64(b)
            o = _vector(links, i, u, ORIGIN, MM)
            R = _rotation(links, i, u)
            w, al = _vector(links, i, u, OMEGA, 1.0), _vector(links, i, u, ALPHA, 1.0)
            a = _vector(links, i, u, ACCELERATION, MM)
            Fg, Ng, Fi, Ni = _forces(o, R, w, al, a, m[b], C[b], g)
            if b == TURNTABLE or b == BOOM or b == HEAD or b == BARREL:  # the rotational term, once per group
                M = _inertia_moment(R, w, al, I_t if b == TURNTABLE else I_bs if b == BOOM else I_h if b == HEAD
                                    else I_c)
                Ni = _add(Ni, M)
            gA, iA = (_add(gA[0], Fg), _add(gA[1], Ng)), (_add(iA[0], Fi), _add(iA[1], Ni))
            if b == BOOM or b == SLEEVE or b == HEAD:
                gB, iB = (_add(gB[0], Fg), _add(gB[1], Ng)), (_add(iB[0], Fi), _add(iB[1], Ni))
            if b == SLEEVE or b == HEAD:
                gS, iS = (_add(gS[0], Fg), _add(gS[1], Ng)), (_add(iS[0], Fi), _add(iS[1], Ni))
            if b == HEAD:
                gH, iH = (Fg, Ng), (Fi, Ni)
            if b == BARREL or b == ROD:
                gC, iC = (_add(gC[0], Fg), _add(gC[1], Ng)), (_add(iC[0], Fi), _add(iC[1], Ni))
            if b == ROD:
                gR, iR = (Fg, Ng), (Fi, Ni)
        O2, O3, O4 = (_vector(links, i, BOOM, ORIGIN, MM), _vector(links, i, HEAD, ORIGIN, MM),
                      _vector(links, i, BARREL, ORIGIN, MM))
        z1 = _axis(links, i, TURNTABLE, 2)                          # the turntable's z: every pivot axis
        x_boom, x_cyl = _axis(links, i, BOOM, 0), _axis(links, i, BARREL, 0)
        # dtheta/dl_Y are per mm: per m they are 1000 times as large
        k2, k4 = dtheta2[i] / MM, dtheta4[i] / MM
        for part, (A, B, S, H, Cy, Rd) in numba.literal_unroll(((GRAVITY, (gA, gB, gS, gH, gC, gR)),
                                                                 (INERTIA, (iA, iB, iS, iH, iC, iR)))):
            Q[i, part, Q_THETA1] = A[1][1]                           # about O1, the origin: y
            Q[i, part, Q_L_Y] = (k2 * _dot(z1, _about(B[1], O2, B[0])) + k4 * _dot(z1, _about(Cy[1], O4, Cy[0]))
                             + _dot(x_cyl, Rd[0]))
            Q[i, part, Q_L_S] = _dot(x_boom, S[0])
            Q[i, part, Q_THETA3] = _dot(z1, _about(H[1], O3, H[0]))
        if has_wrench:
            Fr = (wrench[i, FORCE], wrench[i, FORCE + 1], wrench[i, FORCE + 2])
            M3 = (wrench[i, MOMENT], wrench[i, MOMENT + 1], wrench[i, MOMENT + 2])
            k0, k1, k2_ = cross(O3[0], O3[1], O3[2], Fr[0], Fr[1], Fr[2])
            N0 = (M3[0] + k0, M3[1] + k1, M3[2] + k2_)               # about the origin
            Q[i, CUTTING, Q_THETA1] = -N0[1]
            Q[i, CUTTING, Q_L_Y] = -k2 * _dot(z1, _about(N0, O2, Fr))
            Q[i, CUTTING, Q_L_S] = -_dot(x_boom, Fr)
            Q[i, CUTTING, Q_THETA3] = -_dot(z1, M3)
        else:
            Q[i, CUTTING, Q_THETA1] = Q[i, CUTTING, Q_L_Y] = Q[i, CUTTING, Q_L_S] = Q[i, CUTTING, Q_THETA3] = 0.0


#: The pick-force sums may be reordered (``reassoc``): LLVM then vectorizes the loop over the picks.
_SUMS = dict(nogil=True, fastmath={"contract", "reassoc"})


@jit(**_SUMS)
def _moment_sums(r1, F, i, p):
    """``W = sum_j r1_j F_j^T`` (row-major 9-tuple) and ``sum_j F_j`` of state i: flat ``r1`` (3 p,), ``F``
    (n, 3 p), unsigned indices (no negative-index checks: the loop vectorizes)."""
    w00 = w01 = w02 = w10 = w11 = w12 = w20 = w21 = w22 = 0.0
    f0 = f1 = f2 = 0.0
    u = np.uint64(i)
    for j in range(np.uint64(p)):
        k = np.uint64(3) * j
        a0, a1, a2 = F[u, k], F[u, k + np.uint64(1)], F[u, k + np.uint64(2)]
        x0, x1, x2 = r1[k], r1[k + np.uint64(1)], r1[k + np.uint64(2)]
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
    return (w00, w01, w02, w10, w11, w12, w20, w21, w22), (f0, f1, f2)


@jit(**_SUMS)
def pick_wrench(head, r1, F, out):
    """The rock's forces on the picks as one wrench at O3, per state, into ``out`` ``(n, 6)``: ``Fr = sum F_j``
    (N) and ``M3 = sum (R r1_j) x F_j`` (N m), inertial.

    ``head`` ``(n, 24)`` the head link (packed, mm); ``r1`` ``(p, 3)`` mm, head frame; ``F`` ``(n, p, 3)`` N,
    inertial (C-contiguous).  ``M3`` comes from ``W = sum_j r1_j F_j^T`` (9 multiply-adds per pick) and
    ``A = R W``: ``M3 = (A_12 - A_21, A_20 - A_02, A_01 - A_10)``.
    """
    n, p = F.shape[0], F.shape[1]
    flat, rf = F.reshape(n, 3 * p), r1.reshape(3 * p)
    for i in range(n):
        (w00, w01, w02, w10, w11, w12, w20, w21, w22), (f0, f1, f2) = _moment_sums(rf, flat, i, p)
        # A = R W (row d of R times column e of W); R is row-major in the head link's rotation
        A01 = head[i, ROTATION] * w01 + head[i, ROTATION + 1] * w11 + head[i, ROTATION + 2] * w21
        A02 = head[i, ROTATION] * w02 + head[i, ROTATION + 1] * w12 + head[i, ROTATION + 2] * w22
        A10 = head[i, ROTATION + 3] * w00 + head[i, ROTATION + 4] * w10 + head[i, ROTATION + 5] * w20
        A12 = head[i, ROTATION + 3] * w02 + head[i, ROTATION + 4] * w12 + head[i, ROTATION + 5] * w22
        A20 = head[i, ROTATION + 6] * w00 + head[i, ROTATION + 7] * w10 + head[i, ROTATION + 8] * w20
        A21 = head[i, ROTATION + 6] * w01 + head[i, ROTATION + 7] * w11 + head[i, ROTATION + 8] * w21
        out[i, FORCE], out[i, FORCE + 1], out[i, FORCE + 2] = f0, f1, f2
        out[i, MOMENT], out[i, MOMENT + 1], out[i, MOMENT + 2] = (A12 - A21) * MM, (A20 - A02) * MM, (A01 - A10) * MM
