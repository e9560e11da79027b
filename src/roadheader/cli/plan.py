"""``roadheader plan``: plan the cut of a section."""

from __future__ import annotations

from pathlib import Path

import click

from ..io.loaders import load_machine, load_section
from ..io.staging import Outputs
from .app import cli, echo, format_option, threads_option, threads_used


@cli.command("plan")
@click.option("--machine", "-m", "machine_spec", required=True, help="Machine TOML file or preset (with [limits]).")
@click.option("--section", "section_spec", required=True, help="Section TOML file or preset; its [plan] sets options.")
@click.option("--out", "-o", "out_dir", required=True, type=click.Path(path_type=Path),
              help="Directory for setpoints.csv, waypoints.csv, the simulated results and the figures.")
@format_option
@threads_option
def plan_cmd(machine_spec: str, section_spec: str, out_dir: Path, fmt: str, threads: int) -> None:
    """Plan the S-shaped sweep that cuts a section, write fk-compatible setpoints, simulate them, report coverage."""
    from ..runs.plan import plan_job, plan_lines

    machine, section = load_machine(machine_spec), load_section(section_spec)
    with Outputs() as out:
        report = plan_job(out.directory(out_dir), machine, section, fmt, threads_used(threads))
    for line in plan_lines(report, section, machine):
        echo(line)
    echo(f"  wrote {out_dir}/setpoints.csv (fk input), waypoints.csv, results.{fmt}, pick_extremes.csv, "
         f"coverage.csv, plan_face.png, plan_motion.png")
