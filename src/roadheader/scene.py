"""The drawn machine: per-frame positions of the links, the lift cylinder's barrel and rod, the head and picks.

Everything is in the inertial frame (mm).  This is the kinematics the
interactive view (:mod:`~roadheader.view`) needs beyond the picks: the chain's
joints O1..O7 and O3, the boom frame's axes (so the page can draw the head's
rings), and the cylinder's barrel and rod, whose lengths are fixed (each
``CYLINDER_PART`` of the shortest l_Y of the run) so that the rod visibly
slides out of the barrel as l_Y grows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kinematics import ForwardResult
from .machine import Machine
from .rotations import Ry, Rz, apply, e1
from .workspace import tip_circles

#: Barrel and rod are each this fraction of the run's shortest cylinder length (so they always overlap).
CYLINDER_PART = 0.6
#: Radius of the drawn turntable, as a fraction of l_Z.
TURNTABLE = 0.45


@dataclass(frozen=True)
class Scene:
    """Frames of a run: ``t`` (n,) s; ``points`` name -> (n, 3) mm; ``boom_axes`` (n, 3, 3) the boom frame's
    x, y, z axes (rows, inertial); ``picks`` (n, p, 3) mm; ``speed`` (n, p) mm/s; ``rings`` (k, 2) the
    head's tip circles as (radius, axial z) mm in the head frame."""

    t: np.ndarray
    points: dict[str, np.ndarray]
    boom_axes: np.ndarray
    turntable_axes: np.ndarray
    picks: np.ndarray
    speed: np.ndarray
    rings: np.ndarray
    turntable_radius: float


def build_scene(machine: Machine, t: np.ndarray, res: ForwardResult) -> Scene:
    """The drawn geometry of ``res`` (one forward result, ``(n_states,)`` states at times ``t``)."""
    g, s = machine.geometry, res.states
    R1, R2 = Ry(s.theta1), Rz(res["theta2"])
    R12 = R1 @ R2
    L = (g.l_J + s.l_S)[:, None]
    o2 = apply(R1, g.l_Z * e1)
    o5 = apply(R1, g.l_Z * e1 + apply(R2, g.r3))
    o4 = apply(R1, np.broadcast_to(g.r4, o5.shape))
    o6 = o2 + apply(R12, g.l_J * e1)
    o7 = o2 + apply(R12, L * e1)
    o3 = o2 + apply(R12, L * e1 + g.r2)
    cylinder = o5 - o4
    l_Y = np.linalg.norm(cylinder, axis=-1)
    direction = cylinder / l_Y[:, None]
    part = CYLINDER_PART * float(np.min(l_Y))
    circles = tip_circles(machine).r1
    return Scene(
        t=np.asarray(t, dtype=float),
        points={"O1": np.zeros_like(o2), "O2": o2, "O3": o3, "O4": o4, "O5": o5, "O6": o6, "O7": o7,
                "barrel_end": o4 + part * direction, "rod_start": o5 - part * direction},
        boom_axes=np.swapaxes(R12, -1, -2),
        turntable_axes=np.swapaxes(R1, -1, -2),
        picks=res.picks.position,
        speed=res["speed"],
        rings=np.stack([circles[:, 0], circles[:, 2]], axis=-1),
        turntable_radius=TURNTABLE * g.l_Z,
    )

