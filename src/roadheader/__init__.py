"""roadheader: kinematics of horizontal-axis roadheaders (Bai, Ma, Ge 2016, reconstructed in MODEL.md)."""

from .errors import (
    ConvergenceError, InputError, LimitError, NonFiniteError, ProfileError, RoadheaderError, RowError,
    SingularPoseError, UnreachableError,
)
from .kinematics import ForwardResult, States, forward, make_states
from .loop import reachable_interval, solve_loop
from .machine import Geometry, Limits, Machine, load_machine
from .ik import UnreachableTargetError, inverse
from .plan import plan_section
from .scenario import Scenario, load_scenario
from .section import Section, load_section
from .simulation import Simulation, simulate

__version__ = "0.1.0"

__all__ = [
    "ConvergenceError", "ForwardResult", "Geometry", "InputError", "LimitError", "Limits", "Machine",
    "NonFiniteError", "ProfileError", "RoadheaderError", "RowError", "SingularPoseError", "States", "UnreachableError",
    "Scenario", "Section", "Simulation", "UnreachableTargetError", "forward", "inverse", "load_section", "plan_section", "load_machine", "load_scenario", "make_states", "reachable_interval",
    "simulate", "solve_loop",
]
