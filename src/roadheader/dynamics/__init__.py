"""Dynamics of the cutting part.  Now the *inverse* dynamics: the actuator forces, pressures and powers a given
motion needs, from the bodies' inertia, gravity and the rock's forces on the picks.

- :mod:`~roadheader.dynamics.inverse` -- :func:`inverse_dynamics` and its result :class:`InverseDynamics`,
  the outputs and their units;
- :mod:`~roadheader.dynamics.kernel` -- the compiled inverse-dynamics kernel (Kane's equations with the
  loop's velocity ratios);
- :mod:`~roadheader.dynamics.reference` -- the NumPy reference (Newton-Euler backward pass over the open tree);
- :mod:`~roadheader.dynamics.pinocchio` -- the same tree in Pinocchio (RNEA), for the tests and benchmarks.

The data they read are the machine's: mass properties and gravity (:class:`~roadheader.model.bodies.Dynamics`)
and actuators (:class:`~roadheader.model.actuators.Actuators`: the lift cylinders and their pressure).  To come
beside them: forward dynamics (``dynamics/forward.py``: actuator forces in, accelerations out) and the
integrator that steps it in time (in ``dynamics/`` too, since it needs the dynamics; :mod:`roadheader.motion`
below stays the given motions).
"""

from .inverse import OUTPUT_NAMES, UNITS, InverseDynamics, inverse_dynamics

__all__ = ["OUTPUT_NAMES", "UNITS", "InverseDynamics", "inverse_dynamics"]
