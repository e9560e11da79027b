"""The ik job: actuator strokes and rates for target points, written as ``fk``'s input."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError, RowError
from ..io.tables import CsvTable, output_format, write_table
from ..kinematics.inverse import COND_WARN, IKResult, Point, inverse
from ..model.machine import Machine

TARGET_NAMES = ("x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az")


def _triple(table: CsvTable, prefix: str) -> np.ndarray | None:
    names = [f"{prefix}{c}" for c in "xyz"]
    given = [k for k in names if k in table.numeric]
    if not given:
        return None
    if len(given) < 3:
        raise InputError(f"{table.path}: line 1: columns {', '.join(given)} given without "
                         f"{', '.join(k for k in names if k not in given)}; give all three or none")
    return np.stack([table.numeric[k] for k in names], axis=-1)


def ik_job(out_path: Path, tmp: Path, machine: Machine, table: CsvTable, point: Point | None,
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
