"""A set of picks (cutting teeth) in the head frame: tips, axes, tip angles and the band each pick cuts.

Head frame (O3, the paper's r1 frame): **z** is the transverse head axis, x and y span the plane of
rotation; theta3 turns the head about z.  Shapes: ``(n_picks, 3)`` for points and directions.

For the cutting loads (:mod:`roadheader.cutting`) each pick also carries

- ``footprint`` ``(n_picks, 2, 3)`` mm: the two ends of the band of rock surface the pick cuts, a segment
  through its tip along the head's profile (on a generated head the bands of a track's picks tile the
  profile, so that together they sweep the head's envelope);
- ``normal`` ``(n_picks, 3)``: the outward unit normal of the surface the pick leaves behind (the envelope's
  normal at the tip), along which its depth of cut is measured.

Defaults for explicit picks (they have no profile): the axis and the normal are radial (for a tip on the
head axis: along the axis, outwards), the band is ``width`` mm long along the head axis, centred on the tip,
and the tip angle is :data:`DEFAULT_TIP_ANGLE`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import checks
from ..errors import InputError
from .bounds import MAX_LENGTH, MAX_PICKS
from .values import frozen, value_class

#: Full cone angle of a point-attack pick, rad (80 deg).
DEFAULT_TIP_ANGLE = float(np.radians(80.0))
#: Length of the band an explicit pick cuts, along the head axis, mm.
DEFAULT_PICK_WIDTH = 25.0


def unit_rows(v: np.ndarray, name: str) -> np.ndarray:
    """Rows of ``v`` ``(n, 3)`` scaled to unit length; a zero row is an :class:`InputError`.

    Each row is first divided by its largest component, so that a tiny but valid direction such as
    ``[0, 1e-200, 0]`` does not underflow to a NaN.
    """
    big = np.abs(v).max(axis=-1, keepdims=True)
    if (big == 0).any():
        i = int(np.flatnonzero(big[:, 0] == 0)[0])
        raise InputError(f"{name} of pick {i + 1} is the zero vector; give a direction", key=name)
    w = v / big
    return w / np.linalg.norm(w, axis=-1, keepdims=True)


def radial_directions(r1: np.ndarray) -> np.ndarray:
    """Unit radial directions ``(n, 3)`` of tips ``r1`` (head frame); along +-z for a tip on the head axis."""
    xy = np.hypot(r1[:, 0], r1[:, 1])
    on_axis = xy == 0
    safe = np.where(on_axis, 1.0, xy)
    radial = np.stack([r1[:, 0] / safe, r1[:, 1] / safe, np.zeros(len(r1))], axis=-1)
    along = np.stack([np.zeros(len(r1)), np.zeros(len(r1)), np.where(r1[:, 2] < 0, -1.0, 1.0)], axis=-1)
    return np.where(on_axis[:, None], along, radial)


@value_class
@dataclass(frozen=True, eq=False)
class Picks:
    """Picks in the head frame (module docstring); ``names`` unique, in the machine's pick order."""

    names: tuple[str, ...]
    r1: np.ndarray
    axes: np.ndarray
    tip_angle: np.ndarray
    footprint: np.ndarray
    normal: np.ndarray

    def __post_init__(self):
        put = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 -- frozen: fields are set once, here
        names = self.names
        if isinstance(names, str) or not all(isinstance(n, str) and n for n in names):
            raise InputError("pick names must be non-empty strings", key="names")
        names = tuple(names)
        n = len(names)
        if n > MAX_PICKS:
            raise InputError(f"{n} picks; at most {MAX_PICKS} are supported", key="names")
        seen: set[str] = set()
        for i, name in enumerate(names):
            if name in seen:
                raise InputError(f"duplicate pick name {name!r} (pick {i + 1}); names must be unique", key="names")
            seen.add(name)
        put("names", names)
        for k, shape in (("r1", (n, 3)), ("axes", (n, 3)), ("tip_angle", (n,)), ("footprint", (n, 2, 3)),
                         ("normal", (n, 3))):
            a = checks.real_array(getattr(self, k), k, finite=True)
            if a.shape != shape:
                raise InputError(f"{k} has shape {a.shape}; the {n} pick names need {shape}", key=k)
            put(k, a)
        for k in ("r1", "footprint"):
            if n and np.abs(getattr(self, k)).max() > MAX_LENGTH:
                raise InputError(f"{k}: a coordinate exceeds {MAX_LENGTH:g} mm", key=k)
        if ((self.tip_angle <= 0) | (self.tip_angle >= np.pi)).any():
            raise InputError("tip_angle must lie in (0, pi) rad (a full cone angle)", key="tip_angle")
        put("axes", frozen(unit_rows(self.axes, "axis")) if n else frozen(self.axes))
        put("normal", frozen(unit_rows(self.normal, "normal")) if n else frozen(self.normal))
        for k in ("r1", "tip_angle", "footprint"):
            put(k, frozen(getattr(self, k)))

    @property
    def n(self) -> int:
        return len(self.names)

    @classmethod
    def explicit(cls, names, r1, axes=None, tip_angle=None, width=None) -> Picks:
        """Picks given one by one: tips ``r1`` ``(n, 3)`` mm; optional ``axes`` ``(n, 3)``, ``tip_angle``
        (rad, scalar or ``(n,)``) and ``width`` (mm, scalar or ``(n,)``) with the module's defaults."""
        r1 = checks.real_array(r1, "r1", ndim=2, finite=True)
        if r1.shape[-1:] != (3,):
            raise InputError(f"r1 has shape {r1.shape}; give (n_picks, 3) tips in mm", key="r1")
        n = len(r1)
        radial = radial_directions(r1)
        if axes is not None:  # rows of NaN: that pick's axis was not given
            axes = checks.real_array(axes, "axes", ndim=2)
            axes = np.where(np.isnan(axes), radial, axes) if axes.shape == radial.shape else axes
        else:
            axes = radial
        tip = np.broadcast_to(checks.real_array(DEFAULT_TIP_ANGLE if tip_angle is None else tip_angle, "tip_angle",
                                                ndim=(0, 1)), (n,))
        w = np.broadcast_to(checks.real_array(DEFAULT_PICK_WIDTH if width is None else width, "width", ndim=(0, 1)),
                            (n,))
        if (w < 0).any():
            raise InputError("width must be >= 0 mm", key="width")
        half = np.zeros((n, 3))
        half[:, 2] = w / 2
        return cls(tuple(names), r1, axes, tip, np.stack([r1 - half, r1 + half], axis=1), radial)

    @classmethod
    def none(cls) -> Picks:
        return cls((), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros((0, 2, 3)), np.zeros((0, 3)))

    def __add__(self, other: Picks) -> Picks:
        """These picks followed by ``other``'s (names must stay unique)."""
        return Picks(self.names + other.names, *(np.concatenate([getattr(self, k), getattr(other, k)])
                                                 for k in ("r1", "axes", "tip_angle", "footprint", "normal")))
