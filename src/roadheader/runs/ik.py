"""The ik job: actuator strokes and rates for target points, written as ``fk``'s input."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dataclasses import dataclass

from ..errors import InputError, RowError
from ..io.loaders import load_machine
from ..io.staging import Outputs
from ..io.tables import CsvTable, output_format, read_table_csv, write_table
from ..kinematics.inverse import COND_WARN, IKResult, Point, inverse, pick_point
from ..model.machine import Machine
from .job import Outcome, Progress, size_text

TARGET_NAMES = ("x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az")


@dataclass(frozen=True)
class IkRequest:
    """``roadheader ik``: the machine (file or preset), the targets CSV, the output file, and the point driven to
    the targets (the head centre O3, or ``pick`` at head angle ``theta3`` rad)."""

    machine: str
    targets: Path
    out: Path
    pick: str | None = None
    theta3: float = 0.0
    keep_going: bool = False


def ik_job(req: IkRequest, out: Outputs, progress: Progress) -> Outcome:
    """Solve the targets of ``req.targets`` into ``req.out`` (staged through ``out``)."""
    output_format(req.out, None)
    machine = load_machine(req.machine)
    table = read_table_csv(req.targets, required=("x", "y", "z"), numeric=TARGET_NAMES,
                           what="target points x, y, z (mm)")
    done = Outcome(warnings=list(table.warnings))
    point = pick_point(machine, req.pick, req.theta3) if req.pick is not None else None
    tmp = out.file(req.out)
    res = write_ik(req.out, tmp, machine, table, point, req.keep_going)
    done.lines.append(f"wrote {req.out}: {table.n_rows} rows of actuator states (fk input), "
                      f"{size_text(tmp.stat().st_size)}")
    if res.bad.any():
        first = min((err for _, err in res.issues), key=lambda err: err.index)
        done.warnings.append(f"{req.targets}: {int(res.bad.sum())} of {len(res.bad)} targets are unreachable; their "
                             f"rows are NaN (first: row {first.index + 1}: {first})")
    message = cond_warning(res, req.targets)
    if message:
        done.warnings.append(message)
    done.report = res
    return done


def _triple(table: CsvTable, prefix: str) -> np.ndarray | None:
    names = [f"{prefix}{c}" for c in "xyz"]
    given = [k for k in names if k in table.numeric]
    if not given:
        return None
    if len(given) < 3:
        raise InputError(f"{table.path}: line 1: columns {', '.join(given)} given without "
                         f"{', '.join(k for k in names if k not in given)}; give all three or none")
    return np.stack([table.numeric[k] for k in names], axis=-1)


def write_ik(out_path: Path, tmp: Path, machine: Machine, table: CsvTable, point: Point | None,
             keep_going: bool) -> IKResult:
    """Solve the targets of ``table`` and write fk-compatible rows to ``tmp`` (the staged ``out_path``)."""
    try:
        res = inverse(machine, _triple(table, ""), _triple(table, "v"), _triple(table, "a"), point=point,
                      errors="nan" if keep_going else "raise")
    except RowError as exc:
        raise exc.relocated(f"{table.path}: row {exc.index + 1} (line {exc.index + 2}): ", exc.index) from None
    # Target columns are carried as target_*, so that the output chains into fk without name clashes.
    out = {(f"target_{k}" if k in TARGET_NAMES else k): table.column(k) for k in table.header}
    out.update({k: v for k, v in res.states().items() if k != "theta3" or point is not None})
    out["cond"] = res.cond
    write_table(tmp, output_format(out_path, None), out, shown=out_path)
    return res


def cond_warning(res: IKResult, path: Path) -> str | None:
    """A warning for the most ill-conditioned target, when its Jacobian's condition number exceeds COND_WARN."""
    finite = np.isfinite(res.cond)
    if not finite.any() or res.cond[finite].max() <= COND_WARN:
        return None
    i = int(np.nanargmax(res.cond))
    return f"{path}: row {i + 1}: near-singular pose (Jacobian condition number {res.cond[i]:.3g})"
