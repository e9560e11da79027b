"""``roadheader view``: the interactive offline 3-D view."""

from __future__ import annotations

from pathlib import Path

import click

from ..errors import InputError
from ..io.loaders import load_machine, load_scenario
from ..io.staging import Outputs
from .app import PRESET, cli, echo, machine_option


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
    from ..runs.view import results_page, scenario_page

    if out_path.suffix.lower() not in (".html", ".htm"):
        raise InputError(f"{out_path}: the view is an HTML page; give a file name ending in .html")
    if scenario_spec is not None and results_path is not None:
        raise InputError("give --scenario or --results, not both")
    machine = load_machine(machine_spec)
    if results_path is not None:
        page = results_page(machine, results_path, section_spec)
    else:
        page = scenario_page(machine, load_scenario(scenario_spec or PRESET), section_spec)
    with Outputs() as out:
        out.file(out_path).write_text(page, encoding="utf-8")
    echo(f"wrote {out_path} ({len(page.encode('utf-8')) / 1e6:.1f} MB); open it in a browser, no network needed")
