"""``roadheader ik``: inverse kinematics of target points."""

from __future__ import annotations

from pathlib import Path

import click

from .app import cli, perform


@cli.command("ik")
@click.option("--machine", "-m", "machine_spec", required=True, help="Machine TOML file or preset.")
@click.option("--targets", "targets_path", required=True, type=click.Path(path_type=Path),
              help="CSV with columns x, y, z (mm, inertial frame) and optional vx, vy, vz, ax, ay, az.")
@click.option("--out", "-o", "out_path", required=True, type=click.Path(path_type=Path), help="Output .csv or .parquet.")
@click.option("--pick", default=None, help="Drive this pick (at --theta3) to the targets instead of the head centre O3.")
@click.option("--theta3", type=float, default=0.0, show_default=True, help="Head angle for --pick, rad.")
@click.option("--keep-going", is_flag=True, help="Unreachable targets give NaN rows instead of failing the run.")
def ik_cmd(machine_spec: str, targets_path: Path, out_path: Path, pick: str | None, theta3: float,
           keep_going: bool) -> None:
    """Inverse kinematics: actuator strokes (and rates) for target points; the output is fk's input."""
    from ..runs.ik import IkRequest, ik_job

    perform(ik_job, IkRequest(machine=machine_spec, targets=targets_path, out=out_path, pick=pick, theta3=theta3,
                              keep_going=keep_going))
