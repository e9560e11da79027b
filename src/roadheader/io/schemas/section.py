"""The section file (TOML): its keys, and their translation into a :class:`~roadheader.planning.section.Section`.

::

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
    [plan]                     # optional: options of `roadheader plan` (roadheader.planning.plan_options)
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, model_validator

from ...planning.plan_options import PAPER_RATES, PlanOptions, RateLimits
from ...planning.section import Section, arch, polygon, rectangle, trapezoid
from ...errors import InputError
from ..tomlfile import MAX_FILE_BYTES, Strict, build, validate

Point2 = Annotated[list[float], Field(min_length=2, max_length=2)]


class _ProfileFile(Strict):
    shape: Literal["rectangle", "arch", "trapezoid", "polygon"] = Field(
        description='"rectangle", "arch", "trapezoid" or "polygon"')
    width: float | None = Field(None, description="width, mm (rectangle, arch)")
    height: float | None = Field(None, description="height, mm (rectangle, trapezoid)")
    wall_height: float | None = Field(None, description="arch: height of the straight walls, mm")
    rise: float | None = Field(None, description="arch: height of the arch above the walls, mm, <= width / 2")
    bottom_width: float | None = Field(None, description="trapezoid: floor width, mm")
    top_width: float | None = Field(None, description="trapezoid: roof width, mm")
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
        return self


class _PlacementFile(Strict):
    floor: float | None = Field(None, description="y of the section floor in the machine frame, mm")
    centre: float = Field(0.0, description="z of the section centre line in the machine frame, mm")
    heading: float = Field(0.0, description="machine heading from the tunnel axis, rad")


class _RateFile(Strict):
    rate: float = Field(description="largest |rate|, mm/s > 0")
    accel: float = Field(description="largest |acceleration|, mm/s^2 > 0")


class _PlanFile(Strict):
    margin: float = Field(0.0, description="how far inside the design outline the head stays, mm >= 0")
    step: float | None = Field(None, description="largest height between passes, mm (default: 0.8 x the height of "
                                                 "the band the head cuts at web)")
    web: float | None = Field(None, description="how deep the head cuts, mm (default: its whole radius; roadheader "
                                                "cut plans at its --web)")
    start: Literal["floor", "roof"] = Field("floor", description='"floor" (passes upwards) or "roof"')
    l_S: float | None = Field(None, description="sleeve stroke while sweeping, mm (default: the full extension, "
                                                "limits.l_S max)")
    overcut_tolerance: float = Field(0.0, description="how far the head outline may cross the design line at any "
                                                      "instant of the run, mm >= 0 (0: never)")
    standoff: float = Field(0.1, description="clearance the planned path keeps from the line (+ tolerance), mm > 0")
    finish: bool = Field(True, description="contour finish: trace the parts of the line the S-sweep leaves")
    omega3: float = Field(2.1, description="head speed while cutting, rad/s (the paper's)")
    dt: float = Field(0.05, description="time step of the setpoints and the simulation, s >= 1e-4")
    sample: float = Field(0.5, description="time between the head outlines that make up the cut, s >= 1e-3")
    H: _RateFile | None = Field(None, description="slew rack limits (default: the paper's 37.5 mm/s, 3.75 mm/s^2)")
    l_Y: _RateFile | None = Field(None, description="lift cylinder limits (default: the paper's 5 mm/s, 0.5 mm/s^2)")

    def build(self, source: str) -> PlanOptions:
        rates = {k: build(lambda r=getattr(self, k): RateLimits(r.rate, r.accel), source, f"plan.{k}")
                 if getattr(self, k) is not None else RateLimits(*PAPER_RATES[k]) for k in ("H", "l_Y")}
        return build(lambda: PlanOptions(self.margin, self.step, self.start, self.l_S, self.overcut_tolerance,
                                         self.standoff, self.finish, self.omega3, self.dt, self.sample, **rates,
                                         web=self.web),
                     source, "plan")


class _SectionFile(Strict):
    name: str = Field(min_length=1, description="section name")
    notes: list[str] = Field([], description="what the section assumes, one sentence each")
    profile: _ProfileFile
    placement: _PlacementFile = _PlacementFile()
    plan: _PlanFile | None = None


def read_points_csv(path: Path, source: str) -> list[tuple[float, float]]:
    """The (u, v) points of a polygon outline CSV (header ``u,v``); one-line errors name the file and row."""
    try:
        if path.stat().st_size > MAX_FILE_BYTES:
            raise InputError(f"{path}: {path.stat().st_size} bytes; an outline has at most {MAX_FILE_BYTES}")
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"{source}: profile.file: cannot read {path}: {exc}") from None
    except ValueError:  # a NUL in the file name
        raise InputError(f"{source}: profile.file: {str(path)!r:.80} is not a file name (it holds a NUL "
                         "character)") from None
    if not rows or [h.strip() for h in rows[0]][:2] != ["u", "v"]:
        raise InputError(f"{path}: need a header row 'u,v' and then one point (mm) per row")
    points = []
    for i, row in enumerate(rows[1:], start=1):
        try:
            u, v = (float(x) for x in row[:2])
        except ValueError:
            raise InputError(f"{path}: row {i} (line {i + 1}): {row!r:.60} is not two numbers u, v") from None
        points.append((u, v))
    if len(points) < 3:
        raise InputError(f"{path}: a polygon needs at least 3 points, got {len(points)}")
    return points


def section_from_file_data(data: dict, source: str, base: Path | None = None) -> Section:
    """Build a :class:`Section` from parsed TOML; ``base`` is the directory relative file names start from."""
    spec = validate(_SectionFile, data, source)
    p = spec.profile
    if p.shape == "rectangle":
        make = lambda: rectangle(p.width, p.height)  # noqa: E731
    elif p.shape == "trapezoid":
        make = lambda: trapezoid(p.bottom_width, p.top_width, p.height)  # noqa: E731
    elif p.shape == "arch":
        make = lambda: arch(p.width, p.wall_height, p.rise)  # noqa: E731
    else:
        points = p.points if p.points is not None else read_points_csv((base or Path(".")) / p.file, source)
        make = lambda: polygon(points)  # noqa: E731
    outline = build(make, source, "profile")
    pl = spec.placement
    plan = spec.plan.build(source) if spec.plan is not None else None
    return build(lambda: Section(spec.name, outline, pl.floor, pl.centre, pl.heading, source, plan), source,
                 "placement")
