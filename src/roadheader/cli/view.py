"""``roadheader view``: the interactive offline 3-D view."""

from __future__ import annotations

from pathlib import Path

import click

from .app import PRESET, cli, machine_option, perform


@cli.command("view")
@machine_option
@click.option("--scenario", "-s", "scenario_spec", default=None, help="Scenario TOML file or preset [default: paper-2016].")
@click.option("--results", "results_path", type=click.Path(path_type=Path), default=None,
              help="A results .csv/.parquet of simulate or fk (of this machine) instead of a scenario.")
@click.option("--section", "section_spec", default=None, help="Add the face view of this section (machine needs [limits]).")
@click.option("--out", "-o", "out_path", required=True, type=click.Path(path_type=Path), help="The .html file to write.")
def view_cmd(machine_spec: str, scenario_spec: str | None, results_path: Path | None, section_spec: str | None,
             out_path: Path) -> None:
    """Write one self-contained HTML page (works offline) with the machine in 3-D, animated through a run."""
    from ..runs.view import ViewRequest, view_job

    perform(view_job, ViewRequest(machine=machine_spec, out=out_path, scenario=scenario_spec, results=results_path,
                                  section=section_spec, default_scenario=PRESET))
