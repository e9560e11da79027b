"""The packed arrays of the kinematics kernel, each defined once: the geometry vector, the state rows, the
bodies, a body's link fields and the loop rows.

Every packer (:func:`~roadheader.kinematics.kernel.pack`, :meth:`~roadheader.kinematics.chain.LinkMotion.pack`),
every kernel (kinematics, cutting, dynamics) and every reader takes its offsets from here.  Each table is a
:class:`~roadheader.compiled.Layout`; below it, its offsets as module-level ints, one per field in table
order (numba freezes them as compile-time constants).  tests/test_kernel.py holds the names to the tables.
"""

from __future__ import annotations

from ..compiled import Layout
from ..model.bodies import BODY_NAMES

#: The 12 state rows of the kernel's ``states`` ``(12, n)``: angle (rad), rate, acceleration of the slew,
#: the lift cylinder (mm), the sleeve (mm) and the head (rad); the order of
#: :data:`~roadheader.kinematics.forward.STATE_ORDER`.
STATES = Layout(("theta1", 1), ("omega1", 1), ("alpha1", 1), ("l_Y", 1), ("l_Y_dot", 1), ("l_Y_ddot", 1),
                ("l_S", 1), ("l_S_dot", 1), ("l_S_ddot", 1), ("theta3", 1), ("omega3", 1), ("alpha3", 1))
(THETA1, OMEGA1, ALPHA1, L_Y, L_Y_DOT, L_Y_DDOT, L_S, L_S_DOT, L_S_DDOT, THETA3, OMEGA3,
 ALPHA3) = STATES.offsets

#: The geometry vector ``geo`` (float64): the lengths and offsets of :class:`~roadheader.model.geometry.Geometry`
#: (mm), the loop's constants (:class:`~roadheader.model.geometry.LoopConstants`: K0, A, cos and sin of
#: phi, the branch, the l_Y interval), a bound per state row (:data:`STATES` order) and the ``[limits]``
#: (low, high) of l_Y, l_S and theta1 (+-inf where none).
GEOMETRY = Layout(("l_Z", 1), ("l_J", 1), ("r2", 3), ("r3", 3), ("r4", 3), ("d", 3), ("K0", 1), ("A", 1),
                  ("cos_phi", 1), ("sin_phi", 1), ("branch", 1), ("lo", 1), ("hi", 1), ("bounds", STATES.size),
                  ("limit_l_Y", 2), ("limit_l_S", 2), ("limit_theta1", 2))
(G_L_Z, G_L_J, G_R2, G_R3, G_R4, G_D, G_K0, G_A, G_COS_PHI, G_SIN_PHI, G_BRANCH, G_LO, G_HI, G_BOUNDS,
 G_LIMIT_L_Y, G_LIMIT_L_S, G_LIMIT_THETA1) = GEOMETRY.offsets

#: The bodies of the packed links ``(n, 6, LINK.size)``, in :data:`~roadheader.model.bodies.BODY_NAMES` order.
BODIES = Layout(*((name, 1) for name in BODY_NAMES))
TURNTABLE, BOOM, SLEEVE, HEAD, BARREL, ROD = BODIES.offsets
N_BODIES = BODIES.size

#: One body's packed link, inertial frame: origin (mm), rotation (row-major; columns the body's axes), omega
#: (rad/s), alpha (rad/s^2), and the origin's velocity (mm/s) and acceleration (mm/s^2).
LINK = Layout(("origin", 3), ("rotation", 9), ("omega", 3), ("alpha", 3), ("velocity", 3), ("acceleration", 3))
ORIGIN, ROTATION, OMEGA, ALPHA, VELOCITY, ACCELERATION = LINK.offsets
#: A body's local z axis (a unit vector, inertial frame) in its packed link: the third column of its row-major
#: rotation (the head's axis, for the guidance estimator and the profile guard).
LOCAL_Z = slice(ROTATION + 2, LINK.slice("rotation").stop, 3)

#: The loop rows ``(LOOP.size, n)``, the fields of :class:`~roadheader.kinematics.loop.LoopState`: angles rad,
#: rates rad/s, accelerations rad/s^2, b1 mm, dtheta2/dl_Y and dtheta4/dl_Y rad/mm.
LOOP = Layout(("theta2", 1), ("omega2", 1), ("alpha2", 1), ("theta4", 1), ("omega4", 1), ("alpha4", 1),
              ("b1", 1), ("dtheta2", 1), ("dtheta4", 1))
(LOOP_THETA2, LOOP_OMEGA2, LOOP_ALPHA2, LOOP_THETA4, LOOP_OMEGA4, LOOP_ALPHA4, LOOP_B1, LOOP_DTHETA2,
 LOOP_DTHETA4) = LOOP.offsets

#: A wrench at a point ``(n, 6)``: the force (N) and its moment about the point (N m), inertial (the rock's
#: forces on the picks at O3: the cutting kernel's output, the dynamics' input).
WRENCH = Layout(("force", 3), ("moment", 3))
FORCE, MOMENT = WRENCH.offsets
