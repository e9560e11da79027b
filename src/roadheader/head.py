"""Generated cutting heads: picks laced along helical lines over a profile of cylinder, cone and sphere sections.

Head frame (O3, the paper's r1 frame): **z** is the transverse head axis (the
boom's lateral axis), x and y span the plane of rotation; theta3 turns the head
about z.  A pick at axial position ``z`` sits on the profile's tip radius
``r(z)`` at angle ``phi`` from x towards y: ``r1 = [r cos phi, r sin phi, z]``.

Layout (``[cutting_head]`` in the machine file):

- ``starts`` helical lines, line ``k`` (1-based) starting at angle
  ``phase + 2 pi (k - 1) / starts``;
- ``picks_per_line`` picks per line at evenly spaced axial positions: the
  midpoints of ``picks_per_line`` equal parts of ``axial = [z_first, z_last]``
  (default: the profile's span);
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

Pick axes (unit vectors, head frame, for cutting-force work): the radial
direction turned by ``tilt`` (rad) towards the cutting direction (the tip's
motion for omega3 > 0, ``[-sin phi, cos phi, 0]``) and then by ``skew`` (rad)
towards +z.  Defaults tilt = skew = 0 (radial axes); real conical picks are
often set 40 to 50 degrees from the cutting direction, i.e. ``tilt`` of about
0.7 to 0.9 rad.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from .config import Strict

Pair = Annotated[list[float], Field(min_length=2, max_length=2)]
#: Sections must meet end to end within this (mm).
CONTIGUITY = 1e-9


@dataclass(frozen=True)
class ProfileSection:
    """One axial section of the head's tip-radius profile, ``z0 <= z <= z1`` (mm).

    ``shape`` "cylinder" (radius r0), "cone" (r0 at z0 to r1 at z1, linear) or
    "sphere" (sphere of radius r0 centred on the axis at ``center``).
    """

    shape: str
    z0: float
    z1: float
    r0: float
    r1: float = 0.0
    center: float = 0.0

    def tip_radius(self, z) -> np.ndarray:
        z = np.asarray(z, dtype=float)
        if self.shape == "cylinder":
            return np.full(z.shape, self.r0)
        if self.shape == "cone":
            return self.r0 + (self.r1 - self.r0) * (z - self.z0) / (self.z1 - self.z0)
        return np.sqrt(np.maximum(self.r0**2 - (z - self.center) ** 2, 0.0))


@dataclass(frozen=True)
class CuttingHead:
    """A generated head layout (see the module docstring); lengths mm, angles rad."""

    starts: int
    picks_per_line: int
    lead: float
    sections: tuple[ProfileSection, ...]
    axial: tuple[float, float]
    phase: float = 0.0
    mirror: bool = False
    tilt: float = 0.0
    skew: float = 0.0

    def tip_radius(self, z) -> np.ndarray:
        """Tip radius (mm) at axial positions ``z`` (mm) on the head's own side (z >= 0)."""
        z = np.asarray(z, dtype=float)
        out = np.full(z.shape, np.nan)
        for s in self.sections:
            inside = (z >= s.z0 - CONTIGUITY) & (z <= s.z1 + CONTIGUITY)
            out = np.where(inside & np.isnan(out), s.tip_radius(z), out)
        return out

    def generate(self) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
        """``(names, r1, axes)``: pick names, tips ``(n_picks, 3)`` mm and unit axes ``(n_picks, 3)``, head frame.

        Order: right head, line by line, each line from the boom outwards; then the mirror (left) head.
        """
        n = self.picks_per_line
        z_first, z_last = self.axial
        z = z_first + (np.arange(n) + 0.5) * (z_last - z_first) / n          # (n,)
        line = np.arange(self.starts)[:, None]                                # (starts, 1)
        phi = self.phase + 2 * np.pi * line / self.starts + 2 * np.pi * (z - z_first) / self.lead
        r = self.tip_radius(z)
        zz = np.broadcast_to(z, phi.shape)
        r1 = np.stack([r * np.cos(phi), r * np.sin(phi), zz], axis=-1).reshape(-1, 3)
        radial = np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], axis=-1)
        cutting = np.stack([-np.sin(phi), np.cos(phi), np.zeros_like(phi)], axis=-1)
        axial = np.array([0.0, 0.0, 1.0])
        in_plane = np.cos(self.tilt) * radial + np.sin(self.tilt) * cutting
        axes = (np.cos(self.skew) * in_plane + np.sin(self.skew) * axial).reshape(-1, 3)
        names = [f"L{k + 1}-P{i + 1:02d}-right" for k in range(self.starts) for i in range(n)]
        if self.mirror:
            flip = np.array([1.0, 1.0, -1.0])
            r1 = np.concatenate([r1, r1 * flip])
            axes = np.concatenate([axes, axes * flip])
            names += [name.replace("-right", "-left") for name in names]
        return tuple(names), r1, axes


class _SectionFile(Strict):
    shape: Literal["cylinder", "cone", "sphere"] = Field(description='"cylinder", "cone" or "sphere"')
    z: Pair = Field(description="[z0, z1] axial extent of the section from O3 along the head axis, mm, 0 <= z0 < z1")
    radius: float | Pair = Field(
        description="tip radius mm (cylinder), [r at z0, r at z1] (cone), or the sphere's radius (sphere)")
    center: float | None = Field(None, description="sphere only: axial position of the sphere's centre, mm")

    @model_validator(mode="after")
    def _check(self):
        z0, z1 = self.z
        if not 0 <= z0 < z1:
            raise ValueError(f"z = [{z0}, {z1}] must satisfy 0 <= z0 < z1 (mm; the head on +z, mirror for the other)")
        pair = isinstance(self.radius, list)
        if pair != (self.shape == "cone"):
            raise ValueError(f"a {self.shape} takes radius = " + ("[r0, r1]" if self.shape == "cone" else "one number"))
        if (self.center is not None) != (self.shape == "sphere"):
            raise ValueError("center (mm) is given for a sphere section, and only for one")
        radii = self.radius if pair else [self.radius]
        if min(radii) <= 0:
            raise ValueError(f"radius must be > 0 mm, got {self.radius}")
        if self.shape == "sphere":
            reach = max(abs(z0 - self.center), abs(z1 - self.center))
            if reach >= self.radius:
                raise ValueError(f"sphere of radius {self.radius} centred at {self.center} does not cover "
                                 f"z = [{z0}, {z1}] with a positive tip radius")
        return self

    def build(self) -> ProfileSection:
        if self.shape == "cone":
            return ProfileSection("cone", *self.z, self.radius[0], self.radius[1])
        return ProfileSection(self.shape, *self.z, self.radius, center=self.center or 0.0)


class CuttingHeadFile(Strict):
    """The ``[cutting_head]`` table of a machine file."""

    starts: int = Field(ge=1, description="number of helical lines (>= 1)")
    picks_per_line: int = Field(ge=1, description="picks on each line (>= 1)")
    lead: float | None = Field(None, description="axial advance per turn of a line, mm, non-zero (sign = hand)")
    helix_angle: float | None = Field(None, description="line's angle to the plane of rotation at the largest radius, "
                                                         "rad, 0 < |beta| < pi/2")
    phase: float = Field(0.0, description="angle of line 1's first pick, rad")
    mirror: bool = Field(False, description="add the mirrored head on the other side of the boom")
    tilt: float = Field(0.0, description="pick axis turned from radial towards the cutting direction, rad")
    skew: float = Field(0.0, description="pick axis turned towards +z, rad")
    axial: Pair | None = Field(None, description="[z_first, z_last] axial range of the picks, mm, inside the profile")
    profile: list[_SectionFile] = Field(min_length=1, description="one or more [[cutting_head.profile]] sections")

    @model_validator(mode="after")
    def _check(self):
        if (self.lead is None) == (self.helix_angle is None):
            raise ValueError("give the helix as lead (mm per turn) or as helix_angle (rad), one of the two")
        if self.lead is not None and self.lead == 0:
            raise ValueError("lead must be non-zero (mm per turn; its sign is the hand of the helix)")
        if self.helix_angle is not None and not 0 < abs(self.helix_angle) < np.pi / 2:
            raise ValueError(f"helix_angle = {self.helix_angle} rad must satisfy 0 < |beta| < pi/2")
        for a, b in zip(self.profile, self.profile[1:]):
            if abs(a.z[1] - b.z[0]) > CONTIGUITY:
                raise ValueError(f"profile sections must meet end to end: one ends at z = {a.z[1]}, "
                                 f"the next starts at z = {b.z[0]}")
        span = (self.profile[0].z[0], self.profile[-1].z[1])
        if self.axial is not None:
            lo, hi = self.axial
            if not span[0] <= lo < hi <= span[1]:
                raise ValueError(f"axial = [{lo}, {hi}] must be increasing and inside the profile's "
                                 f"span [{span[0]}, {span[1]}] mm")
        return self

    def build(self) -> CuttingHead:
        sections = tuple(s.build() for s in self.profile)
        axial = tuple(self.axial) if self.axial is not None else (sections[0].z0, sections[-1].z1)
        if self.lead is not None:
            lead = self.lead
        else:
            # The largest radius is at a section end or at a sphere's centre.
            z = [s.z0 for s in sections] + [s.z1 for s in sections] + [s.center for s in sections
                                                                         if s.shape == "sphere"]
            z = np.clip(z, *axial)
            big = float(np.max(CuttingHead(1, 1, 1.0, sections, axial).tip_radius(z)))
            lead = 2 * np.pi * big * np.tan(self.helix_angle)
        return CuttingHead(self.starts, self.picks_per_line, lead, sections, axial, self.phase, self.mirror,
                           self.tilt, self.skew)


def radial_axes(r1: np.ndarray) -> np.ndarray:
    """Unit radial directions ``(n_picks, 3)`` of tips ``r1`` (head frame): the default axis of an explicit pick."""
    r1 = np.asarray(r1, dtype=float)
    xy = np.hypot(r1[:, 0], r1[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.stack([r1[:, 0] / xy, r1[:, 1] / xy, np.zeros(len(r1))], axis=-1)
