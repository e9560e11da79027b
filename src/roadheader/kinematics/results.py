"""What the kinematics give: the motion of the pick tips (the result type every backend and reader shares)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PickMotion:
    """Pick tips in the inertial frame: ``position`` (mm), ``velocity`` (mm/s),
    ``acceleration`` (mm/s^2), each ``(n_states, n_picks, 3)``."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
