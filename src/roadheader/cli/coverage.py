"""``roadheader coverage``: the reachable envelope against a design section."""

from __future__ import annotations

from pathlib import Path

import click

from .app import cli, perform


@cli.command("coverage")
@click.option("--machine", "-m", "machine_spec", required=True, help="Machine TOML file or preset (with [limits]).")
@click.option("--section", "section_spec", required=True, help="Section TOML file or preset (rect-4.5x3.5, arch-5x4).")
@click.option("--out", "-o", "out_dir", required=True, type=click.Path(path_type=Path), help="Directory for figures.")
def coverage_cmd(machine_spec: str, section_spec: str, out_dir: Path) -> None:
    """What the machine can cut of a design section from where it stands: face and side views, areas."""
    from ..runs.coverage import CoverageRequest, coverage_job

    perform(coverage_job, CoverageRequest(machine=machine_spec, section=section_spec, out=out_dir))
