"""The machine description: geometry, picks and stroke limits, and its TOML file format.

A machine file (lengths mm, angles rad; MODEL.md "Geometry parameters")::

    name = "paper-2016"
    [geometry]
    l_Z = 1270.0                  # O1 -> O2 along turntable x
    l_J = 696.0                   # O2 -> O6 along boom x
    r2 = [1360.0, 165.0, 0.0]     # O3 from O7, boom frame
    r3 = [20.0, -510.0, 0.0]      # O5 (rod hinge) from O2, boom frame
    r4 = [-618.0, -461.0, 0.0]    # O4 (base hinge) from O1, turntable frame
    pinion_radius = 1500.0        # rho, H = rho * theta1
    theta2_guess = 0.0            # optional: picks the assembly branch
    [[picks]]
    name = "paper"                # optional
    r1 = [79.0, 591.0, 515.0]     # pick tip from O3, head frame
    [limits]                      # optional, each [min, max]
    l_Y = [1900.0, 2400.0]

:func:`load_machine` accepts such a file or a preset name (``paper-2016``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Annotated

import numpy as np
from pydantic import Field, model_validator

from .config import Strict, read_toml, validate
from .errors import InputError
from .head import CuttingHead, CuttingHeadFile, radial_axes
from .kernel import pack_geometry
from .loop import check_branch, loop_constants, stroke_range

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Interval = Annotated[list[float], Field(min_length=2, max_length=2)]

#: Relative tolerance of the planarity check r3_z == r4_z (MODEL.md: the cylinder moves in a plane normal to z).
PLANE_TOLERANCE = 1e-9


class _GeometryFile(Strict):
    l_Z: float = Field(gt=0, description="O1 -> O2 along turntable x, mm > 0")
    l_J: float = Field(gt=0, description="O2 -> O6 along boom x, mm > 0")
    r2: Vec3 = Field(description="O3 (head centre) from O7 in the boom frame, [x, y, z] mm")
    r3: Vec3 = Field(description="O5 (cylinder rod hinge) from O2 in the boom frame, [x, y, z] mm")
    r4: Vec3 = Field(description="O4 (cylinder base hinge) from O1 in the turntable frame, [x, y, z] mm")
    pinion_radius: float = Field(gt=0, description="slew pinion pitch radius rho (H = rho theta1), mm > 0")
    theta2_guess: float = Field(0.0, description="boom angle (rad) near the assembled pose; selects the branch")

    @model_validator(mode="after")
    def _planar(self):
        r3z, r4z = self.r3[2], self.r4[2]
        scale = max(1.0, abs(r3z), abs(r4z))
        if abs(r3z - r4z) > PLANE_TOLERANCE * scale:
            raise ValueError(
                f"r3_z = {r3z} mm and r4_z = {r4z} mm differ: the lift cylinder must move in a plane normal "
                "to z (MODEL.md), so r3[2] must equal r4[2]"
            )
        return self


class _PickFile(Strict):
    name: str | None = Field(None, min_length=1, description="pick name (default: its 1-based position)")
    r1: Vec3 = Field(description="pick tip from O3 in the head frame, [x, y, z] mm")
    axis: Vec3 | None = Field(None, description="pick axis direction in the head frame (default: radial)")

    @model_validator(mode="after")
    def _axis(self):
        if self.axis is None and self.r1[0] == self.r1[1] == 0:
            raise ValueError("a pick on the head axis has no radial direction: give its axis = [x, y, z]")
        if self.axis is not None and not any(self.axis):
            raise ValueError("axis must be a non-zero vector")
        return self


def _ordered(lo_hi: list[float], key: str) -> tuple[float, float]:
    lo, hi = lo_hi
    if not lo < hi:
        raise ValueError(f"limits.{key} = [{lo}, {hi}] must be [min, max] with min < max")
    return lo, hi


class _LimitsFile(Strict):
    l_Y: Interval | None = Field(None, description="[min, max] lift-cylinder length, mm")
    l_S: Interval | None = Field(None, description="[min, max] slip-sleeve stroke, mm")
    H: Interval | None = Field(None, description="[min, max] slew rack displacement, mm")
    theta1: Interval | None = Field(None, description="[min, max] slew angle, rad")

    @model_validator(mode="after")
    def _check(self):
        for key in ("l_Y", "l_S", "H", "theta1"):
            if getattr(self, key) is not None:
                _ordered(getattr(self, key), key)
        if self.H is not None and self.theta1 is not None:
            raise ValueError("give the slew limit as H (mm) or as theta1 (rad), not both")
        return self


class _MachineFile(Strict):
    name: str = Field(min_length=1, description="machine name")
    geometry: _GeometryFile
    picks: list[_PickFile] = Field([], description="[[picks]] tables with r1 = [x, y, z] mm")
    cutting_head: CuttingHeadFile | None = None
    limits: _LimitsFile = _LimitsFile()

    @model_validator(mode="after")
    def _some_picks(self):
        if not self.picks and self.cutting_head is None:
            raise ValueError("no picks: give [[picks]] tables (r1 = [x, y, z] mm) and/or a [cutting_head]")
        return self


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


@dataclass(frozen=True)
class Geometry:
    """Link geometry (MODEL.md "Geometry parameters"); lengths mm, vectors ``(3,)`` in the frames stated."""

    l_Z: float
    l_J: float
    r2: np.ndarray
    r3: np.ndarray
    r4: np.ndarray
    pinion_radius: float
    theta2_guess: float = 0.0

    #: The loop's geometry-only constants (:class:`~roadheader.loop.LoopConstants`), computed once.
    loop = cached_property(loop_constants)
    #: The same, packed for the compiled kernel (:func:`~roadheader.kernel.pack_geometry`).
    packed = cached_property(pack_geometry)


@dataclass(frozen=True)
class Limits:
    """Actuator stroke limits, each ``(min, max)`` or None (unlimited).

    ``l_Y``, ``l_S``, ``H`` in mm, ``theta1`` in rad; at most one of ``H``/``theta1``.
    """

    l_Y: tuple[float, float] | None = None
    l_S: tuple[float, float] | None = None
    H: tuple[float, float] | None = None
    theta1: tuple[float, float] | None = None

    @property
    def empty(self) -> bool:
        """True when no stroke is limited."""
        return self.l_Y is None and self.l_S is None and self.H is None and self.theta1 is None


@dataclass(frozen=True)
class Machine:
    """A roadheader: geometry, picks, limits, and what was assumed to describe it.

    ``r1`` is ``(n_picks, 3)`` mm in the head frame (O3), in the order of ``pick_names``;
    ``pick_axes`` the picks' unit axis directions ``(n_picks, 3)`` in the same frame
    (None: radial).  Explicit ``[[picks]]`` come first, then the generated ``head``'s.
    ``assumptions`` are the plain-language statements ``machine show`` prints.
    """

    name: str
    geometry: Geometry
    pick_names: tuple[str, ...]
    r1: np.ndarray
    limits: Limits = Limits()
    source: str = "(in memory)"
    assumptions: tuple[str, ...] = field(default=())
    pick_axes: np.ndarray | None = None
    head: CuttingHead | None = None

    @property
    def axes(self) -> np.ndarray:
        """Unit pick axes ``(n_picks, 3)``, head frame (radial where none were given)."""
        return self.pick_axes if self.pick_axes is not None else radial_axes(self.r1)

    @property
    def n_picks(self) -> int:
        return len(self.pick_names)


#: What the preset file cannot say in its keys: why its values are what they are.
PRESET_ASSUMPTIONS = {
    "transverse-72": (
        "Geometry of paper-2016 (the sign reconstruction and the assumed rho = 1500 mm below apply); the "
        "72-pick head layout is illustrative, not from the paper.",
    ),
    "paper-2016": (
        "Geometry of Bai, Ma, Ge (2016), section 8. The printed text lost its minus signs; with all values "
        "positive l_Y0 = 2096 mm cannot be assembled (l_Y would range over [288, 1308] mm). Reconstruction "
        "(MODEL.md): r4 = [-618, -461, 0] (cylinder base behind and below the slew axis) and "
        "r3 = [20, -510, 0] (rod hinge under the boom), so extending the cylinder raises the boom.",
        "The paper never gives the slew pinion radius: rho = 1500 mm is assumed (theta1 = H / rho).",
    )
}


def machine_from_file_data(data: dict, source: str, preset: str | None = None) -> Machine:
    """Build a :class:`Machine` from parsed TOML ``data``; ``source`` names it in errors."""
    spec = validate(_MachineFile, data, source)
    g = spec.geometry
    names = [p.name if p.name is not None else str(i) for i, p in enumerate(spec.picks, start=1)]
    r1 = [p.r1 for p in spec.picks]
    axes = [np.array(p.axis) / np.linalg.norm(p.axis) if p.axis is not None else radial_axes(np.array([p.r1]))[0]
            for p in spec.picks]
    head = spec.cutting_head.build() if spec.cutting_head is not None else None
    if head is not None:
        head_names, head_r1, head_axes = head.generate()
        names += head_names
        r1 += list(head_r1)
        axes += list(head_axes)
    seen = set()
    for i, name in enumerate(names):
        if name in seen:
            raise InputError(f"{source}: picks: duplicate pick name {name!r} (pick {i + 1}); names must be unique")
        seen.add(name)
    assumptions = [a for key in ((preset, "paper-2016") if preset == "transverse-72" else (preset,))
                   for a in PRESET_ASSUMPTIONS.get(key, ())]
    if "theta2_guess" not in data["geometry"]:
        assumptions.append("theta2_guess not given: 0 rad is used to select the assembly branch.")
    if head is not None and "tilt" not in data["cutting_head"] and "skew" not in data["cutting_head"]:
        assumptions.append("cutting_head tilt and skew not given: pick axes are radial (tilt = skew = 0).")
    lim = spec.limits
    return Machine(
        name=spec.name,
        geometry=Geometry(
            l_Z=g.l_Z, l_J=g.l_J, r2=_frozen(g.r2), r3=_frozen(g.r3), r4=_frozen(g.r4),
            pinion_radius=g.pinion_radius, theta2_guess=g.theta2_guess,
        ),
        pick_names=tuple(names),
        r1=_frozen(r1),
        limits=Limits(**{k: (tuple(v) if v is not None else None) for k, v in lim.model_dump().items()}),
        source=source,
        assumptions=tuple(assumptions),
        pick_axes=_frozen(axes),
        head=head,
    )


def load_machine(spec: str | Path) -> Machine:
    """Load a machine file (TOML) or a preset by name; raises :class:`InputError` on any defect."""
    data, source, is_preset = read_toml(spec, "machine")
    machine = machine_from_file_data(data, source, preset=str(spec) if is_preset else None)
    check_branch(machine.geometry, source)
    return machine


#: machine show lists at most this many picks one by one.
LIST_MAX_PICKS = 12


def _vec(v) -> str:
    return "[" + ", ".join(f"{x:g}" for x in v) + "]"


def describe_machine(machine: Machine) -> str:
    """The text ``roadheader machine show`` prints: geometry, loop range, branch, limits, picks, assumptions."""
    g = machine.geometry
    c = g.loop
    rng = stroke_range(g)
    deg = np.degrees
    lines = [
        f"machine {machine.name}  ({machine.source})",
        "geometry (mm; frames of MODEL.md: x forward, y up, z lateral)",
        f"  l_Z = {g.l_Z:g}    O1 -> O2 along turntable x",
        f"  l_J = {g.l_J:g}    O2 -> O6 along boom x",
        f"  r2  = {_vec(g.r2)}    O3 (head centre) from O7, boom frame",
        f"  r3  = {_vec(g.r3)}    O5 (cylinder rod hinge) from O2, boom frame",
        f"  r4  = {_vec(g.r4)}    O4 (cylinder base hinge) from O1, turntable frame",
        f"  pinion_radius rho = {g.pinion_radius:g}    theta1 = H / rho",
        "lift-cylinder loop",
        f"  reachable l_Y: [{rng['l_Y'][0]:.6f}, {rng['l_Y'][1]:.6f}] mm (both ends singular: cylinder in line with the boom pivot)",
        f"  theta2 over it: {deg(rng['theta2'][0]):.4f} .. {deg(rng['theta2'][1]):.4f} deg"
        f"  ({rng['theta2'][0]:.6f} .. {rng['theta2'][1]:.6f} rad)",
        f"  theta4 over it: {deg(rng['theta4'][0]):.4f} .. {deg(rng['theta4'][1]):.4f} deg",
        f"  branch: theta2 = phi {'+' if c.branch > 0 else '-'} acos(K3 / A), phi = {deg(c.phi):.4f} deg: "
        f"the root nearest theta2_guess = {g.theta2_guess:g} rad",
        "limits",
    ]
    given = [(k, v) for k, v in vars(machine.limits).items() if v is not None]
    lines += [f"  {k} = [{v[0]:g}, {v[1]:g}] {'rad' if k == 'theta1' else 'mm'}" for k, v in given] or ["  none given"]
    radius = np.hypot(machine.r1[:, 0], machine.r1[:, 1])
    lines.append(f"picks: {machine.n_picks}  (radius about the head axis {radius.min():g} .. {radius.max():g} mm, "
                 f"axial z {machine.r1[:, 2].min():g} .. {machine.r1[:, 2].max():g} mm)")
    if machine.head is not None:
        h = machine.head
        lines.append(f"  cutting head: {h.starts} lines x {h.picks_per_line} picks"
                     f"{' x 2 heads (mirrored)' if h.mirror else ''}, lead {h.lead:g} mm/turn, phase {h.phase:g} rad, "
                     f"axial {h.axial[0]:g} .. {h.axial[1]:g} mm, tilt {h.tilt:g} rad, skew {h.skew:g} rad")
        lines += [f"    {s.shape} z = [{s.z0:g}, {s.z1:g}] mm: " + (
            f"radius {s.r0:g} -> {s.r1:g}" if s.shape == "cone" else
            f"radius {s.r0:g}" + (f", centre z = {s.center:g}" if s.shape == "sphere" else "")) for s in h.sections]
    listed = machine.pick_names[:LIST_MAX_PICKS]
    lines += [f"  {name}: r1 = {_vec(r)}" for name, r in zip(listed, machine.r1)]
    if machine.n_picks > LIST_MAX_PICKS:
        lines.append(f"  ... and {machine.n_picks - LIST_MAX_PICKS} more (--picks-csv FILE lists them all)")
    lines.append("assumptions")
    lines += [f"  - {a}" for a in machine.assumptions] or ["  - none beyond MODEL.md"]
    return "\n".join(lines)
