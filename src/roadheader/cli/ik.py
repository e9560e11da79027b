"""``roadheader ik``: inverse kinematics of target points."""

from __future__ import annotations

from pathlib import Path

import click

from ..io.loaders import load_machine
from ..io.staging import Outputs
from ..io.tables import output_format, read_table_csv
from .app import cli, warn, warn_bad_rows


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
    from ..kinematics.inverse import pick_point
    from ..runs.ik import TARGET_NAMES, cond_warning, ik_job

    output_format(out_path, None)
    machine = load_machine(machine_spec)
    table = read_table_csv(targets_path, required=("x", "y", "z"), numeric=TARGET_NAMES,
                           what="target points x, y, z (mm)")
    for w in table.warnings:
        warn(w)
    point = pick_point(machine, pick, theta3) if pick is not None else None
    with Outputs() as out:
        res = ik_job(out_path, out.file(out_path), machine, table, point, keep_going)
    warn_bad_rows(targets_path, res.bad, res.issues, "targets are unreachable; their rows are NaN")
    message = cond_warning(res, targets_path)
    if message:
        warn(message)
