"""The coverage job: what the machine can cut of a section from where it stands (face and side views)."""

from __future__ import annotations

from pathlib import Path

from ..cutting.section import Section
from ..cutting.workspace import Coverage, envelope, head_centre_reach, section_coverage, side_view
from ..io.tables import write_table
from ..model.machine import Machine


def coverage_job(tmp: Path, machine: Machine, section: Section) -> Coverage:
    """``coverage_face.png``, ``coverage_side.png`` and ``coverage.csv`` into ``tmp``."""
    from ..viz.plots import figure_face_view, figure_side_view

    env = envelope(machine, heading=section.heading)
    cov = section_coverage(machine, section, env)
    side_env = envelope(machine, view=side_view, heading=section.heading)
    reach = head_centre_reach(machine, heading=section.heading)
    side_reach = head_centre_reach(machine, view=side_view, heading=section.heading)
    figure_face_view(cov, f"{machine.name} in {section.name}: face view", reach=reach).savefig(
        tmp / "coverage_face.png", dpi=120)
    top = cov.floor + section.outline.bounds[3]
    figure_side_view(side_env, side_reach, (cov.floor, top), f"{machine.name}: side view").savefig(
        tmp / "coverage_side.png", dpi=120)
    write_table(tmp / "coverage.csv", "csv", {k: [v] for k, v in cov.summary().items()})
    return cov


def coverage_line(cov: Coverage, what: str) -> str:
    s = cov.summary()
    return (f"  section {s['section_m2']:.3f} m^2 (floor at y = {cov.floor:.1f} mm): the {what} covers "
            f"{100 * s['covered_fraction']:.3f}%, leaves {s['uncovered_m2']:.4f} m^2 uncut, "
            f"over-cuts {s['overcut_m2']:.4f} m^2")
