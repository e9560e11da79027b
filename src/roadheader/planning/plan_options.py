"""How a section is to be cut: the options of :func:`~roadheader.planning.plan.plan_section` (the ``[plan]``
table of a section file, :mod:`roadheader.io.schemas.section`).  Lengths mm, times s, angles rad."""

from __future__ import annotations

from dataclasses import dataclass, field

from .. import checks
from ..errors import InputError
from ..model.bounds import MAX_ANGULAR_RATE, MAX_LENGTH, MAX_LINEAR_ACCEL, MAX_LINEAR_RATE, MAX_TIME

#: The paper's section-8 cruise rates (mm/s) and accelerations (mm/s^2): the default actuator limits.
PAPER_RATES = {"H": (37.5, 3.75), "l_Y": (5.0, 0.5), "l_S": (10.0, 1.0)}
#: The finest time steps a plan may ask for, s (finer is noise for a machine moving at mm/s).
MIN_DT = 1e-4
MIN_SAMPLE = 1e-3


@dataclass(frozen=True)
class RateLimits:
    """An actuator's largest ``|rate|`` (mm/s) and ``|acceleration|`` (mm/s^2), both > 0."""

    rate: float
    accel: float

    def __post_init__(self):
        object.__setattr__(self, "rate", checks.real(self.rate, "rate", unit="mm/s", lo=0.0, lo_open=True,
                                                     hi=MAX_LINEAR_RATE))
        object.__setattr__(self, "accel", checks.real(self.accel, "accel", unit="mm/s^2", lo=0.0, lo_open=True,
                                                      hi=MAX_LINEAR_ACCEL))


@dataclass(frozen=True)
class PlanOptions:
    """``margin``: how far inside the design outline the head stays; ``step``: the largest height between
    passes (None: 0.8 x the height of the band the head cuts, :func:`~roadheader.planning.workspace.cut_band` of its
    largest tip radius at ``web``); ``web``: how deep the head cuts into the face, mm (None: its whole radius, the
    face-view outline; a shallow web cuts a band ``2 sqrt(2 r web - web^2)`` high, and the plan's coverage counts
    that band); ``start``: "floor" (passes upwards) or "roof";
    ``l_S``: the sleeve stroke while sweeping (None: the full extension, limits.l_S max); ``overcut_tolerance``: how
    far the head outline may cross the design line at any instant of the run, mm (0: never);
    ``standoff``: the clearance the path keeps from the line (+ tolerance), mm, so that the motion between
    its samples cannot cross it (checked on the run, and quadrupled when it does); ``finish``: trace the
    parts of the line the S-sweep leaves (contour finish); ``omega3``: head speed while
    cutting, rad/s; ``dt``: time step of the setpoints and the simulation; ``sample``: time between the head
    outlines that make up the cut; ``H``, ``l_Y``: actuator limits (default: the paper's section-8 values)."""

    margin: float = 0.0
    step: float | None = None
    start: str = "floor"
    l_S: float | None = None
    overcut_tolerance: float = 0.0
    standoff: float = 0.1
    finish: bool = True
    omega3: float = 2.1
    dt: float = 0.05
    sample: float = 0.5
    H: RateLimits = field(default_factory=lambda: RateLimits(*PAPER_RATES["H"]))
    l_Y: RateLimits = field(default_factory=lambda: RateLimits(*PAPER_RATES["l_Y"]))
    web: float | None = None

    def __post_init__(self):
        put = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 -- frozen: fields are set once, here
        put("margin", checks.real(self.margin, "margin", unit="mm", lo=0.0, hi=MAX_LENGTH))
        if self.step is not None:
            put("step", checks.real(self.step, "step", unit="mm", lo=0.0, lo_open=True, hi=MAX_LENGTH))
        if self.web is not None:
            put("web", checks.real(self.web, "web", unit="mm", lo=0.0, lo_open=True, hi=MAX_LENGTH))
        checks.choice(self.start, "start", ("floor", "roof"))
        if self.l_S is not None:
            put("l_S", checks.real(self.l_S, "l_S", unit="mm", lo=-MAX_LENGTH, hi=MAX_LENGTH))
        put("overcut_tolerance", checks.real(self.overcut_tolerance, "overcut_tolerance", unit="mm", lo=0.0,
                                             hi=MAX_LENGTH))
        put("standoff", checks.real(self.standoff, "standoff", unit="mm", lo=0.0, lo_open=True, hi=MAX_LENGTH))
        if not isinstance(self.finish, bool):
            raise InputError(f"finish must be true or false, got {self.finish!r}", key="finish")
        put("omega3", checks.real(self.omega3, "omega3", unit="rad/s", lo=-MAX_ANGULAR_RATE, hi=MAX_ANGULAR_RATE))
        put("dt", checks.real(self.dt, "dt", unit="s", lo=MIN_DT, hi=MAX_TIME))
        put("sample", checks.real(self.sample, "sample", unit="s", lo=MIN_SAMPLE, hi=MAX_TIME))
        for k in ("H", "l_Y"):
            if not isinstance(getattr(self, k), RateLimits):
                raise InputError(f"{k} must be RateLimits(rate, accel)", key=k)
