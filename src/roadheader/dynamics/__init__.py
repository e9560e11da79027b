"""Inverse dynamics of the cutting part: the actuator forces, pressures and powers from the bodies' inertia,
gravity and the rock's forces on the picks.

- :mod:`~roadheader.dynamics.inverse` -- :func:`inverse_dynamics` and its result, the outputs and their units;
- :mod:`~roadheader.dynamics.kernel` -- the compiled kernel (Kane's equations with the loop's velocity ratios);
- :mod:`~roadheader.dynamics.reference` -- the NumPy reference (Newton-Euler backward pass over the open tree).
"""

from .inverse import OUTPUT_NAMES, UNITS, InverseDynamics, inverse_dynamics

__all__ = ["OUTPUT_NAMES", "UNITS", "InverseDynamics", "inverse_dynamics"]
