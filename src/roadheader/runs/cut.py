"""The cut job: the automatic cutting cycle (:func:`~roadheader.control.cycle.cut_cycle`) of a section in a rock,
written as ``DIR/drive.csv`` (the drive table with the controller's columns) and ``DIR/cut_summary.csv``, staged
and committed together (nothing is left half-written).  With ``mqtt``, the same cycle over the wire against
``roadheader twin`` (:func:`~roadheader.control.wire.wire_cycle`): ``drive.csv`` is then the twin's readings
as the controller received them."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..control.cycle import ControlOptions, Cut, cut_cycle, place
from ..control.remote import RemoteLink
from ..control.wire import wire_cycle
from ..cutting.production import predicted_icr
from ..errors import InputError
from ..guidance.mqtt import MqttSecurity, parse_address, topic_prefix
from ..io.loaders import load_machine, load_rock, load_section
from ..io.staging import Outputs
from ..io.tables import write_table
from ..io.tomlfile import read_toml
from .guide import PREFIX
from .job import Outcome, Progress
from .loads import rock_se_opt
from .outputs import require_finite


@dataclass(frozen=True)
class CutRequest:
    machine: str
    rock: str
    section: str
    out: Path
    web: float | None = None
    control: str | None = None
    mqtt: str | None = None
    prefix: str = PREFIX
    mqtt_security: dict = field(default_factory=dict)


def load_control(spec: str | Path | None) -> ControlOptions:
    """A control TOML (``[control]``, ``[control.governor]``, ``[control.guard]``, ``[sensors]``) or the defaults."""
    if spec is None:
        return ControlOptions()
    data, source, _ = read_toml(spec, "control")
    data.pop("name", None)
    try:
        return ControlOptions.of(data)
    except InputError as exc:
        raise exc.located(f"{source}: ") from None


def cut(machine, rock, section, plan=None, control: ControlOptions | None = None, web: float | None = None, *,
        mqtt: str | None = None, prefix: str = PREFIX, security: MqttSecurity | None = None) -> Cut:
    """``rh.cut``: the automatic cycle of ``section`` (a :class:`~roadheader.planning.section.Section` or a file or
    preset) in ``rock`` on ``machine`` (objects or files or presets), with the predicted cutting rate in its
    summary (``icr_predicted``, ``k P / SE_opt`` as ``loads`` gives it; NaN for a rock without SE_opt); in process,
    or with ``mqtt`` (``HOST:PORT``) over that broker against ``roadheader twin`` under ``prefix``
    (:func:`~roadheader.control.wire.wire_cycle`; a lost link is a :class:`~roadheader.errors.LinkError`)."""
    address = None if mqtt is None else (*parse_address(mqtt), topic_prefix(prefix))   # before the planning
    machine = load_machine(machine) if isinstance(machine, (str, Path)) else machine
    rock = load_rock(rock) if isinstance(rock, (str, Path)) else rock
    section = load_section(section) if isinstance(section, (str, Path)) else section
    if address is None:
        result = cut_cycle(machine, rock, section, web=web, control=control, plan=plan)
    else:
        at = place(machine, rock, section, web=web, control=control, plan=plan)
        with RemoteLink(*address, security=security) as link:
            result = wire_cycle(machine, section, at, link, control)
    se_opt, _ = rock_se_opt(rock, machine)
    drives = machine.actuators.drives
    result.summary["icr_predicted"] = (predicted_icr(drives.power_at_head, se_opt, drives.icr_k)
                                       if se_opt is not None else float("nan"))
    return result


def cut_job(req: CutRequest, out: Outputs, progress: Progress) -> Outcome:
    """Run the cycle and stage its files into ``req.out``."""
    if req.mqtt_security and req.mqtt is None:
        given = ", ".join(f"--mqtt-{k.replace('_', '-')}" for k in req.mqtt_security)
        raise InputError(f"{given} without --mqtt HOST:PORT: the cycle runs in process, nothing connects", key="mqtt")
    security = MqttSecurity(**req.mqtt_security)
    result = cut(req.machine, req.rock, req.section, control=load_control(req.control), web=req.web, mqtt=req.mqtt,
                 prefix=req.prefix, security=security)
    table = result.table
    columns = {k: table[k].to_numpy() for k in table.columns}
    require_finite({k: v for k, v in columns.items() if k != "clearance"}, 1,
                   lambda i: f"state {i + 1} (t = {columns['t'][i]:g} s): ")
    directory = out.directory(req.out)
    write_table(directory / "drive.csv", "csv", columns, req.out / "drive.csv")
    write_table(directory / "cut_summary.csv", "csv", {k: [v] for k, v in result.summary.items()},
                req.out / "cut_summary.csv")
    done = Outcome(report=result, warnings=list(result.warnings) + security.warnings())
    s = result.summary
    if req.mqtt is not None:
        done.lines += [
            f"cycle {s['cycle_time']:.1f} s against the kinematic plan's {s['plan_time']:.1f} s (sump {s['web']:g} mm) "
            f"over the wire ({req.mqtt}, {req.prefix}/): readings' latency mean {s['latency_mean_ms']:.2f} ms, max "
            f"{s['latency_max_ms']:.2f} ms; {s['real_time_factor']:.2f} x real time",
            f"  tracking error up to {s['tracking_error_max']:.2f} mm after the sump "
            f"({s['tracking_error_sump_max']:.2f} in it); least clearance seen {s['clearance_min']:.2f} mm; lift "
            f"pressure peak {s['p_Y_peak']:.2f} MPa (the rock's figures are the twin's)",
            f"  wrote 2 files into {req.out}: drive.csv (the twin's readings), cut_summary.csv"]
        return done
    done.lines += [
        f"cycle {s['cycle_time']:.1f} s against the kinematic plan's {s['plan_time']:.1f} s (sump {s['web']:g} mm); "
        f"cut {s['volume']:.3f} m^3, {s['specific_energy']:.3g} MJ/m^3, ICR {s['icr_achieved']:.3g} m^3/h "
        f"(predicted {s['icr_predicted']:.3g})",
        f"  head power: installed {s['power_installed']:g} kW, mean while cutting {s['power_mean_cutting']:.1f} kW, "
        f"peak {s['power_peak']:.1f} kW, {s['time_over_power']:.2f} s above the installed; lift pressure peak "
        f"{s['p_Y_peak']:.2f} MPa",
        f"  tracking error up to {s['tracking_error_max']:.2f} mm after the sump ({s['tracking_error_sump_max']:.2f} "
        f"in it); least clearance seen {s['clearance_min']:.2f} mm; {s['real_time_factor']:.2f} x real time",
        f"  coverage {s['coverage']:.3f} of the section, {s['coverage_of_plan']:.3f} of what the plan's path cuts into "
        f"the same rock on the cycle's timing ({s['plan_coverage']:.3f}), {s['plan_missed']:.2%} of that left "
        f"standing; over-cut {s['overcut_max']:.1f} mm, {s['undercut_area']:.2f} m^2 left standing",
        f"  wrote 2 files into {req.out}: drive.csv, cut_summary.csv"]
    if not np.isfinite(s["icr_predicted"]):
        done.lines.append("  (no ICR predicted: the rock's model has no SE_opt)")
    return done
