"""The inverse dynamics in NumPy, as a recursive Newton-Euler backward pass over the open tree: the readable
reference the compiled kernel (:mod:`~roadheader.dynamics.kernel`) is held to.

With the loop cut at O5 the tree has six joints, each carrying the bodies beyond it::

    theta1  revolute, axis y  at O1   turntable, boom, sleeve, head, barrel, rod
    theta2  revolute, axis z1 at O2   boom, sleeve, head
    l_S     prismatic along x_boom    sleeve, head
    theta3  revolute, axis z1 at O3   head
    theta4  revolute, axis z1 at O4   barrel, rod
    l_Y     prismatic along x_cyl     rod

Each body's needed wrench (``F_b = m_b (a_c - g)``, ``M_b = I alpha + omega x I omega`` about its centre of
mass) is moved to the inertial origin as a spatial force ``(F_b, c_b x F_b + M_b)``; a joint transmits the sum
over the bodies beyond it, and its torque (force) is that sum's moment about its axis (component along its
slide): ``tau = u . (N - P x F)`` or ``tau = u . F``.  The actuators' forces follow by virtual work through
the loop, ``Q = G^T tau_tree`` with ``G = d q_tree / d q`` (MODEL.md): ``Q_lY = dtheta2/dl_Y tau_theta2 +
dtheta4/dl_Y tau_theta4 + tau_lY``.  The pick forces are one more spatial force, on the head, with the opposite
sign (the actuators push against the rock).

Shapes: every per-state array ``(n,)`` or ``(n, 3)``; the result ``(n, 3, 4)`` like the kernel's.  SI inside.
"""

from __future__ import annotations

import numpy as np

from ..kinematics.chain import LinkMotion
from ..kinematics.layout import BARREL, BOOM, HEAD, ROD, SLEEVE, TURNTABLE
from ..model.bodies import Dynamics
from ..model.units import MM

#: The joints of the open tree: (kind, the body whose frame carries the axis and point, the bodies beyond).
TREE = (
    ("revolute-y", TURNTABLE, (TURNTABLE, BOOM, SLEEVE, HEAD, BARREL, ROD)),
    ("revolute-z", BOOM, (BOOM, SLEEVE, HEAD)),
    ("prismatic-x", SLEEVE, (SLEEVE, HEAD)),
    ("revolute-z", HEAD, (HEAD,)),
    ("revolute-z", BARREL, (BARREL, ROD)),
    ("prismatic-x", ROD, (ROD,)),
)


def body_wrenches(links: LinkMotion, dynamics: Dynamics) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every body's needed wrench as a spatial force about the inertial origin, split into gravity and inertia:
    ``F`` ``(2, n, 6, 3)`` N and ``N`` ``(2, n, 6, 3)`` N m (part, state, body), and the centres of mass
    ``c`` ``(n, 6, 3)`` m."""
    n = links.origin.shape[0]
    F, N = np.zeros((2, n, 6, 3)), np.zeros((2, n, 6, 3))
    c = np.zeros((n, 6, 3))
    g = np.asarray(dynamics.gravity)
    for b, body in enumerate(dynamics.bodies):
        if body is None:
            continue
        R = links.rotation[:, b]
        rc = R @ (body.com * MM)
        c[:, b] = links.origin[:, b] * MM + rc
        w, al = links.omega[:, b], links.alpha[:, b]
        a_c = links.acceleration[:, b] * MM + np.cross(al, rc) + np.cross(w, np.cross(w, rc))
        I = R @ body.tensor @ np.swapaxes(R, -1, -2)                     # inertial axes, (n, 3, 3)
        M = np.einsum("nij,nj->ni", I, al) + np.cross(w, np.einsum("nij,nj->ni", I, w))
        F[0, :, b] = -body.mass * g
        F[1, :, b] = body.mass * a_c
        N[0, :, b] = np.cross(c[:, b], F[0, :, b])
        N[1, :, b] = np.cross(c[:, b], F[1, :, b]) + M
    return F, N, c


def tree_torques(links: LinkMotion, F: np.ndarray, N: np.ndarray) -> np.ndarray:
    """The six joint torques (forces) of the open tree, ``(..., n, 6)``, from body spatial forces ``F``, ``N``
    ``(..., n, 6, 3)`` about the inertial origin (the backward pass: each joint carries its subtree)."""
    out = []
    for kind, frame, beyond in TREE:
        f = F[..., list(beyond), :].sum(axis=-2)
        m = N[..., list(beyond), :].sum(axis=-2)
        R = links.rotation[:, frame]
        if kind == "revolute-y":
            u = np.broadcast_to([0.0, 1.0, 0.0], R.shape[:-1])
        else:
            u = R[..., :, 2] if kind == "revolute-z" else R[..., :, 0]
        if kind.startswith("revolute"):
            P = links.origin[:, frame] * MM
            out.append(np.einsum("...i,...i->...", u, m - np.cross(P, f)))
        else:
            out.append(np.einsum("...i,...i->...", u, f))
    return np.stack(out, axis=-1)


def generalized_forces(links: LinkMotion, dtheta2: np.ndarray, dtheta4: np.ndarray, dynamics: Dynamics,
                       wrench: np.ndarray | None = None) -> np.ndarray:
    """``Q`` ``(n, 3, 4)``: parts (gravity, inertia, cutting) x actuators (theta1, l_Y, l_S, theta3), as the
    kernel's.  ``dtheta2``, ``dtheta4`` ``(n,)`` rad/mm; ``wrench`` ``(n, 6)`` the pick forces' ``Fr`` (N) and
    ``M3`` (N m) about O3, or None."""
    n = links.origin.shape[0]
    F, N, _ = body_wrenches(links, dynamics)
    if wrench is not None:
        O3 = links.origin[:, HEAD] * MM
        Fc, Nc = np.zeros((1, n, 6, 3)), np.zeros((1, n, 6, 3))
        Fc[0, :, HEAD] = -wrench[:, :3]
        Nc[0, :, HEAD] = -(wrench[:, 3:] + np.cross(O3, wrench[:, :3]))
        F, N = np.concatenate([F, Fc]), np.concatenate([N, Nc])
    tau = tree_torques(links, F, N)                                      # (parts, n, 6)
    G2, G4 = dtheta2 / MM, dtheta4 / MM                                  # rad/m
    Q = np.stack([tau[..., 0], G2 * tau[..., 1] + G4 * tau[..., 4] + tau[..., 5], tau[..., 2], tau[..., 3]],
                 axis=-1)                                                # (parts, n, 4)
    out = np.zeros((n, 3, 4))
    out[:, :Q.shape[0]] = np.swapaxes(Q, 0, 1)
    return out


def pick_wrench(links: LinkMotion, r1: np.ndarray, F: np.ndarray) -> np.ndarray:
    """The pick forces ``F`` ``(n, p, 3)`` N as ``Fr`` and ``M3`` about O3 ``(n, 6)``: the plain sums."""
    arm = np.einsum("nij,pj->npi", links.rotation[:, HEAD], r1) * MM
    return np.concatenate([F.sum(axis=1), np.cross(arm, F).sum(axis=1)], axis=1)
