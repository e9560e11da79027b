"""Forward kinematics of a whole machine: actuator states in, boom, cylinder and pick motion out.

The flow is the paper's Table 1: loop closure (theta2, theta4), then rates,
then accelerations, then every pick.  Once the assembly branch is fixed (by the
machine's ``theta2_guess``) every state is independent, so all states and all
picks are evaluated as arrays in one pass.

State names are the CSV column names of ``roadheader fk``:

- slew, one of: ``theta1, omega1, alpha1`` (rad, rad/s, rad/s^2) or ``H, H_dot, H_ddot`` (mm, mm/s, mm/s^2)
- lift cylinder: ``l_Y, l_Y_dot, l_Y_ddot`` (mm, mm/s, mm/s^2)
- slip sleeve: ``l_S, l_S_dot, l_S_ddot`` (mm, mm/s, mm/s^2)
- cutting head: ``theta3, omega3, alpha3`` (rad, rad/s, rad/s^2)

``l_Y``, ``l_S`` and ``theta1`` or ``H`` are required; absent rates are 0 and an
absent ``theta3`` is 0.  The rack drives the slew through the pinion of radius
rho: ``theta1 = H / rho`` (and likewise for the rates).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np

from . import kernel
from .errors import InputError, LimitError, NonFiniteError, flag_rows, settle
from .loop import LoopState, Solver, b1_ratio, singular_error, solve_loop, unreachable_error
from .machine import Machine
from .picks import PickMotion, pick_motion
from .rotations import wrap_angle

SLEW_ANGLE = ("theta1", "omega1", "alpha1")
SLEW_RACK = ("H", "H_dot", "H_ddot")
LIFT = ("l_Y", "l_Y_dot", "l_Y_ddot")
SLEEVE = ("l_S", "l_S_dot", "l_S_ddot")
HEAD = ("theta3", "omega3", "alpha3")
#: Every name :func:`forward` accepts.
STATE_NAMES = SLEW_ANGLE + SLEW_RACK + LIFT + SLEEVE + HEAD
#: Derived per-state and per-pick columns, in output order (units: rad, rad/s, rad/s^2, mm, mm/s, mm/s^2).
OUTPUT_NAMES = (
    "theta1", "omega1", "alpha1", "theta2", "omega2", "alpha2", "theta4", "omega4", "alpha4",
    "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az",
)

Errors = Literal["raise", "nan"]


#: Row order of :attr:`States.values` (and of the compiled kernel's state array).
STATE_ORDER = SLEW_ANGLE + LIFT + SLEEVE + HEAD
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

    @property
    def n_states(self) -> int:
        return self.values.shape[1]


for _name, _i in _ROW.items():
    setattr(States, _name, property(lambda self, i=_i: self.values[i], doc=f"row {_i}: {_name}"))


def make_states(machine: Machine, columns: Mapping[str, object]) -> States:
    """Normalize a mapping of state names to 1-D arrays (or scalars) into :class:`States`.

    Raises :class:`InputError` for unknown names, missing required ones, both slew
    forms at once, or arrays of different lengths.
    """
    keys = columns.keys()
    if not keys <= _NAME_SET:
        unknown = sorted(set(keys) - _NAME_SET)
        raise InputError(f"unknown state name(s) {', '.join(unknown)}; valid: {', '.join(STATE_NAMES)}")
    rack = not keys.isdisjoint(SLEW_RACK)
    if rack and not keys.isdisjoint(SLEW_ANGLE):
        angle, racks = [k for k in SLEW_ANGLE if k in keys], [k for k in SLEW_RACK if k in keys]
        raise InputError(f"slew given both as {', '.join(angle)} and as {', '.join(racks)}; "
                         "give the slew as theta1 (rad) or as H (mm), not both")
    slew = SLEW_RACK if rack else SLEW_ANGLE
    if "l_Y" not in keys or "l_S" not in keys or slew[0] not in keys:
        missing = [k for k in ("l_Y", "l_S", slew[0]) if k not in keys]
        raise InputError(f"missing required state(s)/column(s) {', '.join(missing)}: need l_Y, l_S and theta1 or H")
    given, n, dtype = [], 1, np.float64
    for k, v in columns.items():
        # Float arrays keep their dtype (np.longdouble for the finite-difference checks).
        a = v if type(v) is np.ndarray and v.dtype.kind == "f" else np.asarray(v, dtype=np.float64)
        if a.ndim > 1:
            raise InputError(f"state {k} has shape {a.shape}; give a 1-D array (n_states,) or a scalar")
        if a.ndim == 1 and a.shape[0] != n:
            if n != 1 and a.shape[0] != 1:
                lengths = sorted({np.shape(x)[0] for x in columns.values() if np.ndim(x) == 1})
                raise InputError(f"state arrays have different lengths {lengths}; all must be (n_states,)")
            n = max(n, a.shape[0])
        if a.dtype != dtype:
            dtype = np.result_type(dtype, a.dtype)
        given.append((_INPUT_ROW[k], a))
    values = np.zeros((len(STATE_ORDER), n), dtype=dtype)
    for row, a in given:
        values[row] = a
    if rack:
        values[:3] /= machine.geometry.pinion_radius
    return States(values, slew_input=slew[0])


@dataclass(frozen=True)
class ForwardResult:
    """Forward kinematics of n states and p picks.

    ``res["theta2"]`` etc. are ``(n_states,)``; ``res["x"]``, ``res["vx"]``,
    ``res["ax"]``, ``res["speed"]`` are ``(n_states, n_picks)`` in the inertial
    frame (mm, mm/s, mm/s^2).  theta1 (from H or as given), theta2 and theta4 are
    reported in (-pi, pi].  ``bad`` marks the states that had a row-level problem
    (only with ``errors="nan"``); ``issues`` holds ``(mask, first_error)`` per kind.
    """

    pick_names: tuple[str, ...]
    states: States
    loop: LoopState
    picks: PickMotion
    bad: np.ndarray
    issues: tuple = ()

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
        if len(name) in (1, 2) and name[-1] in "xyz" and name[:-1] in vectors:
            return vectors[name[:-1]][..., "xyz".index(name[-1])]
        raise KeyError(f"{name!r}; valid: {', '.join(OUTPUT_NAMES + ('speed',))}")

    def keys(self) -> tuple[str, ...]:
        return OUTPUT_NAMES + ("speed",)

    @property
    def n_states(self) -> int:
        return self.states.n_states


def _check_states(machine: Machine, s: States, issues: list) -> States:
    """Flag non-finite values and strokes outside ``[limits]``; the offending values become NaN."""
    values = s.values
    finite = np.isfinite(values)
    lim = machine.limits
    if finite.all() and lim.empty:
        return s
    shown_names = SLEW_RACK + STATE_ORDER[3:] if s.slew_input == "H" else STATE_ORDER
    blanked = None
    for row in np.flatnonzero(~finite.all(axis=1)):
        flag_rows(~finite[row], lambda i, k=shown_names[row]: NonFiniteError(
            f"{k} is empty, NaN or infinite; give a finite number", index=i, key=k), issues)
        blanked = values.copy() if blanked is None else blanked
        blanked[row, ~finite[row]] = np.nan  # an infinity propagates as NaN, like a missing value
    rho = machine.geometry.pinion_radius
    # (state row, limit key, interval, factor from the state to the limit's quantity, unit); H = rho theta1.
    checks = [(3, "l_Y", lim.l_Y, 1.0, "mm"), (6, "l_S", lim.l_S, 1.0, "mm"),
              (0, "H", lim.H, rho, "mm"), (0, "theta1", lim.theta1, 1.0, "rad")]
    for row, key, interval, factor, unit in checks:
        if interval is None:
            continue
        shown = values[row] * factor
        outside = (shown < interval[0]) | (shown > interval[1])
        flag_rows(outside, lambda i, key=key, shown=shown, interval=interval, unit=unit: LimitError(
            f"{key} = {shown[i]:.10g} {unit} is outside the machine's limits.{key} = "
            f"[{interval[0]:.10g}, {interval[1]:.10g}] {unit}", index=i, key=key), issues)
        if outside.any():
            blanked = values.copy() if blanked is None else blanked
            blanked[row, outside] = np.nan
    return s if blanked is None else States(blanked, s.slew_input)


BACKENDS = ("compiled", "numpy")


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
    """Boom, cylinder and pick kinematics for every state and every pick of ``machine``.

    ``states``: a mapping of state names (module table) to ``(n_states,)`` arrays or
    scalars, or a :class:`States`.  ``solver``: ``"closed-form"`` or ``"newton"``
    for the loop.  ``errors="raise"`` raises the first row-level error
    (:class:`~roadheader.errors.NonFiniteError`, ``LimitError``, ``UnreachableError``,
    ``SingularPoseError``, ``ConvergenceError``) with its ``index``; ``errors="nan"``
    gives NaN in the quantities of those rows that depend on the bad value and
    records them in ``result.bad`` / ``result.issues``.

    ``backend``: ``"compiled"`` (the numba kernel of :mod:`~roadheader.kernel`,
    float64) or ``"numpy"`` (the readable reference of :mod:`~roadheader.loop` and
    :mod:`~roadheader.picks`, which also runs in ``np.longdouble``).  ``threads``:
    threads for the compiled kernel.  ``out``: a :class:`~roadheader.picks.PickMotion`
    of float64 ``(n_states, n_picks, 3)`` arrays to write the pick motion into
    (compiled backend), so that chunked runs reuse their buffers.
    """
    if errors not in ("raise", "nan"):
        raise InputError(f"errors={errors!r}; valid: 'raise', 'nan'")
    if backend not in BACKENDS:
        raise InputError(f"backend={backend!r}; valid: {', '.join(BACKENDS)}")
    s = states if type(states) is States else make_states(machine, states)
    # Problems are always collected, so that "raise" reports the earliest bad row of any kind.
    issues: list = []
    s = _check_states(machine, s, issues)
    if backend == "numpy":
        lp = solve_loop(machine.geometry, s.l_Y, s.l_Y_dot, s.l_Y_ddot, solver=solver, issues=issues)
        pm = pick_motion(
            machine.geometry, machine.r1,
            theta1=s.theta1, omega1=s.omega1, alpha1=s.alpha1,
            theta2=lp.theta2, omega2=lp.omega2, alpha2=lp.alpha2,
            theta3=s.theta3, omega3=s.omega3, alpha3=s.alpha3,
            l_S=s.l_S, l_S_dot=s.l_S_dot, l_S_ddot=s.l_S_ddot,
        )
    else:
        lp, pm = _compiled(machine, s, solver, threads, out, issues)
    bad = settle(issues, errors, s.n_states)
    return ForwardResult(pick_names=machine.pick_names, states=s, loop=lp, picks=pm, bad=bad, issues=tuple(issues))


def _compiled(machine: Machine, s: States, solver: Solver, threads: int, out: PickMotion | None,
              issues: list) -> tuple[LoopState, PickMotion]:
    g = machine.geometry
    n, p = s.n_states, machine.n_picks
    values = np.ascontiguousarray(s.values, dtype=np.float64)
    theta2 = None
    if solver != "closed-form":
        theta2 = solve_loop(g, s.l_Y, solver=solver, issues=issues).theta2  # Newton in NumPy; the rest compiled
    if out is None:
        out = PickMotion(np.empty((n, p, 3)), np.empty((n, p, 3)), np.empty((n, p, 3)))
    loop = np.empty((7, n))
    flags = np.empty(n, dtype=np.int8)
    flagged = kernel.run(g.packed, values, machine.r1, theta2, threads, out.position, out.velocity,
                         out.acceleration, loop, flags)
    if flagged:
        c, l_Y = g.loop, s.l_Y
        flag_rows(flags == kernel.UNREACHABLE, lambda i: unreachable_error(c, l_Y, i), issues)
        flag_rows(flags == kernel.SINGULAR, lambda i: singular_error(c, l_Y, i, b1_ratio(g, loop[0, i])), issues)
    return LoopState(*loop), out

