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

from .. import checks
from ..errors import InputError
from ..model.machine import Machine
from ..model.values import cached, frozen
from . import kernel
from .chain import LinkMotion
from .layout import BODIES, L_S, L_Y, LINK, LOOP, THETA1
from .results import PickMotion


class Model:
    """The kinematic constants of ``machine`` (read-only): ``geo``, the kernel's packed geometry and limits
    (:func:`~roadheader.kinematics.kernel.pack`), and ``r1`` ``(n_picks, 3)`` float64 C-contiguous.

    :func:`model_of` keeps one model per machine object, so the library builds it once however often a
    machine is evaluated.  Its attributes cannot be replaced (the kernel trusts their shapes).
    """

    __slots__ = ("machine", "geo", "r1", "r1_flat", "state_range")

    def __init__(self, machine: Machine):
        if not isinstance(machine, Machine):
            raise InputError(f"Model needs a Machine, got {type(machine).__name__}", key="machine")
        lim = machine.limits
        limits = np.array([lim.l_Y or (-np.inf, np.inf), lim.l_S or (-np.inf, np.inf),
                           lim.slew_angle(machine.geometry.pinion_radius) or (-np.inf, np.inf)], dtype=float)
        put = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 -- read-only: set once, here
        put("machine", machine)
        put("geo", frozen(kernel.pack(machine.geometry, limits)))
        put("r1", frozen(machine.r1))
        put("r1_flat", self.r1.reshape(-1))
        # Per state row (STATE_ORDER), the values that pass every check: the physical bounds and [limits].
        # Two versions: the slew given as theta1, and as H (whose bounds are the length's, over rho).
        lo, hi = -kernel.STATE_BOUNDS.copy(), kernel.STATE_BOUNDS.copy()
        for row, (a, b) in zip((L_Y, L_S, THETA1), limits):
            lo[row], hi[row] = max(lo[row], a), min(hi[row], b)
        rack_lo, rack_hi = lo.copy(), hi.copy()
        slew, length = slice(THETA1, THETA1 + 3), kernel.STATE_BOUNDS[L_Y:L_Y + 3]  # a stroke's bounds
        rack_lo[slew] = np.maximum(lo[slew], -length / machine.geometry.pinion_radius)
        rack_hi[slew] = np.minimum(hi[slew], length / machine.geometry.pinion_radius)
        put("state_range", {"theta1": (frozen(lo[:, None]), frozen(hi[:, None])),
                            "H": (frozen(rack_lo[:, None]), frozen(rack_hi[:, None]))})

    def __setattr__(self, name, value=None):
        raise InputError(f"Model.{name} cannot be set: a model is fixed when it is made from its machine "
                         "(make another with rh.Model(machine))", key=name)

    __delattr__ = __setattr__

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
    after :func:`~roadheader.kinematics.forward.forward_kinematics`: ``position``, ``velocity``,
    ``acceleration`` ``(n, n_picks, 3)`` (inertial, mm, mm/s, mm/s^2), ``links`` ``(n, 6, 24)`` (packed, see
    :mod:`~roadheader.kinematics.kernel`; :attr:`link_motion` views it), ``loop`` ``(9, n)`` and ``flags``
    ``(n,)``.

    The buffers' shapes and dtypes are fixed here: write into them (``data.states[:, 0] = q``); assigning an
    attribute is an :class:`InputError`.  The kernel reads and writes its own views of the same memory, made
    here, so even an array reshaped in place (``data.states.shape = ...``) cannot make it run out of bounds.
    """

    __slots__ = ("model", "n_states", "states", "position", "velocity", "acceleration", "links", "loop", "flags",
                 "_serial", "_parallel")

    def __init__(self, model: Model, n_states: int = 1):
        if not isinstance(model, Model):
            raise InputError(f"Data needs a Model, got {type(model).__name__}", key="model")
        n = checks.integer(n_states, "n_states", lo=1, hi=1 << 31)
        p = model.n_picks
        put = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 -- read-only: set once, here
        put("model", model)
        put("n_states", n)
        buffers = {"states": np.zeros((12, n)), "position": np.empty((n, p, 3)), "velocity": np.empty((n, p, 3)),
                   "acceleration": np.empty((n, p, 3)), "links": np.empty((n, BODIES.size, LINK.size)),
                   "loop": np.empty((LOOP.size, n)), "flags": np.empty(n, dtype=np.int8)}
        for k, v in buffers.items():
            put(k, v)
        # The kernel's arguments: views of the buffers (and of the model's arrays) that only this object holds.
        geo, states, r1 = model.geo.view(), buffers["states"].view(), model.r1.view()
        links, loop, flags = (buffers[k].view() for k in ("links", "loop", "flags"))
        picks = tuple(buffers[k].view() for k in ("position", "velocity", "acceleration"))
        put("_serial", (geo, states, r1.reshape(-1), states[0], False, links,
                        *(a.reshape(-1) for a in picks), loop, flags))
        put("_parallel", (geo, states, r1, None, links, *picks, loop, flags))

    def __setattr__(self, name, value=None):
        raise InputError(f"Data.{name} cannot be set: its buffers are fixed by model.create_data(); write into "
                         f"them instead (data.states[:, i] = ...)", key=name)

    __delattr__ = __setattr__

    @property
    def picks(self) -> PickMotion:
        return PickMotion(self.position, self.velocity, self.acceleration)

    @property
    def link_motion(self) -> LinkMotion:
        return unpack_links(self.links)


def unpack_links(links: np.ndarray) -> LinkMotion:
    """Views of a packed ``(n, 6, 24)`` link array as a :class:`~roadheader.kinematics.chain.LinkMotion`."""
    return LinkMotion.unpack(links)
