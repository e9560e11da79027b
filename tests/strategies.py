"""Hypothesis strategies: random assemblable machines (either branch) and random states with non-zero rates.

How many examples a test draws is the Hypothesis profile's (tests/conftest.py): HYPOTHESIS_PROFILE=deep hunts
longer, CI=true draws the same examples every run."""

from __future__ import annotations

import numpy as np
from hypothesis import assume
from hypothesis import strategies as st

from roadheader.model import Geometry, Machine, Picks
from roadheader.model.geometry import loop_constants
from roadheader.model.rotations import wrap_angle


def _f(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def vec(lo, hi):
    return st.tuples(_f(lo, hi), _f(lo, hi), _f(lo, hi)).map(np.array)


@st.composite
def machines(draw, n_picks=st.integers(1, 4), branch=st.sampled_from([-1, 1])) -> Machine:
    """A random machine whose loop is well away from degenerate: |d_xy|, |r3_xy| >= 100 mm.

    The assembly branch is drawn too: theta2_guess is put 0.2 .. pi - 0.2 rad to either side of phi.
    """
    z = draw(_f(-400, 400))
    r3 = np.array([draw(_f(-1200, 1200)), draw(_f(-1200, 1200)), z])
    r4 = np.array([draw(_f(-1500, 1500)), draw(_f(-1500, 1500)), z])
    l_Z = draw(_f(300, 2500))
    c = loop_constants(l_Z, r3, r4, 0.0)
    assume(c.d_xy >= 100 and c.r3_xy >= 100)
    s = draw(branch)
    g = Geometry(l_Z=l_Z, l_J=draw(_f(100, 1500)), r2=draw(vec(-1500, 1500)), r3=r3, r4=r4,
                 pinion_radius=draw(_f(200, 3000)), theta2_guess=float(wrap_angle(c.phi + s * draw(_f(0.2, np.pi - 0.2)))))
    p = draw(n_picks)
    r1 = np.array([draw(vec(-900, 900)) for _ in range(p)])
    return Machine("random", g, Picks.explicit(tuple(f"p{j}" for j in range(p)), r1))


def l_Y_at(machine: Machine, x) -> np.ndarray:
    """The l_Y (mm) with K3 / A = x, x in [-1, 1] (the ends are the singular poses)."""
    c = machine.geometry.loop
    return np.sqrt(c.K0 + c.A * np.asarray(x, dtype=float))


def nonzero(limit: float):
    """A float of magnitude limit/20 .. limit, either sign: every rate of a drawn state moves."""
    return st.tuples(st.sampled_from([-1.0, 1.0]), _f(limit / 20, limit)).map(lambda sm: sm[0] * sm[1])


@st.composite
def states(draw, machine: Machine, x_max: float = 0.95) -> dict[str, float]:
    """One state, slew as theta1, with non-zero rates and accelerations of every actuator.

    The lift stays where K3 / A is within +-x_max (away from the singular ends).
    """
    return {
        "theta1": draw(_f(-np.pi, np.pi)), "omega1": draw(nonzero(0.1)), "alpha1": draw(nonzero(0.05)),
        "l_Y": float(l_Y_at(machine, draw(_f(-x_max, x_max)))),
        "l_Y_dot": draw(nonzero(30)), "l_Y_ddot": draw(nonzero(10)),
        "l_S": draw(_f(0, 1000)), "l_S_dot": draw(nonzero(30)), "l_S_ddot": draw(nonzero(10)),
        "theta3": draw(_f(-np.pi, np.pi)), "omega3": draw(nonzero(3)), "alpha3": draw(nonzero(1)),
    }


@st.composite
def mass_properties(draw, gravity=True):
    """Random mass properties of the six bodies: each a uniform box of random size, mass and orientation in its
    body frame, off its origin; gravity of random direction (or none)."""
    from scipy.spatial.transform import Rotation

    from roadheader.model import BODY_NAMES, Dynamics, RigidBody

    bodies = {}
    for name in BODY_NAMES:
        m = draw(_f(10.0, 5000.0))
        a, b, c = (draw(_f(0.05, 3.0)) for _ in range(3))
        D = np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) * m / 12
        R = Rotation.from_rotvec(draw(vec(-3.0, 3.0))).as_matrix()
        I = R @ D @ R.T
        bodies[name] = RigidBody(m, draw(vec(-1500, 1500)), [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])
    g = draw(vec(-10.0, 10.0)) if gravity else np.zeros(3)
    return Dynamics.of(bodies, gravity=g)
