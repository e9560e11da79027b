"""The paper's own pick kinematics (eq. 35-36, 41-42): position, velocity and acceleration of every pick tip
from the m1..m4 and n5..n12 terms.

This is an independent derivation of what the chain (:mod:`~roadheader.kinematics.chain`) gives by the
rigid-body recursion, kept as ``forward(..., backend="paper")`` so that the paper's formulas themselves are
checked (against the chain and against finite differences), term by term as the paper prints them.

Frames: results are measured and expressed in the inertial frame at O1 (x forward,
y up along the slew axis, z lateral); pick tips ``r1`` are given in the head frame
at O3.  Units mm, mm/s, mm/s^2.  Shapes: per-state inputs ``(n_states,)``,
``r1`` ``(n_picks, 3)``, results ``(n_states, n_picks, 3)``.

Equations (MODEL.md "Pose", "Velocities", "Accelerations"), with
``q = (l_J + l_S) e1 + r2 + R3 r1`` (the pick from O2 in the boom frame) and
``u = l_Z e1 + R2 q`` (the pick from O1 in the turntable frame):

- pose (paper eq. 20/28; the printed eq. 28 has l_J where l_Z belongs)::

      r_j = R1 u

- velocity (eq. 35-36; eq. 34's stray ``R1_dot R2 R3 r1`` term is not used)::

      v_j = omega1 m1 + omega2 m2 + omega3 m3 + l_S_dot m4
      m1 = R1 Sy u,  m2 = R1 R2 Sz q,  m3 = R1 R2 R3 Sz r1,  m4 = R1 R2 e1

- acceleration (eq. 41-42; m1..m4 are the paper's n1..n4)::

      a_j = alpha1 m1 + alpha2 m2 + alpha3 m3 + l_S_ddot m4
          + omega1^2 n6 + omega2^2 n7 + omega3^2 n5
          + 2 omega1 omega2 n8 + 2 omega1 omega3 n9 + 2 omega2 omega3 n10
          + 2 omega1 l_S_dot n11 + 2 omega2 l_S_dot n12
      n5 = R1 R2 R3 Sz^2 r1,  n6 = R1 Sy^2 u,  n7 = R1 R2 Sz^2 q,  n8 = R1 Sy R2 Sz q,
      n9 = R1 Sy R2 R3 Sz r1, n10 = R1 R2 Sz R3 Sz r1, n11 = R1 Sy R2 e1, n12 = R1 R2 Sz e1

Each vector above is one array.
"""

from __future__ import annotations

import numpy as np

from ..model.geometry import Geometry
from ..model.rotations import Ry, Rz, Sy, Sz, apply, as_float, e1
from .results import PickMotion


def pick_motion(
    geom: Geometry,
    r1,
    *,
    theta1, omega1, alpha1,
    theta2, omega2, alpha2,
    theta3, omega3, alpha3,
    l_S, l_S_dot, l_S_ddot,
) -> PickMotion:
    """Position, velocity and acceleration of every pick for every state (see module docstring).

    ``r1``: ``(n_picks, 3)`` mm, head frame.  Angles rad, rates rad/s, rad/s^2;
    ``l_S`` mm, mm/s, mm/s^2; each ``(n_states,)`` (or broadcastable to it).
    """
    r1 = as_float(r1)
    per_state = np.broadcast_arrays(*map(as_float, (
        theta1, omega1, alpha1, theta2, omega2, alpha2, theta3, omega3, alpha3, l_S, l_S_dot, l_S_ddot)))
    # (n_states, 1, 1) so that they scale (n_states, n_picks, 3) vectors.
    (theta1, omega1, alpha1, theta2, omega2, alpha2,
     theta3, omega3, alpha3, l_S, l_S_dot, l_S_ddot) = (a[..., None, None] for a in per_state)

    R1, R2, R3 = Ry(theta1[..., 0]), Rz(theta2[..., 0]), Rz(theta3[..., 0])  # (n_states, 1, 3, 3)
    R1R2 = R1 @ R2
    R1SyR2 = R1 @ Sy @ R2

    Sz_r1 = Sz @ r1[..., None]                    # (n_picks, 3, 1)
    R3_r1 = apply(R3, r1)                         # (n_states, n_picks, 3)
    R3_Sz_r1 = (R3 @ Sz_r1)[..., 0]
    q = (geom.l_J + l_S) * e1 + geom.r2 + R3_r1   # pick from O2, boom frame
    u = geom.l_Z * e1 + apply(R2, q)              # pick from O1, turntable frame
    Sz_q = apply(Sz, q)

    m1 = apply(R1 @ Sy, u)
    m2 = apply(R1R2, Sz_q)
    m3 = apply(R1R2, R3_Sz_r1)
    m4 = R1R2[..., :, 0]                          # R1 R2 e1
    n5 = apply(R1R2, apply(R3, (Sz @ Sz_r1)[..., 0]))
    n6 = apply(R1 @ Sy @ Sy, u)
    n7 = apply(R1R2, apply(Sz, Sz_q))
    n8 = apply(R1SyR2, Sz_q)
    n9 = apply(R1SyR2, R3_Sz_r1)
    n10 = apply(R1R2 @ Sz, R3_Sz_r1)
    n11 = R1SyR2[..., :, 0]                       # R1 Sy R2 e1
    n12 = (R1R2 @ Sz)[..., :, 0]                  # R1 R2 Sz e1

    position = apply(R1, u)
    velocity = omega1 * m1 + omega2 * m2 + omega3 * m3 + l_S_dot * m4
    acceleration = (
        alpha1 * m1 + alpha2 * m2 + alpha3 * m3 + l_S_ddot * m4
        + omega1**2 * n6 + omega2**2 * n7 + omega3**2 * n5
        + 2 * omega1 * omega2 * n8 + 2 * omega1 * omega3 * n9 + 2 * omega2 * omega3 * n10
        + 2 * omega1 * l_S_dot * n11 + 2 * omega2 * l_S_dot * n12
    )
    return PickMotion(position=position, velocity=velocity, acceleration=acceleration)
