"""Generated cutting heads: picks laced along helical lines over a profile of cylinder, cone and sphere sections.

Head frame (O3, the paper's r1 frame): **z** is the transverse head axis (the
boom's lateral axis), x and y span the plane of rotation; theta3 turns the head
about z.  A pick at axial position ``z`` sits on the profile's tip radius
``r(z)`` at angle ``phi`` from x towards y: ``r1 = [r cos phi, r sin phi, z]``.

Layout:

- ``starts`` helical lines, line ``k`` (1-based) starting at angle
  ``phase + 2 pi (k - 1) / starts``;
- ``picks_per_line`` picks per line at evenly spaced axial positions: the
  midpoints of ``picks_per_line`` equal parts of ``axial = [z_first, z_last]``
  (default: the profile's span).  The parts are the picks' bands: the
  ``starts`` picks at one axial position form a track and cut that band;
- along a line the angle grows with the axial position by ``2 pi (z - z0) / lead``
  (``lead`` in mm per turn, its sign the hand of the helix), or, given
  ``helix_angle`` beta instead (rad, between the line and the plane of rotation,
  measured at the largest tip radius R), ``lead = 2 pi R tan beta``;
- ``mirror = true`` adds the second head on the other side of the boom: every
  pick reflected through the plane z = 0 (so the lacing's hand reverses, as on
  real transverse heads).

Names: ``L{line}-P{index:02d}-{side}``, ``index`` counted from the boom outwards,
``side`` ``right`` for the head on +z (z = x cross y points to the machine's
right) and ``left`` for its mirror.

Pick axes (unit vectors, head frame): the radial direction turned by ``tilt``
(rad) towards the cutting direction (the tip's motion for omega3 > 0,
``[-sin phi, cos phi, 0]``) and then by ``skew`` (rad) towards +z.  Defaults
tilt = skew = 0 (radial axes); real conical picks are often set 40 to 50
degrees from the cutting direction, i.e. ``tilt`` of about 0.7 to 0.9 rad.
``tip_angle`` is the picks' full cone angle (rad, default 80 deg).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import checks
from ..errors import InputError
from .bounds import MAX_ANGLE, MAX_LENGTH, MAX_PICKS
from .picks import DEFAULT_TIP_ANGLE, Picks
from .values import value_class

#: Sections must meet end to end within this (mm).
CONTIGUITY = 1e-9
SHAPES = ("cylinder", "cone", "sphere")


@value_class
@dataclass(frozen=True, eq=False)
class ProfileSection:
    """One axial section of the head's tip-radius profile, ``z0 <= z <= z1`` (mm, ``0 <= z0 < z1``).

    ``shape`` "cylinder" (radius r0), "cone" (r0 at z0 to r1 at z1, linear) or
    "sphere" (sphere of radius r0 centred on the axis at ``center``, which must give a positive
    tip radius over the whole section).
    """

    shape: str
    z0: float
    z1: float
    r0: float
    r1: float = 0.0
    center: float = 0.0

    def __post_init__(self):
        checks.choice(self.shape, "shape", SHAPES)
        for k in ("z0", "z1", "r0", "r1", "center"):
            object.__setattr__(self, k, checks.real(getattr(self, k), k, unit="mm", lo=-MAX_LENGTH, hi=MAX_LENGTH))
        if not 0 <= self.z0 < self.z1:
            raise InputError(f"z = [{self.z0}, {self.z1}] must satisfy 0 <= z0 < z1 (mm; the head on +z, mirror "
                             "for the other)", key="z")
        radii = (self.r0, self.r1) if self.shape == "cone" else (self.r0,)
        if min(radii) <= 0:
            raise InputError(f"radius must be > 0 mm, got {radii if len(radii) > 1 else radii[0]}", key="radius")
        if self.shape == "sphere" and max(abs(self.z0 - self.center), abs(self.z1 - self.center)) >= self.r0:
            raise InputError(f"sphere of radius {self.r0} centred at {self.center} does not cover "
                             f"z = [{self.z0}, {self.z1}] with a positive tip radius", key="radius")

    def tip_radius(self, z) -> np.ndarray:
        z = np.asarray(z, dtype=float)
        if self.shape == "cylinder":
            return np.full(z.shape, self.r0)
        if self.shape == "cone":
            return self.r0 + (self.r1 - self.r0) * (z - self.z0) / (self.z1 - self.z0)
        return np.sqrt(np.maximum(self.r0**2 - (z - self.center) ** 2, 0.0))

    def slope(self, z) -> np.ndarray:
        """dr/dz of the tip radius at ``z`` (dimensionless)."""
        z = np.asarray(z, dtype=float)
        if self.shape == "cylinder":
            return np.zeros(z.shape)
        if self.shape == "cone":
            return np.full(z.shape, (self.r1 - self.r0) / (self.z1 - self.z0))
        return -(z - self.center) / self.tip_radius(z)


@value_class
@dataclass(frozen=True, eq=False)
class CuttingHead:
    """A generated head layout (see the module docstring); lengths mm, angles rad."""

    starts: int
    picks_per_line: int
    lead: float
    sections: tuple[ProfileSection, ...]
    axial: tuple[float, float] | None = None
    phase: float = 0.0
    mirror: bool = False
    tilt: float = 0.0
    skew: float = 0.0
    tip_angle: float = DEFAULT_TIP_ANGLE
    picks: Picks = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        put = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 -- frozen: fields are set once, here
        put("starts", checks.integer(self.starts, "starts", lo=1, hi=MAX_PICKS))
        put("picks_per_line", checks.integer(self.picks_per_line, "picks_per_line", lo=1, hi=MAX_PICKS))
        total = self.starts * self.picks_per_line * (2 if self.mirror else 1)
        if total > MAX_PICKS:
            raise InputError(f"starts x picks_per_line{' x 2 (mirror)' if self.mirror else ''} = {total} picks; at "
                             f"most {MAX_PICKS} are supported", key="starts")
        put("lead", checks.real(self.lead, "lead", unit="mm", lo=-1e3 * MAX_LENGTH, hi=1e3 * MAX_LENGTH))
        if self.lead == 0:
            raise InputError("lead must be non-zero (mm per turn; its sign is the hand of the helix)", key="lead")
        for k in ("phase", "tilt", "skew"):
            put(k, checks.real(getattr(self, k), k, unit="rad", lo=-MAX_ANGLE, hi=MAX_ANGLE))
        put("tip_angle", checks.real(self.tip_angle, "tip_angle", unit="rad", lo=0.0, hi=np.pi, lo_open=True,
                                     hi_open=True))
        put("mirror", bool(self.mirror))
        sections = tuple(self.sections)
        if not sections or not all(isinstance(s, ProfileSection) for s in sections):
            raise InputError("sections: give one or more ProfileSection", key="profile")
        for a, b in zip(sections, sections[1:]):
            if abs(a.z1 - b.z0) > CONTIGUITY:
                raise InputError(f"profile sections must meet end to end: one ends at z = {a.z1}, the next starts "
                                 f"at z = {b.z0}", key="profile")
        put("sections", sections)
        span = (sections[0].z0, sections[-1].z1)
        axial = span if self.axial is None else tuple(float(x) for x in checks.vector(self.axial, "axial", 2))
        if not span[0] <= axial[0] < axial[1] <= span[1]:
            raise InputError(f"axial = [{axial[0]}, {axial[1]}] must be increasing and inside the profile's span "
                             f"[{span[0]}, {span[1]}] mm", key="axial")
        put("axial", axial)
        put("picks", self._generate())

    @classmethod
    def from_helix_angle(cls, helix_angle: float, sections, axial=None, **kw) -> CuttingHead:
        """The head whose lines make ``helix_angle`` (rad, ``0 < |beta| < pi/2``) with the plane of rotation
        at the largest tip radius R: ``lead = 2 pi R tan beta``."""
        beta = checks.real(helix_angle, "helix_angle", unit="rad", lo=-np.pi / 2, hi=np.pi / 2, lo_open=True,
                           hi_open=True)
        if beta == 0:
            raise InputError("helix_angle must satisfy 0 < |beta| < pi/2 rad", key="helix_angle")
        probe = cls(1, 1, 1.0, tuple(sections), axial)
        # The largest radius is at a section end or at a sphere's centre.
        z = [s.z0 for s in probe.sections] + [s.z1 for s in probe.sections] + [
            s.center for s in probe.sections if s.shape == "sphere"]
        big = float(np.max(probe.tip_radius(np.clip(z, *probe.axial))))
        return cls(lead=2 * np.pi * big * np.tan(beta), sections=probe.sections, axial=probe.axial, **kw)

    def _section_values(self, z, what: str) -> np.ndarray:
        z = np.asarray(z, dtype=float)
        out = np.full(z.shape, np.nan)
        for s in self.sections:
            inside = (z >= s.z0 - CONTIGUITY) & (z <= s.z1 + CONTIGUITY)
            out = np.where(inside & np.isnan(out), getattr(s, what)(np.clip(z, s.z0, s.z1)), out)
        return out

    def tip_radius(self, z) -> np.ndarray:
        """Tip radius (mm) at axial positions ``z`` (mm) on the head's own side (z >= 0); NaN outside."""
        return self._section_values(z, "tip_radius")

    def _generate(self) -> Picks:
        """The picks, in order: right head, line by line, each line from the boom outwards; then the mirror."""
        n = self.picks_per_line
        z_first, z_last = self.axial
        part = (z_last - z_first) / n
        z = z_first + (np.arange(n) + 0.5) * part                             # (n,)
        bands = np.stack([z - part / 2, z + part / 2], axis=-1)              # (n, 2): each track's band
        line = np.arange(self.starts)[:, None]                                # (starts, 1)
        phi = self.phase + 2 * np.pi * line / self.starts + 2 * np.pi * (z - z_first) / self.lead
        radial = np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], axis=-1)   # (starts, n, 3)
        cutting = np.stack([-np.sin(phi), np.cos(phi), np.zeros_like(phi)], axis=-1)
        e_z = np.array([0.0, 0.0, 1.0])
        r = self.tip_radius(z)
        r1 = radial * r[:, None] + z[:, None] * e_z
        in_plane = np.cos(self.tilt) * radial + np.sin(self.tilt) * cutting
        axes = np.cos(self.skew) * in_plane + np.sin(self.skew) * e_z
        ends = [radial * self.tip_radius(bands[:, k])[:, None] + bands[:, k][:, None] * e_z for k in (0, 1)]
        footprint = np.stack(ends, axis=-2)                                   # (starts, n, 2, 3)
        normal = radial - self._section_values(z, "slope")[:, None] * e_z     # outward normal of r(z)
        names = [f"L{k + 1}-P{i + 1:02d}-right" for k in range(self.starts) for i in range(n)]
        parts = [a.reshape(-1, *a.shape[2:]) for a in (r1, axes, footprint, normal)]
        if self.mirror:
            flip = np.array([1.0, 1.0, -1.0])
            parts = [np.concatenate([a, a * flip]) for a in parts]
            names += [name.replace("-right", "-left") for name in names]
        r1, axes, footprint, normal = parts
        return Picks(tuple(names), r1, axes, np.full(len(names), self.tip_angle), footprint, normal)
