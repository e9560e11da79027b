"""Running a study on Dask: one task per design, results written as they complete, a study resumed where it
stopped.

**Engine.**  :func:`connect` gives a ``distributed.Client``: to a ``LocalCluster`` on this machine (worker
processes with one thread each), or to an existing cluster by address, scheduler file or the
``DASK_SCHEDULER_ADDRESS`` variable (started with ``dask scheduler`` / ``dask worker``, or Dask's deployers for
Kubernetes and HPC).  Each task builds its design from the base files' data it is sent (workers need no
shared file system), runs it single-threaded (the compiled kernels' serial drivers: numba's threading layer is
not entered, so concurrent tasks in one process are safe too) and returns one row.

**Output directory.**  ``DIR/study.json`` says which study it holds (its identity hash).  Every finished design
is written at once to ``DIR/designs/<id>.parquet`` (to a temporary name, then renamed: a kill loses at most the
designs in flight, never half a file); ``DIR/sweep.parquet`` is all of them in study order, rewritten (the same
way) at the end.  A run into a DIR of the same study skips the designs already there; a DIR of another study
is an error unless ``force``, which empties it first.  A design whose files do not validate is a row with
``status`` ``invalid``, one that raises while it runs (a stroke out of reach, a plan that fails) ``failed``,
each with its ``error``: the study goes on.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..errors import InputError, RoadheaderError, one_line
from .study import Study

STATUS_OK, STATUS_INVALID, STATUS_FAILED = "ok", "invalid", "failed"
STUDY_FILE, DESIGNS, TABLE = "study.json", "designs", "sweep.parquet"


def _require_dask():
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise InputError("sweeps run on Dask: pip install 'roadheader[sweep]' (dask, distributed, pandas)",
                         key="dask") from None


def connect(workers: int | None = None, scheduler: str | None = None, scheduler_file: str | None = None):
    """``(client, cluster)``: to the cluster at ``scheduler`` / in ``scheduler_file`` / in
    ``DASK_SCHEDULER_ADDRESS`` (cluster None), or to a new ``LocalCluster`` of ``workers`` processes (default:
    the cores) with one thread each."""
    _require_dask()
    from distributed import Client, LocalCluster

    if scheduler and scheduler_file:
        raise InputError("give --scheduler or --scheduler-file, not both", key="scheduler")
    address = scheduler or (None if scheduler_file else os.environ.get("DASK_SCHEDULER_ADDRESS"))
    try:
        if scheduler_file:
            return Client(scheduler_file=scheduler_file, timeout="20s"), None
        if address:
            return Client(address, timeout="20s"), None
    except (OSError, TimeoutError) as exc:
        raise InputError(f"cannot reach the Dask scheduler at {scheduler_file or address}: {one_line(str(exc))}",
                         key="scheduler") from None
    n = workers or os.cpu_count() or 1
    if n < 1:
        raise InputError(f"--workers {n}: give at least 1", key="workers")
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0")
    return Client(cluster), cluster


def run_design(index: int, design_id: str, params: dict, metrics: tuple, files: dict, section) -> dict:
    """One design on a worker: its row (parameters, metrics, status, error, seconds, worker)."""
    from .metrics import build_design, evaluate

    start = time.perf_counter()
    row = {"design": index, "id": design_id, **params}
    try:
        built = build_design(files)
    except InputError as exc:
        row.update({m: np.nan for m in metrics}, status=STATUS_INVALID, error=one_line(str(exc)))
    else:
        try:
            values, warnings = evaluate(metrics, *built, section)
            row.update(values, status=STATUS_OK, error="; ".join(f"warning: {w}" for w in warnings))
        except (RoadheaderError, ArithmeticError, ValueError, RuntimeError, MemoryError) as exc:
            row.update({m: np.nan for m in metrics}, status=STATUS_FAILED,
                       error=one_line(f"{type(exc).__name__}: {exc}"))
    row["seconds"] = time.perf_counter() - start
    try:
        from distributed import get_worker

        row["worker"] = str(get_worker().name)
    except (ImportError, ValueError):
        row["worker"] = "local"
    return row


def _atomic_parquet(frame, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.partial")
    frame.to_parquet(tmp, index=False)
    os.replace(tmp, path)


class Store:
    """A study's output directory (module docstring)."""

    def __init__(self, directory: Path, study: Study, force: bool = False):
        self.directory, self.study = Path(directory), study
        self.designs = self.directory / DESIGNS
        marker = self.directory / STUDY_FILE
        if marker.is_file():
            try:
                held = json.loads(marker.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                held = {}
            if held.get("identity") != study.identity:
                if not force:
                    raise InputError(f"{self.directory} holds another study ({held.get('name', 'unknown')!r}, "
                                     f"{held.get('source', '?')}); give another --out, or --force to replace it",
                                     key="out")
                self._clear()
        elif self.directory.exists() and any(self.directory.iterdir()):
            if not force:
                raise InputError(f"{self.directory} is not empty and holds no study; give another --out, or "
                                 "--force to write into it", key="out")
        self.designs.mkdir(parents=True, exist_ok=True)
        for stale in self.designs.glob(".*.partial"):
            stale.unlink(missing_ok=True)
        marker.write_text(json.dumps({"name": study.name, "source": study.source, "identity": study.identity},
                                     indent=1) + "\n", encoding="utf-8")

    def _clear(self) -> None:
        for p in self.designs.glob("*.parquet") if self.designs.is_dir() else ():
            p.unlink()
        (self.directory / TABLE).unlink(missing_ok=True)

    def done(self) -> set[str]:
        """The ids of the designs already written."""
        return {p.stem for p in self.designs.glob("*.parquet")}

    def write(self, row: dict) -> None:
        import pandas as pd

        _atomic_parquet(pd.DataFrame([row]), self.designs / f"{row['id']}.parquet")

    def table(self):
        """Every design written, in study order, as a DataFrame; and written to ``sweep.parquet``."""
        import pandas as pd

        parts = sorted(self.designs.glob("*.parquet"))
        frame = (pd.concat([pd.read_parquet(p) for p in parts], ignore_index=True) if parts
                 else pd.DataFrame(columns=["design", "id"]))
        frame = frame.sort_values("design", kind="stable").reset_index(drop=True)
        _atomic_parquet(frame, self.directory / TABLE)
        return frame


def run_study(study: Study, client, store: Store | None = None, section=None,
              progress: Callable[[dict], None] | None = None):
    """Every design of ``study`` not yet in ``store``, on ``client``; returns the table (a DataFrame, study
    order).  ``progress(row)`` is told of every design done."""
    import pandas as pd
    from distributed import as_completed

    designs = study.designs()
    ids = [study.design_id(p) for p in designs]
    if len(set(ids)) != len(ids):
        raise InputError("two designs of the study have the same parameters (a list repeats a value, or a "
                         "sample draws a list value twice): each design once", key="vary")
    done = store.done() if store is not None else set()
    todo = [(i, d_id, p) for i, (d_id, p) in enumerate(zip(ids, designs)) if d_id not in done]
    section_future = client.scatter(section, broadcast=True) if section is not None else None
    futures = [client.submit(run_design, i, d_id, p, study.metrics, study.files(p), section_future, key=f"design-{d_id}",
                             pure=False, retries=2)
               for i, d_id, p in todo]
    rows = []
    try:
        for future in as_completed(futures):
            row = future.result()
            if store is not None:
                store.write(row)
            rows.append(row)
            if progress is not None:
                progress(row)
    finally:
        for f in futures:
            f.cancel()
    if store is not None:
        return store.table()
    frame = pd.DataFrame(rows) if rows else pd.DataFrame(columns=["design", "id"])
    return frame.sort_values("design", kind="stable").reset_index(drop=True)
