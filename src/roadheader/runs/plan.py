"""The plan job: the sweep that cuts a section, its setpoints (fk input), waypoints, the simulated run and the
coverage it achieves."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..cutting.plan import Plan, plan_coverage, plan_section
from ..cutting.section import Section
from ..cutting.workspace import Coverage
from ..io.tables import write_table
from ..model.machine import Machine
from ..motion.simulation import actuator_states
from .simulate import RunReport, write_run


@dataclass
class PlanReport:
    plan: Plan
    cut: Coverage
    full: Coverage
    run: RunReport


def plan_job(tmp: Path, machine: Machine, section: Section, fmt: str = "csv", threads: int = 1) -> PlanReport:
    """Plan ``section`` and write ``setpoints.csv``, ``waypoints.csv``, the run's results and figures,
    ``plan_face.png`` and ``coverage.csv`` into ``tmp``."""
    from ..viz.plots import figure_face_view

    plan = plan_section(machine, section)
    cut, full = plan_coverage(machine, plan)
    scenario = plan.scenario
    t = scenario.time_grid()
    write_table(tmp / "setpoints.csv", "csv", {"t": t, **actuator_states(scenario, t)})
    write_table(tmp / "waypoints.csv", "csv", {
        "u": plan.waypoints[:, 0], "v": plan.waypoints[:, 1], "H": plan.H, "l_Y": plan.l_Y,
        "l_S": np.full(len(plan.H), plan.l_S)})
    run = write_run(tmp, machine, scenario, fmt, "closed-form", threads)
    figure_face_view(cut, f"{machine.name}: plan for {section.name}", path=plan.waypoints,
                     cut_label="cut by the plan", beyond_label="over-cut").savefig(tmp / "plan_face.png", dpi=120)
    write_table(tmp / "coverage.csv", "csv", {k: [v] for k, v in cut.summary().items()})
    return PlanReport(plan, cut, full, run)


def plan_lines(report: PlanReport, section: Section, machine: Machine) -> list[str]:
    from .coverage import coverage_line

    plan, cut = report.plan, report.cut
    reachable = report.full.covered.area
    return [f"plan for {section.name} ({section.source}) on {machine.name}: {len(plan.waypoints) // 2} passes, "
            f"sleeve at l_S = {plan.l_S:g} mm, margin {plan.options.margin:g} mm",
            f"  cutting time {plan.duration:.1f} s; bound by " + ", ".join(
                f"{k} {v:.1f} s" for k, v in plan.binding().items()),
            coverage_line(cut, "plan"),
            f"  of the reachable design area ({reachable / 1e6:.3f} m^2) the plan cuts "
            f"{100 * cut.covered.area / reachable:.3f}%"]
