"""Finite-difference checks of the analytic rates: the independent computation the tests compare against.

They check the NumPy backends (``"numpy"``, the chain, and ``"paper"``, the paper's m/n terms); the compiled
kernel is checked against the NumPy chain.

For one state with rates and accelerations, each actuator is moved along its
Taylor polynomial ``q(t) = q + q_dot t + q_ddot t^2 / 2``, the *positions*
(theta2, theta4, every pick tip, every body's origin and orientation) are evaluated at
``t = -h, 0, h``, and

- central first differences ``(p(h) - p(-h)) / 2h`` estimate omega2, omega4, v (picks, body origins),
- central second differences ``(p(h) - 2 p(0) + p(-h)) / h^2`` estimate alpha2, alpha4, a,
- a body's angular velocity and acceleration come from its orientation R: ``R' R^T = [omega]x`` and
  ``R'' R^T = [alpha]x + [omega]x^2``, whose skew-symmetric part is ``[alpha]x`` (``[omega]x^2`` is
  symmetric), each R' and R'' by the central differences above,

with truncation errors ``c h^2 + O(h^4)`` and round-off ``~ eps |p| / h^order``
(eps of :data:`FD_DTYPE`).  :func:`convergence` evaluates the
signed errors at halving steps, so a caller can see them fall by 4 per halving
and can remove the ``h^2`` term by Richardson extrapolation, ``(4 e(h/2) - e(h)) / 3``:
what remains is ``O(h^4)`` plus any error of the formula itself, which does not fall.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..model.machine import Machine
from ..model.rotations import wrap_angle
from .forward import HEAD_STATES, LIFT, SLEEVE, SLEW_ANGLE, forward

#: Analytic quantity -> (position it is a derivative of, derivative order).
CHECKED = {
    "omega2": ("theta2", 1), "alpha2": ("theta2", 2),
    "omega4": ("theta4", 1), "alpha4": ("theta4", 2),
    "v": ("position", 1), "a": ("position", 2),
    "link_v": ("origin", 1), "link_a": ("origin", 2),
    "link_omega": ("rotation", 1), "link_alpha": ("rotation", 2),
}
#: Units of the checked quantities.
UNITS = {"omega2": "rad/s", "alpha2": "rad/s^2", "omega4": "rad/s", "alpha4": "rad/s^2", "v": "mm/s",
         "a": "mm/s^2", "link_v": "mm/s", "link_a": "mm/s^2", "link_omega": "rad/s", "link_alpha": "rad/s^2"}
_ANGLES = ("theta2", "theta4")
#: The positions are differenced in extended precision (80-bit on x86-64; where the platform's
#: long double is just double this is float64), so that round-off stays far below the h^2 term.
FD_DTYPE = np.longdouble


def checked(backend: str) -> tuple[str, ...]:
    """The quantities a backend provides: the paper's equations give no body motion."""
    return tuple(k for k in CHECKED if backend != "paper" or not k.startswith("link_"))


def _positions(machine: Machine, state: Mapping[str, float], h: float, solver: str, backend: str) -> dict:
    """theta2, theta4, pick positions and body origins and orientations at t = -h, 0, h, in :data:`FD_DTYPE`."""
    times = np.array([-h, 0.0, h], dtype=FD_DTYPE)
    columns = {}
    for q, qd, qdd in (SLEW_ANGLE, LIFT, SLEEVE, HEAD_STATES):
        x0, v0, a0 = (FD_DTYPE(state.get(k, 0.0)) for k in (q, qd, qdd))
        columns[q] = x0 + v0 * times + a0 * times**2 / 2
    res = forward(machine, columns, solver=solver, backend=backend)
    out = {"theta2": res["theta2"], "theta4": res["theta4"], "position": res.picks.position}
    if res.links is not None:
        out["origin"], out["rotation"] = res.links.origin, res.links.rotation
    return out


def _vee_skew(M: np.ndarray) -> np.ndarray:
    """The vector of the skew-symmetric part of ``M`` (..., 3, 3)."""
    S = (M - np.swapaxes(M, -1, -2)) / 2
    return np.stack([S[..., 2, 1], S[..., 0, 2], S[..., 1, 0]], axis=-1)


def fd_errors(machine: Machine, state: Mapping[str, float], h: float, solver: str = "closed-form",
              backend: str = "numpy") -> dict[str, np.ndarray]:
    """Signed errors (finite difference minus analytic) of each rate with step ``h`` (s).

    ``state``: scalars by state name (slew as theta1, omega1, alpha1).  Returns
    ``{"omega2": () rad/s, "alpha2": () rad/s^2, "omega4", "alpha4", "v": (n_picks, 3) mm/s,
    "a": (n_picks, 3) mm/s^2, "link_v", "link_a", "link_omega", "link_alpha": (6, 3)}`` (no ``link_*`` for
    the ``"paper"`` backend).
    """
    analytic = analytic_rates(machine, state, solver, backend)
    pos = _positions(machine, state, h, solver, backend)
    out = {}
    for name in checked(backend):
        of, order = CHECKED[name]
        p = pos[of]
        diff = wrap_angle if of in _ANGLES else (lambda x: x)
        if order == 1:
            estimate = diff(p[2] - p[0]) / (2 * h)
        else:
            estimate = (diff(p[2] - p[1]) - diff(p[1] - p[0])) / h**2
        if of == "rotation":
            estimate = _vee_skew(estimate @ np.swapaxes(p[1], -1, -2))
        out[name] = (estimate - analytic[name]).astype(float)
    return out


def analytic_rates(machine: Machine, state: Mapping[str, float], solver: str = "closed-form",
                   backend: str = "numpy") -> dict[str, np.ndarray]:
    """The analytic values of the quantities in :data:`CHECKED` for one state (shapes as :func:`fd_errors`)."""
    exact = forward(machine, {k: [v] for k, v in state.items()}, solver=solver, backend=backend)
    out = {"omega2": exact["omega2"][0], "alpha2": exact["alpha2"][0], "omega4": exact["omega4"][0],
           "alpha4": exact["alpha4"][0], "v": exact.picks.velocity[0], "a": exact.picks.acceleration[0]}
    if exact.links is not None:
        lk = exact.links
        out.update(link_v=lk.velocity[0], link_a=lk.acceleration[0], link_omega=lk.omega[0], link_alpha=lk.alpha[0])
    return out


def convergence(machine: Machine, state: Mapping[str, float], h0: float, levels: int = 3,
                solver: str = "closed-form", backend: str = "numpy") -> dict[str, list[np.ndarray]]:
    """:func:`fd_errors` at steps ``h0, h0/2, ..., h0/2^(levels-1)``: signed errors per quantity, in that order."""
    runs = [fd_errors(machine, state, h0 / 2**k, solver, backend) for k in range(levels)]
    return {name: [r[name] for r in runs] for name in checked(backend)}
