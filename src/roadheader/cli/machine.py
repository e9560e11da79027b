"""``roadheader machine show``: inspect a machine description."""

from __future__ import annotations

from pathlib import Path

import click

from .app import PRESET, cli, perform


@cli.group("machine")
def machine_group() -> None:
    """Inspect machine descriptions."""


@machine_group.command("show")
@click.argument("machine_spec", default=PRESET, required=False)
@click.option("--picks-csv", type=click.Path(path_type=Path), help="Write every pick (name, r1, axis, radius) as CSV.")
@click.option("--figures", "figures_dir", type=click.Path(path_type=Path),
              help="Write the head layout (unrolled) and the head in 3-D as PNGs into this directory.")
def machine_show(machine_spec: str, picks_csv: Path | None, figures_dir: Path | None) -> None:
    """Print a machine's geometry, reachable l_Y interval and theta2 range, branch, limits, picks and assumptions."""
    from ..runs.machine import MachineShowRequest, machine_show_job

    perform(machine_show_job, MachineShowRequest(machine=machine_spec, picks_csv=picks_csv, figures=figures_dir))
