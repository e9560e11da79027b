"""The drawn machine: per-frame positions of the links, the lift cylinder's barrel and rod, the head and picks.

Everything is in the inertial frame (mm), read from the chain's link motion
(:class:`~roadheader.kinematics.chain.LinkMotion`, computed with the run): the
body origins O1..O5, O7 and O3, O6 on the boom's x axis, the boom and
turntable axes (so the page can draw the head's rings), and the cylinder's
barrel and rod, whose drawn lengths are fixed (each ``CYLINDER_PART`` of the
shortest l_Y of the run) so that the rod visibly slides out of the barrel as
l_Y grows.  No kinematics here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..planning.workspace import tip_circles
from ..kinematics.layout import BARREL, BOOM, HEAD, ROD, SLEEVE, TURNTABLE
from ..kinematics.forward import ForwardResult
from ..model.machine import Machine

#: Barrel and rod are each this fraction of the run's shortest cylinder length (so they always overlap).
CYLINDER_PART = 0.6
#: Radius of the drawn turntable, as a fraction of l_Z.
TURNTABLE_RADIUS = 0.45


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
    """The drawn geometry of ``res`` (one forward result with its links, ``(n_states,)`` states at times ``t``)."""
    links = res.links
    o = links.origin
    o4, o5 = o[:, BARREL], o[:, ROD]
    cylinder = o5 - o4
    l_Y = np.linalg.norm(cylinder, axis=-1)
    direction = cylinder / l_Y[:, None]
    part = CYLINDER_PART * float(np.min(l_Y))
    boom_x = links.rotation[:, BOOM, :, 0]
    circles = tip_circles(machine).r1
    return Scene(
        t=np.asarray(t, dtype=float),
        points={"O1": o[:, TURNTABLE], "O2": o[:, BOOM], "O3": o[:, HEAD], "O4": o4, "O5": o5,
                "O6": o[:, BOOM] + machine.geometry.l_J * boom_x, "O7": o[:, SLEEVE],
                "barrel_end": o4 + part * direction, "rod_start": o5 - part * direction},
        boom_axes=np.swapaxes(links.rotation[:, BOOM], -1, -2),
        turntable_axes=np.swapaxes(links.rotation[:, TURNTABLE], -1, -2),
        picks=res.picks.position,
        speed=res["speed"],
        rings=np.stack([circles[:, 0], circles[:, 2]], axis=-1),
        turntable_radius=TURNTABLE_RADIUS * machine.geometry.l_Z,
    )
