"""Design tunnel sections and where the machine stands in them; the section TOML format.

Face-view coordinates: the plane normal to the tunnel axis, seen from the
machine looking forward, with ``u`` lateral (mm, + to the machine's right,
i.e. the inertial z at zero heading) and ``v`` up (mm, the inertial y).  A
section is drawn from the middle of its floor, then placed: its floor at
``y = floor`` and its centre line at ``z = centre`` in the machine frame.

A section file::

    name = "rect-4.5x3.5"
    [profile]
    shape = "rectangle"        # rectangle: width, height
    width = 4500.0
    height = 3500.0
    # shape = "arch"           # straight walls and an arch: width, wall_height, rise
    #                          #   (rise = width / 2: semicircular; smaller: segmental)
    # shape = "trapezoid"      # bottom_width, top_width, height
    # shape = "polygon"        # points = [[u, v], ...] mm, or file = "outline.csv" (columns u, v)
    [placement]                # optional
    floor = -2200.0            # y of the floor in the machine frame, mm (default: the lowest point
                               #   the head reaches, i.e. the machine stands on the floor it cuts)
    centre = 0.0               # z of the section's centre line in the machine frame, mm
    heading = 0.0              # the machine's heading from the tunnel axis, rad (about y)
    [plan]                     # optional: options of `roadheader plan` (roadheader.plan)
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import shapely
from pydantic import Field, model_validator

from .config import Strict, read_toml, validate
from .errors import InputError

Point2 = Annotated[list[float], Field(min_length=2, max_length=2)]
#: Points per quarter circle when an arch is made a polygon.
ARCH_SEGMENTS = 64


class _ProfileFile(Strict):
    shape: Literal["rectangle", "arch", "trapezoid", "polygon"] = Field(
        description='"rectangle", "arch", "trapezoid" or "polygon"')
    width: float | None = Field(None, gt=0, description="width, mm (rectangle, arch)")
    height: float | None = Field(None, gt=0, description="height, mm (rectangle, trapezoid)")
    wall_height: float | None = Field(None, ge=0, description="arch: height of the straight walls, mm")
    rise: float | None = Field(None, gt=0, description="arch: height of the arch above the walls, mm, <= width / 2")
    bottom_width: float | None = Field(None, gt=0, description="trapezoid: floor width, mm")
    top_width: float | None = Field(None, gt=0, description="trapezoid: roof width, mm")
    points: list[Point2] | None = Field(None, min_length=3, description="polygon: [[u, v], ...] mm from the floor centre")
    file: str | None = Field(None, description="polygon: CSV file with columns u, v (mm), relative to this file")

    @model_validator(mode="after")
    def _keys(self):
        need = {"rectangle": ("width", "height"), "arch": ("width", "wall_height", "rise"),
                "trapezoid": ("bottom_width", "top_width", "height"), "polygon": ()}[self.shape]
        allowed = set(need) | ({"points", "file"} if self.shape == "polygon" else set())
        given = {k for k in ("width", "height", "wall_height", "rise", "bottom_width", "top_width", "points", "file")
                 if getattr(self, k) is not None}
        missing, extra = [k for k in need if k not in given], sorted(given - allowed)
        if missing:
            raise ValueError(f"a {self.shape} needs {', '.join(need)}; missing {', '.join(missing)}")
        if extra:
            raise ValueError(f"a {self.shape} does not take {', '.join(extra)}")
        if self.shape == "polygon" and (self.points is None) == (self.file is None):
            raise ValueError("a polygon takes points = [[u, v], ...] or file = \"outline.csv\", one of the two")
        if self.shape == "arch" and self.rise > self.width / 2 + 1e-9:
            raise ValueError(f"arch rise {self.rise} mm exceeds half the width ({self.width / 2} mm)")
        return self


class _PlacementFile(Strict):
    floor: float | None = Field(None, description="y of the section floor in the machine frame, mm")
    centre: float = Field(0.0, description="z of the section centre line in the machine frame, mm")
    heading: float = Field(0.0, description="machine heading from the tunnel axis, rad")


class _SectionFile(Strict):
    name: str = Field(min_length=1, description="section name")
    profile: _ProfileFile
    placement: _PlacementFile = _PlacementFile()
    plan: dict = Field({}, description="options of roadheader plan")


@dataclass(frozen=True)
class Section:
    """A design section: ``outline`` a shapely Polygon in (u, v) mm from the floor centre, and its placement.

    ``floor`` None means: on the lowest point the machine's head reaches.  ``plan`` holds the raw
    ``[plan]`` table for :func:`roadheader.plan.plan_options`.
    """

    name: str
    outline: shapely.Polygon
    floor: float | None = None
    centre: float = 0.0
    heading: float = 0.0
    source: str = "(in memory)"
    plan: dict | None = None

    def placed(self, floor: float) -> shapely.Polygon:
        """The outline in machine face-view coordinates (z, y) for a floor at ``y = floor``."""
        return shapely.affinity.translate(self.outline, xoff=self.centre, yoff=floor)


def rectangle(width: float, height: float) -> shapely.Polygon:
    return shapely.box(-width / 2, 0.0, width / 2, height)


def trapezoid(bottom_width: float, top_width: float, height: float) -> shapely.Polygon:
    b, t = bottom_width / 2, top_width / 2
    return shapely.Polygon([(-b, 0), (b, 0), (t, height), (-t, height)])


def arch(width: float, wall_height: float, rise: float) -> shapely.Polygon:
    """Straight walls of ``wall_height`` and a circular arch of ``rise`` over the full ``width``."""
    half = width / 2
    radius = (half**2 + rise**2) / (2 * rise)           # circle through the wall tops and the crown
    centre_v = wall_height + rise - radius
    start = np.arctan2(wall_height - centre_v, half)
    a = np.linspace(start, np.pi - start, 2 * ARCH_SEGMENTS + 1)
    crown = np.stack([radius * np.cos(a), centre_v + radius * np.sin(a)], axis=-1)
    return shapely.Polygon([(-half, 0.0), (half, 0.0), *crown.tolist()])


def _polygon(points, where: str) -> shapely.Polygon:
    poly = shapely.Polygon(points)
    if not poly.is_valid or poly.area <= 0:
        raise InputError(f"{where}: the polygon is not a simple closed outline with positive area "
                         f"({shapely.is_valid_reason(poly)})")
    return shapely.orient_polygons(poly) if hasattr(shapely, "orient_polygons") else poly


def _read_points(path: Path, source: str) -> list[tuple[float, float]]:
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except OSError as exc:
        raise InputError(f"{source}: profile.file: cannot read {path}: {exc}") from None
    if not rows or [h.strip() for h in rows[0]][:2] != ["u", "v"]:
        raise InputError(f"{path}: need a header row 'u,v' and then one point (mm) per row")
    points = []
    for i, row in enumerate(rows[1:], start=1):
        try:
            u, v = (float(x) for x in row[:2])
        except ValueError:
            raise InputError(f"{path}: row {i} (line {i + 1}): {row!r} is not two numbers u, v") from None
        if not (np.isfinite(u) and np.isfinite(v)):
            raise InputError(f"{path}: row {i} (line {i + 1}): u, v must be finite")
        points.append((u, v))
    if len(points) < 3:
        raise InputError(f"{path}: a polygon needs at least 3 points, got {len(points)}")
    return points


def section_from_file_data(data: dict, source: str, base: Path | None = None) -> Section:
    """Build a :class:`Section` from parsed TOML; ``base`` is the directory relative file names start from."""
    spec = validate(_SectionFile, data, source)
    p = spec.profile
    if p.shape == "rectangle":
        outline = rectangle(p.width, p.height)
    elif p.shape == "trapezoid":
        outline = trapezoid(p.bottom_width, p.top_width, p.height)
    elif p.shape == "arch":
        outline = arch(p.width, p.wall_height, p.rise)
    else:
        points = p.points if p.points is not None else _read_points((base or Path(".")) / p.file, source)
        outline = _polygon(points, f"{source}: profile")
    pl = spec.placement
    return Section(spec.name, outline, pl.floor, pl.centre, pl.heading, source, spec.plan)


def load_section(spec: str | Path) -> Section:
    """Load a section TOML file (or a preset: ``rect-4.5x3.5``)."""
    data, source, is_preset = read_toml(spec, "section")
    return section_from_file_data(data, source, None if is_preset else Path(spec).parent)
