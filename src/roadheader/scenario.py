"""Scenarios: how long to simulate, at which time step, and one motion profile per actuator; their TOML format.

A scenario file::

    name = "paper-2016"
    duration = 40.0            # s
    dt = 0.01                  # s; the grid is t = 0, dt, 2 dt, ... <= duration

    [actuators.H]              # slew rack, mm  (or [actuators.theta1] in rad)
    profile = "trapezoid"      # rest to rest: accelerate, cruise, decelerate
    start = 0.0
    accel = 3.75               # mm/s^2 ... or end = 1125.0 (not both, unless they agree)
    t_accel = 10.0             # s
    t_cruise = 20.0
    t_decel = 10.0
    t_start = 0.0              # optional

    [actuators.l_Y]            # lift cylinder, mm
    profile = "hold"
    value = 2096.0

    [actuators.theta3]         # cutting head, rad (optional: default hold at 0)
    profile = "constant-rate"
    start = 0.0
    rate = 2.1                 # rad/s
    accel = 0.0                # rad/s^2, optional

``l_Y``, ``l_S`` and one of ``H`` / ``theta1`` are required.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from .config import Strict, read_toml, validate
from .errors import ProfileError
from .profiles import ConstantRate, Profile, Trapezoid


class _TrapezoidFile(Strict):
    profile: Literal["trapezoid"]
    start: float = Field(description="position at rest before t_start (mm or rad)")
    accel: float | None = Field(None, description="acceleration of the first phase (per s^2), or give end")
    end: float | None = Field(None, description="position at rest after the last phase, or give accel")
    t_accel: float = Field(gt=0, description="acceleration phase, s > 0")
    t_cruise: float = Field(ge=0, description="cruise phase, s >= 0")
    t_decel: float = Field(gt=0, description="deceleration phase, s > 0")
    t_start: float = Field(0.0, description="time the motion starts, s")

    @model_validator(mode="after")
    def _either(self):
        if self.accel is None and self.end is None:
            raise ValueError("a trapezoid needs accel or end (or both, if they agree)")
        return self

    def build(self) -> Trapezoid:
        times = (self.t_accel, self.t_cruise, self.t_decel, self.t_start)
        if self.end is None:
            return Trapezoid(self.start, self.accel, *times)
        if self.accel is None:
            return Trapezoid.from_end(self.start, self.end, *times)
        return Trapezoid.checked(self.start, self.accel, self.end, *times)


class _ConstantRateFile(Strict):
    profile: Literal["constant-rate"]
    start: float = Field(0.0, description="position at t_start (mm or rad)")
    rate: float = Field(description="rate at t_start (per s)")
    accel: float = Field(0.0, description="constant acceleration (per s^2)")
    t_start: float = Field(0.0, description="reference time, s")

    def build(self) -> ConstantRate:
        return ConstantRate(self.start, self.rate, self.accel, self.t_start)


class _HoldFile(Strict):
    profile: Literal["hold"]
    value: float = Field(description="constant position (mm or rad)")

    def build(self) -> ConstantRate:
        return ConstantRate(start=self.value)


_ProfileFile = Annotated[_TrapezoidFile | _ConstantRateFile | _HoldFile, Field(discriminator="profile")]
_TAGS = frozenset({"trapezoid", "constant-rate", "hold"})


class _ActuatorsFile(Strict):
    H: _ProfileFile | None = Field(None, description="slew rack displacement, mm")
    theta1: _ProfileFile | None = Field(None, description="slew angle, rad")
    l_Y: _ProfileFile = Field(description="lift-cylinder length, mm")
    l_S: _ProfileFile = Field(description="slip-sleeve stroke, mm")
    theta3: _ProfileFile | None = Field(None, description="cutting-head angle, rad")

    @model_validator(mode="after")
    def _one_slew(self):
        if (self.H is None) == (self.theta1 is None):
            raise ValueError("give exactly one slew profile: [actuators.H] (mm) or [actuators.theta1] (rad)")
        return self


class _ScenarioFile(Strict):
    name: str = Field(min_length=1, description="scenario name")
    duration: float = Field(gt=0, description="simulated time, s > 0")
    dt: float = Field(gt=0, description="time step, s > 0")
    actuators: _ActuatorsFile

    @model_validator(mode="after")
    def _step(self):
        if self.dt > self.duration:
            raise ValueError(f"dt = {self.dt} s is longer than duration = {self.duration} s")
        return self


#: What a preset's keys cannot say: where its values come from.
PRESET_NOTES = {
    "paper-2016": (
        "Section 8 of Bai, Ma, Ge (2016) as MODEL.md reconstructs it: each cylinder accelerates for 10 s, "
        "cruises 20 s and decelerates 10 s at the stated accelerations (H 3.75, l_S 1, l_Y 0.5 mm/s^2) "
        "from H = 0, l_S = 1538, l_Y = 2096 mm; head at omega3 = 2.1 rad/s.",
        "The paper's stated end positions (H 1500, l_S 1938, l_Y 2296 mm) are each 4/3 of the stroke its "
        "accelerations and times give; the stated accelerations are kept, so H, l_S, l_Y end at 1125, 1838, "
        "2246 mm (preset paper-2016-ends keeps the end positions instead).",
        "The paper gives no time step: dt = 0.01 s is assumed (300 samples per head revolution).",
    ),
    "paper-2016-ends": (
        "Section 8 of Bai, Ma, Ge (2016) with its stated end positions (H 1500, l_S 1938, l_Y 2296 mm) and "
        "phase times 10/20/10 s kept, so the accelerations are 4/3 of the stated ones (5, 4/3, 2/3 mm/s^2).",
        "The paper gives no time step: dt = 0.01 s is assumed.",
    ),
}


@dataclass(frozen=True)
class Scenario:
    """Duration and step (s) and a profile per actuator.

    ``profiles`` maps ``"H"`` or ``"theta1"``, ``"l_Y"``, ``"l_S"``, ``"theta3"`` to a
    :mod:`~roadheader.profiles` profile in that actuator's units.
    """

    name: str
    duration: float
    dt: float
    profiles: dict[str, Profile]
    source: str = "(in memory)"
    notes: tuple[str, ...] = field(default=())

    @property
    def slew(self) -> str:
        """``"H"`` or ``"theta1"``: how this scenario drives the slew."""
        return "H" if "H" in self.profiles else "theta1"

    def time_grid(self) -> np.ndarray:
        """``t = i dt`` for i = 0, 1, ... while ``t <= duration`` (to 1e-9 dt), shape ``(n_states,)`` s."""
        n = int(np.floor(self.duration / self.dt + 1e-9)) + 1
        return np.arange(n) * self.dt


def scenario_from_file_data(data: dict, source: str, preset: str | None = None) -> Scenario:
    """Build a :class:`Scenario` from parsed TOML; ``source`` names it in errors."""
    spec = validate(_ScenarioFile, data, source, tags=_TAGS)
    profiles = {}
    for key in ("H", "theta1", "l_Y", "l_S", "theta3"):
        given = getattr(spec.actuators, key)
        if given is None:
            continue
        try:
            profiles[key] = given.build()
        except ProfileError as exc:
            raise ProfileError(f"{source}: actuators.{key}: {exc}") from None
    profiles.setdefault("theta3", ConstantRate())
    return Scenario(spec.name, spec.duration, spec.dt, profiles, source, PRESET_NOTES.get(preset, ()))


def load_scenario(spec: str | Path) -> Scenario:
    """Load a scenario TOML file or a preset by name (``paper-2016``, ``paper-2016-ends``)."""
    data, source, is_preset = read_toml(spec, "scenario")
    return scenario_from_file_data(data, source, preset=str(spec) if is_preset else None)

