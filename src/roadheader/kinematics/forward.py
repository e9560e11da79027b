"""Forward kinematics of a whole machine: actuator states in; loop, links and picks out.

The flow is the paper's Table 1: loop closure (theta2, theta4), then rates,
then accelerations, then every pick.  Once the assembly branch is fixed (by the
machine's ``theta2_guess``) every state is independent, so all states and all
picks are evaluated as arrays in one pass.

State names (the CSV column names of ``roadheader fk``):

- slew, one of: ``theta1, omega1, alpha1`` (rad, rad/s, rad/s^2) or ``H, H_dot, H_ddot`` (mm, mm/s, mm/s^2)
- lift cylinder: ``l_Y, l_Y_dot, l_Y_ddot`` (mm, mm/s, mm/s^2)
- slip sleeve: ``l_S, l_S_dot, l_S_ddot`` (mm, mm/s, mm/s^2)
- cutting head: ``theta3, omega3, alpha3`` (rad, rad/s, rad/s^2)

``l_Y``, ``l_S`` and ``theta1`` or ``H`` are required; absent rates are 0 and an
absent ``theta3`` is 0.  The rack drives the slew through the pinion of radius
rho: ``theta1 = H / rho`` (and likewise for the rates).

Three backends compute the same quantities: ``"compiled"`` (the numba kernel), ``"numpy"`` (the chain of
:mod:`~roadheader.kinematics.chain` in NumPy, which also runs in ``np.longdouble``) and ``"paper"`` (the
paper's own m1..m4, n5..n12 terms, :mod:`~roadheader.kinematics.reference`: an independent derivation, pick
motion only).  :func:`forward_kinematics` is the 1 kHz path: the compiled kernel on the preallocated buffers of
:mod:`~roadheader.kinematics.model`, diagnosed by :func:`forward` only when the kernel flags a state.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .. import checks
from ..errors import InputError, LimitError, NonFiniteError, OutOfBoundsError, RoadheaderError, flag_rows, settle
from ..model.machine import Machine
from ..model.rotations import wrap_angle
from . import kernel
from .chain import HEAD, LinkMotion, link_motion
from .layout import BODIES, L_Y, LINK, LOOP
from .loop import (
    SOLVERS, LoopState, Solver, loop_state, singular_error, singular_ratio, theta2_newton, unreachable_error,
)
from .model import Data, Model, model_of, unpack_links
from .reference import pick_motion
from .results import PickMotion

SLEW_ANGLE = ("theta1", "omega1", "alpha1")
SLEW_RACK = ("H", "H_dot", "H_ddot")
LIFT = ("l_Y", "l_Y_dot", "l_Y_ddot")
SLEEVE = ("l_S", "l_S_dot", "l_S_ddot")
HEAD_STATES = ("theta3", "omega3", "alpha3")
#: Every name :func:`forward` accepts.
STATE_NAMES = SLEW_ANGLE + SLEW_RACK + LIFT + SLEEVE + HEAD_STATES
#: Derived per-state and per-pick columns, in output order (units: rad, rad/s, rad/s^2, mm, mm/s, mm/s^2).
OUTPUT_NAMES = (
    "theta1", "omega1", "alpha1", "theta2", "omega2", "alpha2", "theta4", "omega4", "alpha4",
    "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az",
)
#: Units of every state name and output column.
UNITS = {
    "theta1": "rad", "omega1": "rad/s", "alpha1": "rad/s^2", "H": "mm", "H_dot": "mm/s", "H_ddot": "mm/s^2",
    "l_Y": "mm", "l_Y_dot": "mm/s", "l_Y_ddot": "mm/s^2", "l_S": "mm", "l_S_dot": "mm/s", "l_S_ddot": "mm/s^2",
    "theta3": "rad", "omega3": "rad/s", "alpha3": "rad/s^2", "theta2": "rad", "omega2": "rad/s",
    "alpha2": "rad/s^2", "theta4": "rad", "omega4": "rad/s", "alpha4": "rad/s^2", "x": "mm", "y": "mm", "z": "mm",
    "vx": "mm/s", "vy": "mm/s", "vz": "mm/s", "ax": "mm/s^2", "ay": "mm/s^2", "az": "mm/s^2", "speed": "mm/s",
}

Errors = Literal["raise", "nan"]
ERRORS = ("raise", "nan")
BACKENDS = ("compiled", "numpy", "paper")

#: Row order of :attr:`States.values` (and of the compiled kernel's state array).
STATE_ORDER = SLEW_ANGLE + LIFT + SLEEVE + HEAD_STATES
_ROW = {name: i for i, name in enumerate(STATE_ORDER)}
#: The row each input name fills (the rack's H, H_dot, H_ddot fill the slew rows, divided by rho after).
_INPUT_ROW = {**_ROW, **{name: i for i, name in enumerate(SLEW_RACK)}}
_NAME_SET = frozenset(STATE_NAMES)


@dataclass(frozen=True)
class States:
    """Actuator states of n time instants: ``values`` ``(12, n_states)``, rows in :data:`STATE_ORDER`.

    Each state is also an attribute (``states.l_Y`` is row 3, ``(n_states,)``), in
    the units of the module table.  The slew is held as theta1 (rad);
    ``slew_input`` says whether it was given as ``"theta1"`` or as rack
    displacement ``"H"`` (then theta1 = H / rho).
    """

    values: np.ndarray
    slew_input: str = "theta1"

    def __post_init__(self):
        v = self.values
        if not (isinstance(v, np.ndarray) and v.dtype.kind == "f" and v.ndim == 2 and v.shape[0] == len(STATE_ORDER)
                and v.shape[1] >= 1):
            what = f"{v.dtype} {v.shape}" if isinstance(v, np.ndarray) else type(v).__name__
            raise InputError(f"States.values is {what}; need a float array of shape ({len(STATE_ORDER)}, n_states) "
                             f"with rows {', '.join(STATE_ORDER)} (make_states builds one from columns)", key="states")
        if self.slew_input not in ("theta1", "H"):
            raise InputError(f"States.slew_input = {self.slew_input!r}; valid: theta1, H", key="states")

    @property
    def n_states(self) -> int:
        return self.values.shape[1]

    def given(self, pinion_radius: float) -> dict[str, np.ndarray]:
        """The states by the names they were given in (H, H_dot, H_ddot for a rack slew)."""
        out = dict(zip(STATE_ORDER, self.values))
        if self.slew_input == "H":
            for angle, rack in zip(SLEW_ANGLE, SLEW_RACK):
                out[rack] = out.pop(angle) * pinion_radius
        return out


for _name, _i in _ROW.items():
    setattr(States, _name, property(lambda self, i=_i: self.values[i], doc=f"row {_i}: {_name}"))


def make_states(machine: Machine, columns: Mapping[str, object]) -> States:
    """Normalize a mapping of state names to 1-D arrays (or scalars) into :class:`States`.

    Raises :class:`InputError` naming the argument for unknown names, missing required ones, both slew
    forms at once, values that are not real numbers, 2-D arrays, empty arrays or arrays of different lengths.
    """
    if not isinstance(columns, Mapping):
        raise InputError(f"states must be a mapping of state names to arrays, got {type(columns).__name__}",
                         key="states")
    keys = columns.keys()
    if not keys <= _NAME_SET:
        unknown = sorted(map(str, set(keys) - _NAME_SET))
        raise InputError(f"unknown state name(s) {', '.join(unknown)}; valid: {', '.join(STATE_NAMES)}",
                         key="states")
    rack = not keys.isdisjoint(SLEW_RACK)
    if rack and not keys.isdisjoint(SLEW_ANGLE):
        angle, racks = [k for k in SLEW_ANGLE if k in keys], [k for k in SLEW_RACK if k in keys]
        raise InputError(f"slew given both as {', '.join(angle)} and as {', '.join(racks)}; "
                         "give the slew as theta1 (rad) or as H (mm), not both", key="states")
    slew = SLEW_RACK if rack else SLEW_ANGLE
    missing = [k for k in ("l_Y", "l_S", slew[0]) if k not in keys]
    if missing:
        raise InputError(f"missing required state(s)/column(s) {', '.join(missing)}: need l_Y, l_S and theta1 or H",
                         key="states")
    # Float arrays keep their dtype (np.longdouble for the finite-difference checks).
    given = [(k, checks.real_array(v, k, ndim=(0, 1), keep_float_dtype=True)) for k, v in columns.items()]
    lengths = {a.shape[0] for _, a in given if a.ndim == 1}
    if 0 in lengths:
        raise InputError("the states are empty arrays; give at least one state", key="states")
    if len(lengths - {1}) > 1:
        raise InputError(f"state arrays have different lengths {sorted(lengths)}; all must be (n_states,) "
                         "(or length 1 or scalars)", key="states")
    n = max(lengths, default=1)
    dtype = np.result_type(np.float64, *(a.dtype for _, a in given))
    values = np.zeros((len(STATE_ORDER), n), dtype=dtype)
    for k, a in given:
        values[_INPUT_ROW[k]] = a
    if rack:
        values[:3] /= machine.geometry.pinion_radius
    return States(values, slew_input=slew[0])


@dataclass(frozen=True)
class ForwardResult:
    """Forward kinematics of n states and p picks.

    ``res["theta2"]`` etc. are ``(n_states,)``; ``res["x"]``, ``res["vx"]``,
    ``res["ax"]``, ``res["speed"]`` are ``(n_states, n_picks)`` in the inertial
    frame (mm, mm/s, mm/s^2).  theta1 (from H or as given), theta2 and theta4 are
    reported in (-pi, pi].  ``links`` is the motion of the six bodies
    (:class:`~roadheader.kinematics.chain.LinkMotion`; None for the ``"paper"``
    backend).  ``bad`` marks the states that had a row-level problem (only with
    ``errors="nan"``); ``issues`` holds ``(mask, first_error)`` per kind.
    """

    pick_names: tuple[str, ...]
    states: States
    loop: LoopState
    picks: PickMotion
    bad: np.ndarray
    issues: tuple = ()
    links: LinkMotion | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        s, lp, pk = self.states, self.loop, self.picks
        if name == "theta1":
            return wrap_angle(s.theta1)
        if name in ("omega1", "alpha1"):
            return getattr(s, name)
        if name in ("theta2", "omega2", "alpha2", "theta4", "omega4", "alpha4"):
            return getattr(lp, name)
        if name == "speed":
            return np.linalg.norm(pk.velocity, axis=-1)
        vectors = {"": pk.position, "v": pk.velocity, "a": pk.acceleration}
        if isinstance(name, str) and len(name) in (1, 2) and name[-1] in "xyz" and name[:-1] in vectors:
            return vectors[name[:-1]][..., "xyz".index(name[-1])]
        raise KeyError(f"{name!r}; valid: {', '.join(OUTPUT_NAMES + ('speed',))}")

    def keys(self) -> tuple[str, ...]:
        return OUTPUT_NAMES + ("speed",)

    @property
    def n_states(self) -> int:
        return self.states.n_states


#: Bound per state name (mm, rad, per s, per s^2): the rack's H by length, its angle rows follow.
_BOUND = dict(zip(STATE_ORDER, kernel.STATE_BOUNDS))
_BOUND.update(dict(zip(SLEW_RACK, kernel.STATE_BOUNDS[L_Y:L_Y + 3])))


def _check_states(machine: Machine, s: States, issues: list) -> States:
    """Flag non-finite values, values beyond the physical bounds and strokes outside ``[limits]``; the offending
    values become NaN, so that exactly the quantities that depend on them are NaN."""
    values = s.values
    lo, hi = model_of(machine).state_range[s.slew_input]
    if ((values >= lo) & (values <= hi)).all():  # NaN fails both
        return s
    rho = machine.geometry.pinion_radius
    names = SLEW_RACK + STATE_ORDER[3:] if s.slew_input == "H" else STATE_ORDER
    shown = values.copy()
    if s.slew_input == "H":
        shown[:3] *= rho
    bounds = np.array([_BOUND[k] for k in names])[:, None]
    finite = np.isfinite(values)
    within = np.abs(shown) <= bounds
    lim = machine.limits
    blanked = values.copy()
    for row in np.flatnonzero(~finite.all(axis=1)):
        flag_rows(~finite[row], lambda i, k=names[row]: NonFiniteError(
            f"{k} is empty, NaN or infinite; give a finite number", index=i, key=k), issues)
    for row in np.flatnonzero(~(within | ~finite).all(axis=1)):
        beyond = finite[row] & ~within[row]
        flag_rows(beyond, lambda i, k=names[row], b=bounds[row, 0], r=row: OutOfBoundsError(
            f"{k} = {shown[r, i]:.6g} {UNITS[k]} is beyond any machine's (|{k}| <= {b:g} {UNITS[k]})",
            index=i, key=k), issues)
    blanked[~(finite & within)] = np.nan  # an infinity propagates as NaN, like a missing value
    # (state row, limit key, interval, factor from the state to the limit's quantity, unit); H = rho theta1.
    checks_ = [(3, "l_Y", lim.l_Y, 1.0, "mm"), (6, "l_S", lim.l_S, 1.0, "mm"),
               (0, "H", lim.H, rho, "mm"), (0, "theta1", lim.theta1, 1.0, "rad")]
    for row, key, interval, factor, unit in checks_:
        if interval is None:
            continue
        value = values[row] * factor
        outside = (value < interval[0]) | (value > interval[1])
        flag_rows(outside, lambda i, key=key, value=value, interval=interval, unit=unit: LimitError(
            f"{key} = {value[i]:.10g} {unit} is outside the machine's limits.{key} = "
            f"[{interval[0]:.10g}, {interval[1]:.10g}] {unit}", index=i, key=key), issues)
        blanked[row, outside] = np.nan
    return States(blanked, s.slew_input)


def _check_out(out, n: int, p: int) -> None:
    if not isinstance(out, PickMotion):
        raise InputError(f"out must be a PickMotion of three (n_states, n_picks, 3) float64 arrays, got "
                         f"{type(out).__name__}", key="out")
    for k in ("position", "velocity", "acceleration"):
        a = getattr(out, k)
        if not (isinstance(a, np.ndarray) and a.dtype == np.float64 and a.shape == (n, p, 3)
                and a.flags.c_contiguous and a.flags.writeable):
            what = f"{a.dtype} {a.shape}" if isinstance(a, np.ndarray) else type(a).__name__
            raise InputError(f"out.{k} is {what}; need a writeable C-contiguous float64 array of shape "
                             f"({n}, {p}, 3) for {n} states x {p} picks", key="out")


def forward(
    machine: Machine,
    states: Mapping[str, object] | States,
    *,
    solver: Solver = "closed-form",
    errors: Errors = "raise",
    backend: str = "compiled",
    threads: int = 1,
    out: PickMotion | None = None,
) -> ForwardResult:
    """Loop, link and pick kinematics for every state and every pick of ``machine``.

    ``states``: a mapping of state names (module table) to ``(n_states,)`` arrays or
    scalars, or a :class:`States`.  ``solver``: ``"closed-form"`` or ``"newton"``
    for the loop.  ``errors="raise"`` raises the first row-level error
    (:class:`~roadheader.errors.NonFiniteError`, ``OutOfBoundsError``, ``LimitError``,
    ``UnreachableError``, ``SingularPoseError``, ``ConvergenceError``) with its ``index``;
    ``errors="nan"`` gives NaN in the quantities of those rows that depend on the bad
    value and records them in ``result.bad`` / ``result.issues``.

    ``backend``: ``"compiled"``, ``"numpy"`` or ``"paper"`` (module docstring).
    ``threads``: threads for the compiled kernel (at most :func:`~roadheader.kinematics.kernel.available_threads`
    are used).  ``out``: a :class:`~roadheader.kinematics.results.PickMotion` of writeable C-contiguous float64
    ``(n_states, n_picks, 3)`` arrays to write the pick motion into (compiled backend), so that chunked runs
    reuse their buffers; anything else is an :class:`InputError`.
    """
    if not isinstance(machine, Machine):
        raise InputError(f"machine must be a Machine, got {type(machine).__name__}", key="machine")
    checks.choice(errors, "errors", ERRORS)
    checks.choice(backend, "backend", BACKENDS)
    checks.choice(solver, "solver", SOLVERS)
    threads = checks.integer(threads, "threads", lo=1)
    s = states if type(states) is States else make_states(machine, states)
    if out is not None:
        if backend != "compiled":
            raise InputError(f"out= buffers are filled by the compiled backend, not {backend!r}", key="out")
        _check_out(out, s.n_states, machine.n_picks)
    # Problems are always collected, so that "raise" reports the earliest bad row of any kind.
    issues: list = []
    s = _check_states(machine, s, issues)
    links = None
    if backend == "compiled":
        lp, pm, links = _compiled(machine, s, solver, threads, out, issues)
    else:
        lp = loop_state(machine.geometry, s.l_Y, s.l_Y_dot, s.l_Y_ddot, solver=solver, issues=issues)
        if backend == "numpy":
            links = link_motion(machine.geometry, theta1=s.theta1, omega1=s.omega1, alpha1=s.alpha1,
                                theta2=lp.theta2, omega2=lp.omega2, alpha2=lp.alpha2, l_S=s.l_S, l_S_dot=s.l_S_dot,
                                l_S_ddot=s.l_S_ddot, theta3=s.theta3, omega3=s.omega3, alpha3=s.alpha3,
                                theta4=lp.theta4, omega4=lp.omega4, alpha4=lp.alpha4, l_Y=s.l_Y, l_Y_dot=s.l_Y_dot,
                                l_Y_ddot=s.l_Y_ddot)
            pm = PickMotion(*links.points(HEAD, machine.r1))
        else:
            pm = pick_motion(machine.geometry, machine.r1, theta1=s.theta1, omega1=s.omega1, alpha1=s.alpha1,
                             theta2=lp.theta2, omega2=lp.omega2, alpha2=lp.alpha2, theta3=s.theta3, omega3=s.omega3,
                             alpha3=s.alpha3, l_S=s.l_S, l_S_dot=s.l_S_dot, l_S_ddot=s.l_S_ddot)
    bad = settle(issues, errors, s.n_states)
    return ForwardResult(pick_names=machine.pick_names, states=s, loop=lp, picks=pm, bad=bad, issues=tuple(issues),
                         links=links)


def _compiled(machine: Machine, s: States, solver: Solver, threads: int, out: PickMotion | None,
              issues: list) -> tuple[LoopState, PickMotion, LinkMotion]:
    g = machine.geometry
    model = model_of(machine)
    n, p = s.n_states, machine.n_picks
    values = np.ascontiguousarray(s.values, dtype=np.float64)
    theta2 = None
    if solver != "closed-form":
        # Newton in NumPy (in the states' own precision, np.longdouble too); the rest compiled, in float64
        theta2 = np.ascontiguousarray(theta2_newton(g, s.l_Y, issues=issues), dtype=np.float64)
    if out is None:
        out = PickMotion(np.empty((n, p, 3)), np.empty((n, p, 3)), np.empty((n, p, 3)))
    links = np.empty((n, BODIES.size, LINK.size))
    loop = np.empty((LOOP.size, n))
    flags = np.empty(n, dtype=np.int8)
    flagged = kernel.run(model.geo, values, model.r1, theta2, threads, links, out.position, out.velocity,
                         out.acceleration, loop, flags)
    if flagged:
        c, l_Y = g.loop, s.l_Y
        if solver == "closed-form":  # Newton's own pass has reported these already
            flag_rows(flags & kernel.UNREACHABLE, lambda i: unreachable_error(c, l_Y, i), issues)
        flag_rows(flags & kernel.SINGULAR, lambda i: singular_error(c, l_Y, i, singular_ratio(g, l_Y[i])), issues)
    return LoopState(*loop), out, unpack_links(links)


def forward_kinematics(model: Model, data: Data, threads: int = 1) -> Data:
    """Loop, links and picks of the states in ``data.states`` into ``data``'s buffers: the 1 kHz path
    (:mod:`~roadheader.kinematics.model`).

    Nothing is checked in Python on the way in: the kernel itself flags a state that is non-finite, beyond the
    physical bounds, outside ``[limits]``, unreachable or singular, and only then is the state diagnosed (by
    :func:`forward`) and the typed error raised.

    Raises the typed row error of the first bad state (see :func:`~roadheader.kinematics.forward.forward`).
    """
    if type(data) is not Data or data.model is not model:
        raise InputError("forward_kinematics needs a Data made by model.create_data()", key="data")
    if threads == 1:  # the kernel's serial driver on the buffers' own flat views, with no checks in between
        flagged = kernel.forward_serial(*data._serial)
    else:
        geo, states, r1, given, *buffers = data._parallel
        flagged = kernel.run(geo, states, r1, given, checks.integer(threads, "threads", lo=1), *buffers)
    if flagged:
        _diagnose(model, data)
    return data


def _diagnose(model: Model, data: Data) -> None:
    """Raise the error of the first flagged state (the slow, precise path)."""
    forward(model.machine, dict(zip(STATE_ORDER, data._serial[1])), backend="numpy")
    raise RoadheaderError("a state was flagged by the kernel but passes every check; please report this")
