"""The view job: one offline HTML page with the machine in 3-D, animated through a scenario or a results file."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError, RowError
from ..io.loaders import load_machine, load_scenario
from ..io.staging import Outputs
from ..io.tables import numeric_column, read_table
from ..kinematics.forward import SLEW_ANGLE, STATE_NAMES, forward
from ..model.machine import Machine
from ..motion.scenario import Scenario
from ..motion.simulation import simulate
from .job import Outcome, Progress, size_text

@dataclass(frozen=True)
class ViewRequest:
    """``roadheader view``: the machine, what moves it (a ``scenario`` file or preset, or a ``results`` file of
    simulate or fk; neither is the ``default_scenario``), a section to show (file or preset), and the page."""

    machine: str
    out: Path
    scenario: str | None = None
    results: Path | None = None
    section: str | None = None
    default_scenario: str = "paper-2016"


def view_job(req: ViewRequest, out: Outputs, progress: Progress) -> Outcome:
    """The page into ``req.out`` (staged through ``out``)."""
    if req.out.suffix.lower() not in (".html", ".htm"):
        raise InputError(f"{req.out}: the view is an HTML page; give a file name ending in .html")
    if req.scenario is not None and req.results is not None:
        raise InputError("give --scenario or --results, not both")
    machine = load_machine(req.machine)
    if req.results is not None:
        page = results_page(machine, req.results, req.section)
    else:
        page = scenario_page(machine, load_scenario(req.scenario or req.default_scenario), req.section)
    data = page.encode("utf-8")
    out.file(req.out).write_bytes(data)
    return Outcome([f"wrote {req.out} ({size_text(len(data))}); open it in a browser, no network needed"])


#: What a results file must have besides its state columns.
_RESULTS = "the results.csv or results.parquet of a simulate or fk run"


def results_states(path: Path, machine: Machine) -> tuple[np.ndarray, dict[str, np.ndarray], bool]:
    """``(t, states, timed)`` of a results file written by ``simulate`` or ``fk`` (rows of the machine's first
    pick, one per state).  Without a ``t`` column (``fk`` output) the times are the row numbers 0, 1, 2, ...
    and ``timed`` is False."""
    import pyarrow as pa
    import pyarrow.compute as pc

    source = str(path)
    table = read_table(path, _RESULTS)
    names = table.column_names
    missing = [k for k in ("pick", "l_Y", "l_S") if k not in names] + (
        [] if ("H" in names or "theta1" in names) else ["H or theta1"])
    if missing:
        raise InputError(f"{source}: not a results file of simulate/fk: missing column(s) {', '.join(missing)}")
    picks = table["pick"].cast(pa.string())
    first = pc.equal(picks, machine.pick_names[0])
    if not pc.any(first).as_py():
        raise InputError(f"{source}: has no rows of pick {machine.pick_names[0]!r}; is it a run of {machine.name}?")
    rows = table.filter(first)
    cols = [k for k in STATE_NAMES if k in names and not (k in SLEW_ANGLE and "H" in names)]
    states = {k: numeric_column(rows, k, source) for k in cols}
    if "t" in names:
        return numeric_column(rows, "t", source), states, True
    return np.arange(rows.num_rows, dtype=float), states, False


def frames_page(machine: Machine, t, res, n_states: int, title: str, section_spec: str | None) -> str:
    from ..planning.workspace import section_coverage
    from ..io.loaders import load_section
    from ..viz.view import view_html

    coverage, heading = None, 0.0
    if section_spec is not None:
        section = load_section(section_spec)
        coverage, heading = section_coverage(machine, section), section.heading
    return view_html(machine, t, res, n_states, title, coverage, heading)


def scenario_page(machine: Machine, scenario: Scenario, section_spec: str | None) -> str:
    from ..viz.view import frame_indices

    idx = frame_indices(scenario.n_states)
    shown = simulate(machine, scenario, t=idx * scenario.dt)
    return frames_page(machine, shown.t, shown.result, scenario.n_states, f"{machine.name}: {scenario.name}",
                       section_spec)


def results_page(machine: Machine, path: Path, section_spec: str | None) -> str:
    from ..viz.view import frame_indices

    t, states, timed = results_states(path, machine)
    idx = frame_indices(t.size)
    try:
        res = forward(machine, {k: v[idx] for k, v in states.items()})
    except RowError as exc:
        raise exc.relocated(f"{path}: state {idx[exc.index] + 1}: ", int(idx[exc.index])) from None
    title = f"{machine.name}: {path.name}" + ("" if timed else " (no t column: frames are numbered by state)")
    return frames_page(machine, t[idx], res, t.size, title, section_spec)
