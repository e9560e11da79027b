"""A machine's derived constants, computed once (:class:`Model`), and preallocated buffers for its states
(:class:`Data`): the 1 kHz path, after Pinocchio's ``algo(model, data, q, v, a)``.

    model = rh.Model(machine)                 # once: loop constants, packed arrays for the kernel
    data = model.create_data(n_states=1)      # once: the state and result buffers
    data.states[:, 0] = q                     # each cycle: 12 values in STATE_ORDER (rad, mm, s)
    rh.forward_kinematics(model, data)        # fills data.position, .velocity, .acceleration, .loop, .links

:func:`~roadheader.kinematics.forward.forward_kinematics` (in :mod:`~roadheader.kinematics.forward`, which
imports this module, never the other way) runs the kernel on these buffers.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..model.machine import Machine
from ..model.values import cached, frozen
from . import kernel
from .chain import LinkMotion
from .reference import PickMotion


class Model:
    """The kinematic constants of ``machine`` (read-only): ``geo``, the kernel's packed geometry and limits
    (:func:`~roadheader.kinematics.kernel.pack`), and ``r1`` ``(n_picks, 3)`` float64 C-contiguous.

    :func:`model_of` keeps one model per machine object, so the library builds it once however often a
    machine is evaluated.
    """

    __slots__ = ("machine", "geo", "r1", "r1_flat", "state_range")

    def __init__(self, machine: Machine):
        if not isinstance(machine, Machine):
            raise InputError(f"Model needs a Machine, got {type(machine).__name__}", key="machine")
        lim = machine.limits
        limits = np.array([lim.l_Y or (-np.inf, np.inf), lim.l_S or (-np.inf, np.inf),
                           lim.slew_angle(machine.geometry.pinion_radius) or (-np.inf, np.inf)], dtype=float)
        self.machine = machine
        self.geo = frozen(kernel.pack(machine.geometry, limits))
        self.r1 = frozen(machine.r1)
        self.r1_flat = self.r1.reshape(-1)
        # Per state row (STATE_ORDER), the values that pass every check: the physical bounds and [limits].
        # Two versions: the slew given as theta1, and as H (whose bounds are the length's, over rho).
        lo, hi = -kernel.STATE_BOUNDS.copy(), kernel.STATE_BOUNDS.copy()
        for row, (a, b) in zip((3, 6, 0), limits):
            lo[row], hi[row] = max(lo[row], a), min(hi[row], b)
        rack_lo, rack_hi = lo.copy(), hi.copy()
        rack_lo[:3] = np.maximum(lo[:3], -kernel.STATE_BOUNDS[3:6] / machine.geometry.pinion_radius)
        rack_hi[:3] = np.minimum(hi[:3], kernel.STATE_BOUNDS[3:6] / machine.geometry.pinion_radius)
        self.state_range = {"theta1": (frozen(lo[:, None]), frozen(hi[:, None])),
                            "H": (frozen(rack_lo[:, None]), frozen(rack_hi[:, None]))}

    @property
    def n_picks(self) -> int:
        return self.r1.shape[0]

    def create_data(self, n_states: int = 1) -> Data:
        """Buffers for ``n_states`` states of this model."""
        return Data(self, n_states)


def model_of(machine: Machine) -> Model:
    """The :class:`Model` of ``machine``, built on first use and kept on the (immutable) machine."""
    return cached(machine, "model", Model)


class Data:
    """Buffers for n states of one :class:`Model` (float64, C-contiguous, reused call after call).

    ``states`` ``(12, n)`` in :data:`~roadheader.kinematics.forward.STATE_ORDER` (write the inputs here);
    after :func:`~roadheader.kinematics.forward.forward_kinematics`: ``position``, ``velocity``, ``acceleration`` ``(n, n_picks, 3)``
    (inertial, mm, mm/s, mm/s^2), ``links`` ``(n, 6, 24)`` (packed, see :mod:`~roadheader.kinematics.kernel`;
    :attr:`link_motion` views it), ``loop`` ``(9, n)`` and ``flags`` ``(n,)``.
    """

    __slots__ = ("model", "n_states", "states", "position", "velocity", "acceleration", "links", "loop", "flags",
                 "flat_picks")

    def __init__(self, model: Model, n_states: int = 1):
        from .. import checks

        if not isinstance(model, Model):
            raise InputError(f"Data needs a Model, got {type(model).__name__}", key="model")
        n = checks.integer(n_states, "n_states", lo=1, hi=1 << 31)
        p = model.n_picks
        self.model, self.n_states = model, n
        self.states = np.zeros((12, n))
        self.position, self.velocity, self.acceleration = (np.empty((n, p, 3)) for _ in range(3))
        self.links = np.empty((n, 6, kernel.LINK_SIZE))
        self.loop = np.empty((kernel.LOOP_ROWS, n))
        self.flags = np.empty(n, dtype=np.int8)
        self.flat_picks = tuple(a.reshape(-1) for a in (self.position, self.velocity, self.acceleration))

    @property
    def picks(self) -> PickMotion:
        return PickMotion(self.position, self.velocity, self.acceleration)

    @property
    def link_motion(self) -> LinkMotion:
        return unpack_links(self.links)


def unpack_links(links: np.ndarray) -> LinkMotion:
    """Views of a packed ``(n, 6, 24)`` link array as a :class:`~roadheader.kinematics.chain.LinkMotion`."""
    n = links.shape[0]
    return LinkMotion(links[..., kernel.ORIGIN], links[..., kernel.ROTATION].reshape(n, 6, 3, 3),
                      links[..., kernel.OMEGA], links[..., kernel.ALPHA], links[..., kernel.VELOCITY],
                      links[..., kernel.ACCELERATION], packed=links)
