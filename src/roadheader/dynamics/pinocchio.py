"""The machine as a Pinocchio model: an independent oracle for the inverse dynamics (optional: ``pip install
pin``; the tests and the dynamics benchmark use it).

The loop is cut at O5, leaving the open tree of six joints of :mod:`~roadheader.dynamics.reference`, in the
order ``q_tree = (theta1, theta2, l_S, theta3, theta4, l_Y)``; Pinocchio's recursive Newton-Euler (RNEA) gives
``tau_tree``, and the actuators' forces are ``Q = G^T tau_tree`` with the loop's velocity ratios in ``G``
(MODEL.md "Bodies and forces").  SI units (m, kg, s) as Pinocchio uses them.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..model.machine import Machine
from ..model.units import MM
from .inverse import dynamics_of


def _pinocchio():
    try:
        import pinocchio
    except ImportError:
        raise InputError("the Pinocchio oracle needs the 'pin' package: pip install pin", key="pinocchio") from None
    return pinocchio


def pinocchio_model(machine: Machine):
    """``(model, data, head_joint)``: the open tree of ``machine`` with its mass properties and gravity."""
    pin = _pinocchio()
    g, dyn = machine.geometry, dynamics_of(machine)
    model = pin.Model()
    model.gravity.linear = np.asarray(dyn.gravity, dtype=float)

    def joint(parent, kind, at, name):
        return model.addJoint(parent, kind, pin.SE3(np.eye(3), np.asarray(at, dtype=float) * MM), name)

    turntable = joint(0, pin.JointModelRY(), [0, 0, 0], "theta1")
    boom = joint(turntable, pin.JointModelRZ(), [g.l_Z, 0, 0], "theta2")
    sleeve = joint(boom, pin.JointModelPX(), [g.l_J, 0, 0], "l_S")
    head = joint(sleeve, pin.JointModelRZ(), g.r2, "theta3")
    barrel = joint(turntable, pin.JointModelRZ(), g.r4, "theta4")
    rod = joint(barrel, pin.JointModelPX(), [0, 0, 0], "l_Y")
    for jid, body in zip((turntable, boom, sleeve, head, barrel, rod), dyn.bodies):
        if body is not None:
            model.appendBodyToJoint(jid, pin.Inertia(body.mass, body.com * MM, body.tensor), pin.SE3.Identity())
    return model, model.createData(), head


def tree_motion(states: dict[str, np.ndarray], loop) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``q, v, a`` ``(n, 6)`` of the open tree in SI, from the actuator states (theta1, l_S, theta3, l_Y and
    their rates, mm and rad) and the loop's ``theta2, theta4`` motion (a :class:`~roadheader.kinematics.loop.
    LoopState`)."""
    s = states
    q = np.stack([s["theta1"], loop.theta2, s["l_S"] * MM, s["theta3"], loop.theta4, s["l_Y"] * MM], axis=1)
    v = np.stack([s["omega1"], loop.omega2, s["l_S_dot"] * MM, s["omega3"], loop.omega4, s["l_Y_dot"] * MM], axis=1)
    a = np.stack([s["alpha1"], loop.alpha2, s["l_S_ddot"] * MM, s["alpha3"], loop.alpha4, s["l_Y_ddot"] * MM], axis=1)
    return q, v, a


def rnea_actuator_forces(machine: Machine, states: dict[str, np.ndarray], loop, wrench: np.ndarray | None = None,
                         rotation: np.ndarray | None = None) -> np.ndarray:
    """The actuators' generalized forces ``(n, 4)`` (theta1 N m, l_Y N, l_S N, theta3 N m) by Pinocchio's RNEA,
    state by state, projected through the loop.  ``wrench`` ``(n, 6)``: the rock's force on the head (N) and its
    moment about O3 (N m), inertial, with the head's ``rotation`` ``(n, 3, 3)`` to express it in the head's
    joint frame; None: no cutting."""
    pin = _pinocchio()
    model, data, head = pinocchio_model(machine)
    q, v, a = tree_motion(states, loop)
    G2, G4 = loop.dtheta2 / MM, loop.dtheta4 / MM                       # rad/m
    out = np.empty((q.shape[0], 4))
    fext = pin.StdVec_Force()
    for _ in range(model.njoints):
        fext.append(pin.Force.Zero())
    for i in range(q.shape[0]):
        if wrench is not None:
            R = rotation[i]
            fext[head] = pin.Force(R.T @ wrench[i, :3], R.T @ wrench[i, 3:])
            tau = pin.rnea(model, data, q[i], v[i], a[i], fext)
        else:
            tau = pin.rnea(model, data, q[i], v[i], a[i])
        out[i] = tau[0], G2[i] * tau[1] + G4[i] * tau[4] + tau[5], tau[2], tau[3]
    return out
