"""The chain of links: origin, orientation, angular velocity and acceleration, and velocity and acceleration of
the origin, of all six moving bodies -- the one routine the picks, the 3-D scene, the inverse kinematics and the
dynamics are built on (this is its readable NumPy form; :mod:`~roadheader.kinematics.kernel` is the compiled
one, and the tests hold the two to 1e-12).

Bodies and frames (MODEL.md "Bodies and forces"; :data:`~roadheader.model.bodies.BODY_NAMES` order, the
indices :data:`~roadheader.kinematics.layout.BODIES`)::

    turntable        O1                       R1 = Ry(theta1)     revolute about y at O1
    boom             O2 = O1 + R1 l_Z e1      R1 R2               revolute about the turntable's z at O2
    sleeve           O7 = O2 + Rb (l_J + l_S) e1   R1 R2          prismatic along the boom's x
    head             O3 = O7 + Rb r2          R1 R2 R3            revolute about the boom's z at O3
    cylinder_barrel  O4 = O1 + R1 r4          R1 R4               revolute about the turntable's z at O4
    cylinder_rod     O5 = O4 + Rc l_Y e1      R1 R4               prismatic along the barrel's x

(Rb = R1 R2, Rc = R1 R4.)  The tree is open: the loop that ties theta2 and theta4 to l_Y is solved before
(:mod:`~roadheader.kinematics.loop`), so the chain takes the six joint values of the tree with their rates
and accelerations.  Every vector is measured and expressed in the inertial frame; mm, s, rad.

Each joint follows the rigid-body recursion: for a child whose origin sits at ``rho`` (inertial) from its
parent's origin,

- revolute about the unit axis ``u`` (inertial) at rate ``w``, acceleration ``a``::

      v = v_p + omega_p x rho,   acc = acc_p + alpha_p x rho + omega_p x (omega_p x rho)
      omega = omega_p + w u,     alpha = alpha_p + a u + omega_p x (w u)

- prismatic along ``u`` at rate ``s_dot``, acceleration ``s_ddot`` (same orientation as the parent)::

      v = v_p + omega_p x rho + s_dot u
      acc = acc_p + alpha_p x rho + omega_p x (omega_p x rho) + 2 omega_p x (s_dot u) + s_ddot u

and a point ``r`` fixed in a body (body frame) moves as
``p = o + R r``, ``v = v_o + omega x (R r)``, ``a = a_o + alpha x (R r) + omega x (omega x R r)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model.geometry import Geometry
from ..model.rotations import Ry, Rz, as_float
from .layout import BODIES, HEAD, LINK


@dataclass(frozen=True)
class LinkMotion:
    """Motion of the six bodies at n states, inertial frame, bodies in :data:`BODY_NAMES` order.

    ``origin`` ``(n, 6, 3)`` mm; ``rotation`` ``(n, 6, 3, 3)`` (columns: the body's x, y, z axes);
    ``omega`` ``(n, 6, 3)`` rad/s; ``alpha`` ``(n, 6, 3)`` rad/s^2; ``velocity`` ``(n, 6, 3)`` mm/s and
    ``acceleration`` ``(n, 6, 3)`` mm/s^2 of the origin.
    """

    origin: np.ndarray
    rotation: np.ndarray
    omega: np.ndarray
    alpha: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    packed: np.ndarray | None = field(default=None, repr=False, compare=False)

    def pack(self) -> np.ndarray:
        """The motion as the compiled kernels' packed ``(n, 6, 24)`` float64 array (C-contiguous): per body
        (:data:`~roadheader.kinematics.layout.BODIES`) the fields of :data:`~roadheader.kinematics.layout.LINK`.
        The compiled kinematics fills that array itself: it is returned as it is."""
        if self.packed is not None:
            return self.packed
        n = self.origin.shape[0]
        out = np.empty((n, BODIES.size, LINK.size))
        for name, size in LINK:
            out[..., LINK.slice(name)] = getattr(self, name).reshape(n, BODIES.size, size)
        return out

    @classmethod
    def unpack(cls, links: np.ndarray) -> LinkMotion:
        """Views of a packed ``(n, 6, 24)`` link array (:meth:`pack`)."""
        n = links.shape[0]
        shape = {"rotation": (n, BODIES.size, 3, 3)}
        return cls(**{name: links[..., LINK.slice(name)].reshape(shape.get(name, (n, BODIES.size, 3)))
                      for name in LINK.names}, packed=links)

    def points(self, body: int, r) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration ``(n, m, 3)`` of points ``r`` ``(m, 3)`` mm fixed in ``body``."""
        R = self.rotation[:, body]                                   # (n, 3, 3)
        rr = np.einsum("nij,mj->nmi", R, as_float(r))                # (n, m, 3): R r
        w, al = self.omega[:, body, None, :], self.alpha[:, body, None, :]
        p = self.origin[:, body, None, :] + rr
        v = self.velocity[:, body, None, :] + np.cross(w, rr)
        a = self.acceleration[:, body, None, :] + np.cross(al, rr) + np.cross(w, np.cross(w, rr))
        return p, v, a


def _revolute(parent, rho, u, R_joint, w, a):
    o, R, omega, alpha, v, acc = parent
    wu = w[..., None] * u
    return (o + rho, R @ R_joint, omega + wu, alpha + a[..., None] * u + np.cross(omega, wu),
            v + np.cross(omega, rho), acc + np.cross(alpha, rho) + np.cross(omega, np.cross(omega, rho)))


def _prismatic(parent, rho, u, s_dot, s_ddot):
    o, R, omega, alpha, v, acc = parent
    su = s_dot[..., None] * u
    return (o + rho, R, omega, alpha, v + np.cross(omega, rho) + su,
            acc + np.cross(alpha, rho) + np.cross(omega, np.cross(omega, rho)) + 2 * np.cross(omega, su)
            + s_ddot[..., None] * u)


def _apply(R, r):
    return np.einsum("...ij,...j->...i", R, r)


def link_motion(geom: Geometry, *, theta1, omega1, alpha1, theta2, omega2, alpha2, l_S, l_S_dot, l_S_ddot,
                theta3, omega3, alpha3, theta4, omega4, alpha4, l_Y, l_Y_dot, l_Y_ddot) -> LinkMotion:
    """The motion of every body (module docstring) from the tree's joint values, rates and accelerations.

    Each argument is ``(n_states,)`` (or broadcastable to it): angles rad, rates rad/s, rad/s^2; ``l_S``,
    ``l_Y`` mm, mm/s, mm/s^2.  Extended precision (``np.longdouble``) inputs are kept.
    """
    q = np.broadcast_arrays(*map(as_float, (theta1, omega1, alpha1, theta2, omega2, alpha2, l_S, l_S_dot, l_S_ddot,
                                            theta3, omega3, alpha3, theta4, omega4, alpha4, l_Y, l_Y_dot, l_Y_ddot)))
    (theta1, omega1, alpha1, theta2, omega2, alpha2, l_S, l_S_dot, l_S_ddot,
     theta3, omega3, alpha3, theta4, omega4, alpha4, l_Y, l_Y_dot, l_Y_ddot) = q
    dtype = theta1.dtype
    zero = np.zeros(theta1.shape + (3,), dtype=dtype)
    e1, e2, e3 = (np.eye(3, dtype=dtype)[k] for k in range(3))
    ground = (zero, np.broadcast_to(np.eye(3, dtype=dtype), theta1.shape + (3, 3)), zero, zero, zero, zero)
    turntable = _revolute(ground, zero, e2, Ry(theta1), omega1, alpha1)
    R1 = turntable[1]
    z_t = _apply(R1, e3)                                                    # the turntable's z, inertial
    boom = _revolute(turntable, _apply(R1, geom.l_Z * e1), z_t, Rz(theta2), omega2, alpha2)
    Rb = boom[1]
    x_b = _apply(Rb, e1)
    sleeve = _prismatic(boom, (geom.l_J + l_S)[..., None] * x_b, x_b, l_S_dot, l_S_ddot)
    head = _revolute(sleeve, _apply(Rb, geom.r2.astype(dtype)), _apply(Rb, e3), Rz(theta3), omega3, alpha3)
    barrel = _revolute(turntable, _apply(R1, geom.r4.astype(dtype)), z_t, Rz(theta4), omega4, alpha4)
    x_c = _apply(barrel[1], e1)
    rod = _prismatic(barrel, l_Y[..., None] * x_c, x_c, l_Y_dot, l_Y_ddot)
    bodies = (turntable, boom, sleeve, head, barrel, rod)
    return LinkMotion(*(np.stack([b[k] for b in bodies], axis=-3 if k == 1 else -2) for k in range(6)))


def head_points(geom: Geometry, r, *, theta1, theta2, l_S, theta3, omega1=0.0, omega2=0.0, l_S_dot=0.0,
                omega3=0.0, alpha1=0.0, alpha2=0.0, l_S_ddot=0.0, alpha3=0.0):
    """Position, velocity, acceleration ``(n, m, 3)`` (inertial; mm, mm/s, mm/s^2) of points ``r`` ``(m, 3)`` mm
    fixed in the head, from the joints of the boom branch (the lift cylinder does not move them).  Rates and
    accelerations default to 0; with unit rates the velocity is a column of the point's Jacobian."""
    zero = np.zeros(np.broadcast_shapes(*(np.shape(a) for a in (theta1, theta2, l_S, theta3))))
    links = link_motion(geom, theta1=theta1, omega1=omega1, alpha1=alpha1, theta2=theta2, omega2=omega2,
                        alpha2=alpha2, l_S=l_S, l_S_dot=l_S_dot, l_S_ddot=l_S_ddot, theta3=theta3, omega3=omega3,
                        alpha3=alpha3, theta4=zero, omega4=zero, alpha4=zero, l_Y=zero, l_Y_dot=zero, l_Y_ddot=zero)
    return links.points(HEAD, np.reshape(r, (-1, 3)))
