"""``roadheader coverage``: the reachable envelope against a design section."""

from __future__ import annotations

from pathlib import Path

import click

from ..io.loaders import load_machine, load_section
from ..io.staging import Outputs
from .app import cli, echo


@cli.command("coverage")
@click.option("--machine", "-m", "machine_spec", required=True, help="Machine TOML file or preset (with [limits]).")
@click.option("--section", "section_spec", required=True, help="Section TOML file or preset (rect-4.5x3.5, arch-5x4).")
@click.option("--out", "-o", "out_dir", required=True, type=click.Path(path_type=Path), help="Directory for figures.")
def coverage_cmd(machine_spec: str, section_spec: str, out_dir: Path) -> None:
    """What the machine can cut of a design section from where it stands: face and side views, areas."""
    from ..runs.coverage import coverage_job, coverage_lines

    machine, section = load_machine(machine_spec), load_section(section_spec)
    with Outputs() as out:
        cov = coverage_job(out.directory(out_dir), machine, section)
    for line in coverage_lines(cov):
        echo(line)
    echo(f"  wrote {out_dir / 'coverage_face.png'}, coverage_side.png, coverage.csv")
