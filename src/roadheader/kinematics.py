"""Forward kinematics of a whole machine: actuator states in, boom, cylinder and pick motion out.

The flow is the paper's Table 1: loop closure (theta2, theta4), then rates,
then accelerations, then every pick.  Once the assembly branch is fixed (by the
machine's ``theta2_guess``) every state is independent, so all states and all
picks are evaluated as arrays in one pass.

State names are the CSV column names of ``roadheader fk``:

=========================  ==============================================  =============
slew (one of)              ``theta1, omega1, alpha1`` or ``H, H_dot, H_ddot``  rad... / mm...
lift cylinder              ``l_Y, l_Y_dot, l_Y_ddot``                       mm, mm/s, mm/s^2
slip sleeve                ``l_S, l_S_dot, l_S_ddot``                       mm, mm/s, mm/s^2
cutting head               ``theta3, omega3, alpha3``                       rad, rad/s, rad/s^2
=========================  ==============================================  =============

``l_Y``, ``l_S`` and ``theta1`` or ``H`` are required; absent rates are 0 and an
absent ``theta3`` is 0.  The rack drives the slew through the pinion of radius
rho: ``theta1 = H / rho`` (and likewise for the rates).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Literal

import numpy as np

from .errors import InputError, LimitError, NonFiniteError, flag_rows
from .loop import LoopState, Solver, solve_loop
from .machine import Machine
from .picks import PickMotion, pick_motion
from .rotations import as_float, wrap_angle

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
UNITS = {
    "t": "s", "H": "mm", "H_dot": "mm/s", "H_ddot": "mm/s^2",
    "l_Y": "mm", "l_Y_dot": "mm/s", "l_Y_ddot": "mm/s^2", "l_S": "mm", "l_S_dot": "mm/s", "l_S_ddot": "mm/s^2",
    **{f"theta{k}": "rad" for k in "1234"}, **{f"omega{k}": "rad/s" for k in "1234"},
    **{f"alpha{k}": "rad/s^2" for k in "1234"},
    "x": "mm", "y": "mm", "z": "mm", "vx": "mm/s", "vy": "mm/s", "vz": "mm/s",
    "ax": "mm/s^2", "ay": "mm/s^2", "az": "mm/s^2", "speed": "mm/s",
}

Errors = Literal["raise", "nan"]


@dataclass(frozen=True)
class States:
    """Actuator states of n time instants, each field ``(n_states,)`` in the units of the module table.

    The slew is held as theta1 (rad); ``slew_input`` says whether it was given as
    ``"theta1"`` or as rack displacement ``"H"`` (then theta1 = H / rho).
    """

    theta1: np.ndarray
    omega1: np.ndarray
    alpha1: np.ndarray
    l_Y: np.ndarray
    l_Y_dot: np.ndarray
    l_Y_ddot: np.ndarray
    l_S: np.ndarray
    l_S_dot: np.ndarray
    l_S_ddot: np.ndarray
    theta3: np.ndarray
    omega3: np.ndarray
    alpha3: np.ndarray
    slew_input: str = "theta1"

    @property
    def n_states(self) -> int:
        return self.l_Y.shape[0]


def make_states(machine: Machine, columns: Mapping[str, object]) -> States:
    """Normalize a mapping of state names to 1-D arrays (or scalars) into :class:`States`.

    Raises :class:`InputError` for unknown names, missing required ones, both slew
    forms at once, or arrays of different lengths.
    """
    unknown = sorted(set(columns) - set(STATE_NAMES))
    if unknown:
        raise InputError(f"unknown state name(s) {', '.join(unknown)}; valid: {', '.join(STATE_NAMES)}")
    angle, rack = [k for k in SLEW_ANGLE if k in columns], [k for k in SLEW_RACK if k in columns]
    if angle and rack:
        raise InputError(f"slew given both as {', '.join(angle)} and as {', '.join(rack)}; "
                         "give the slew as theta1 (rad) or as H (mm), not both")
    slew, first = (SLEW_RACK, "H") if rack else (SLEW_ANGLE, "theta1")
    missing = [k for k in ("l_Y", "l_S", first) if k not in columns]
    if missing:
        raise InputError(f"missing required state(s)/column(s) {', '.join(missing)}: need l_Y, l_S and theta1 or H")
    arrays = {k: as_float(v) for k, v in columns.items()}
    for k, a in arrays.items():
        if a.ndim > 1:
            raise InputError(f"state {k} has shape {a.shape}; give a 1-D array (n_states,) or a scalar")
    lengths = {a.shape[0] for a in arrays.values() if a.ndim == 1}
    if len(lengths) > 1:
        raise InputError(f"state arrays have different lengths {sorted(lengths)}; all must be (n_states,)")
    n = lengths.pop() if lengths else 1
    get = {k: np.broadcast_to(arrays.get(k, 0.0), (n,)) for k in STATE_NAMES}
    rho = machine.geometry.pinion_radius if slew is SLEW_RACK else 1.0
    return States(
        theta1=get[slew[0]] / rho, omega1=get[slew[1]] / rho, alpha1=get[slew[2]] / rho,
        **{k: get[k] for k in LIFT + SLEEVE + HEAD}, slew_input=first,
    )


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
    """Flag non-finite values and strokes outside ``[limits]``; in NaN mode blank the offending values."""
    values = {k: getattr(s, k) for k in ("theta1", "omega1", "alpha1") + LIFT + SLEEVE + HEAD}
    names = dict(zip(SLEW_ANGLE, SLEW_RACK)) if s.slew_input == "H" else {}
    for k, a in values.items():
        shown = names.get(k, k)
        flag_rows(~np.isfinite(a), lambda i, k=shown: NonFiniteError(
            f"{k} is empty, NaN or infinite; give a finite number", index=i, key=k), issues)

    lim, rho = machine.limits, machine.geometry.pinion_radius
    # (state, limit key, interval, factor from the state to the limit's quantity, unit); H = rho theta1.
    checks = [("l_Y", "l_Y", lim.l_Y, 1.0, "mm"), ("l_S", "l_S", lim.l_S, 1.0, "mm"),
              ("theta1", "H", lim.H, rho, "mm"), ("theta1", "theta1", lim.theta1, 1.0, "rad")]
    for k, key, interval, factor, unit in checks:
        if interval is None:
            continue
        shown = values[k] * factor
        outside = (shown < interval[0]) | (shown > interval[1])
        flag_rows(outside, lambda i, key=key, shown=shown, interval=interval, unit=unit: LimitError(
            f"{key} = {shown[i]:.10g} {unit} is outside the machine's limits.{key} = "
            f"[{interval[0]:.10g}, {interval[1]:.10g}] {unit}", index=i, key=key), issues)
        if outside.any():
            values[k] = np.where(outside, np.nan, values[k])
    return States(**values, slew_input=s.slew_input)


def forward(
    machine: Machine,
    states: Mapping[str, object] | States,
    *,
    solver: Solver = "closed-form",
    errors: Errors = "raise",
) -> ForwardResult:
    """Boom, cylinder and pick kinematics for every state and every pick of ``machine``.

    ``states``: a mapping of state names (module table) to ``(n_states,)`` arrays or
    scalars, or a :class:`States`.  ``solver``: ``"closed-form"`` or ``"newton"``
    for the loop.  ``errors="raise"`` raises the first row-level error
    (:class:`~roadheader.errors.NonFiniteError`, ``LimitError``, ``UnreachableError``,
    ``SingularPoseError``, ``ConvergenceError``) with its ``index``; ``errors="nan"``
    gives NaN in the quantities of those rows that depend on the bad value and
    records them in ``result.bad`` / ``result.issues``.
    """
    if errors not in ("raise", "nan"):
        raise InputError(f"errors={errors!r}; valid: 'raise', 'nan'")
    s = states if isinstance(states, States) else make_states(machine, states)
    # Problems are always collected, so that "raise" reports the earliest bad row of any kind.
    issues: list = []
    s = _check_states(machine, s, issues)
    lp = solve_loop(machine.geometry, s.l_Y, s.l_Y_dot, s.l_Y_ddot, solver=solver, issues=issues)
    pm = pick_motion(
        machine.geometry, machine.r1,
        theta1=s.theta1, omega1=s.omega1, alpha1=s.alpha1,
        theta2=lp.theta2, omega2=lp.omega2, alpha2=lp.alpha2,
        theta3=s.theta3, omega3=s.omega3, alpha3=s.alpha3,
        l_S=s.l_S, l_S_dot=s.l_S_dot, l_S_ddot=s.l_S_ddot,
    )
    if issues and errors == "raise":
        raise min((err for _, err in issues), key=lambda err: err.index)
    bad = np.zeros(s.n_states, dtype=bool)
    for mask, _ in issues:
        bad |= mask
    return ForwardResult(pick_names=machine.pick_names, states=s, loop=lp, picks=pm, bad=bad, issues=tuple(issues))


def concatenate(parts: list[ForwardResult]) -> ForwardResult:
    """Join results of consecutive state chunks of one machine along the state axis.

    Only for results without row-level issues (their masks and indices are chunk-relative).
    """
    if any(p.issues for p in parts):
        raise ValueError("concatenate() joins results without row-level issues only")
    def join(objs):
        first = objs[0]
        return type(first)(**{
            f.name: (np.concatenate([getattr(o, f.name) for o in objs]) if isinstance(getattr(first, f.name), np.ndarray)
                     else getattr(first, f.name))
            for f in fields(first)
        })
    return ForwardResult(
        pick_names=parts[0].pick_names, states=join([p.states for p in parts]), loop=join([p.loop for p in parts]),
        picks=join([p.picks for p in parts]), bad=np.concatenate([p.bad for p in parts]),
    )
