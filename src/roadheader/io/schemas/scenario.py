"""The scenario file (TOML): its keys, and their translation into a :class:`~roadheader.motion.scenario.Scenario`.

::

    name = "paper-2016"
    duration = 40.0            # s
    dt = 0.01                  # s; the grid is t = 0, dt, 2 dt, ... <= duration
    notes = ["..."]            # optional: what the scenario assumes (printed with every run)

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

from typing import Annotated, Literal

from pydantic import Field, model_validator

from ...motion.profiles import ConstantRate, Trapezoid
from ...motion.scenario import Scenario
from ..tomlfile import Strict, build, validate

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
    duration: float = Field(description="simulated time, s > 0")
    dt: float = Field(description="time step, s, 0 < dt <= duration")
    notes: list[str] = Field([], description="what the scenario assumes, one sentence each")
    actuators: _ActuatorsFile


def scenario_from_file_data(data: dict, source: str) -> Scenario:
    """Build a :class:`Scenario` from parsed TOML; ``source`` names it in errors."""
    spec = validate(_ScenarioFile, data, source, tags=_TAGS)
    profiles = {}
    for key in ("H", "theta1", "l_Y", "l_S", "theta3"):
        given = getattr(spec.actuators, key)
        if given is not None:
            profiles[key] = build(given.build, source, f"actuators.{key}")
    return build(lambda: Scenario(spec.name, spec.duration, spec.dt, profiles, source, tuple(spec.notes)), source)
