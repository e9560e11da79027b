"""The simulated machine over the wire: ``roadheader twin`` as a real subprocess on a real Mosquitto (tests/brokers.py,
127.0.0.1 only), driven through :class:`~roadheader.control.remote.RemoteLink` -- against the same commands through
:class:`~roadheader.control.interface.PlantLink` in process; a broker killed mid-run; bad command payloads; the
guidance reading the twin's sensors."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import paho.mqtt.client as mqtt
import pytest

from roadheader.control.interface import SENSORS, PlantLink
from roadheader.control.remote import RemoteLink
from roadheader.control.twin import parse_command
from roadheader.dynamics.plant import Plant
from roadheader.errors import InputError
from roadheader.io.loaders import load_machine

MACHINE, PREFIX = "transverse-72", "rh"
#: A twin's start: loading the machine and its compiled kernels (cached) on a loaded 2-core machine.
STARTUP_S = 60.0
#: An open-loop sequence: (u_H, u_Y, u_S) held for s.
SEQUENCE = [((0.4, 0.0, 0.0), 0.6), ((0.0, -0.5, 0.3), 0.8), ((-0.3, 0.3, -0.4), 0.6), ((0.0, 0.0, 0.0), 0.4)]


class TwinProcess:
    """``roadheader twin`` in a subprocess; its stdout lines collected as they come."""

    def __init__(self, broker, *args):
        self.p = subprocess.Popen([sys.executable, "-m", "roadheader", "twin", "-m", MACHINE, "--mqtt",
                                   broker.address, "--prefix", PREFIX, *args], stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True, env=dict(os.environ))
        self.lines: list[str] = []
        self._reader = threading.Thread(target=lambda: self.lines.extend(iter(self.p.stdout.readline, "")),
                                        daemon=True)
        self._reader.start()

    def wait_line(self, text: str, timeout: float = 10.0) -> str:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            hit = [line for line in list(self.lines) if text in line]
            if hit:
                return hit[0]
            if self.p.poll() is not None and not self._reader.is_alive():
                break
            time.sleep(0.02)
        raise AssertionError(f"no line with {text!r}; got {self.lines} {self.p.stderr.read() if self.p.poll() is not None else ''}")

    def stop(self, sig: int = signal.SIGINT) -> tuple[int, str]:
        if self.p.poll() is None:
            self.p.send_signal(sig)
        try:
            rc = self.p.wait(30)
        finally:
            if self.p.poll() is None:
                self.p.kill()
        self._reader.join(5)
        return rc, self.p.stderr.read()


class Readings:
    """A subscriber to PREFIX/reading (every reading, in order) and PREFIX/twin/status."""

    def __init__(self, broker):
        self.got, self.status = [], None
        self.c = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2)
        self.c.on_message = self._on
        self.c.on_connect = lambda c, u, f, r, p: c.subscribe([(f"{PREFIX}/reading", 0), (f"{PREFIX}/twin/status", 0)])
        self.c.reconnect_delay_set(0.1, 0.5)
        self.c.connect(broker.host, broker.port)
        self.c.loop_start()

    def _on(self, c, u, m):
        d = json.loads(m.payload)
        if m.topic.endswith("/reading"):
            self.got.append(d)
        else:
            self.status = d

    def close(self):
        self.c.disconnect()
        self.c.loop_stop()


def test_the_first_end_the_twin_says_is_the_links_reason(broker):
    """A twin's "stopped" and then its will ("lost") back to back, as a twin that ends and whose socket closes
    before its DISCONNECT is written: the link says it stopped (a CI run had said "lost" for a twin that ended
    after its duration)."""
    fake = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2)
    fake.connect(broker.host, broker.port)
    fake.loop_start()
    prefix, done = "rh-first-end", threading.Event()
    reading = json.dumps({"t": 0.0, "wall": time.time(), "stalled": False, "u": [0.0, 0.0, 0.0],
                          "values": {k: 0.0 for k in SENSORS}})

    def readings():
        while not done.wait(0.01):
            fake.publish(f"{prefix}/reading", reading)

    feeder = threading.Thread(target=readings, daemon=True)
    feeder.start()
    try:
        with RemoteLink(broker.host, broker.port, prefix, connect_timeout=10.0, silence_s=5.0) as link:
            done.set()
            feeder.join()
            for state in ("stopped", "lost"):
                fake.publish(f"{prefix}/twin/status", json.dumps({"state": state})).wait_for_publish(5.0)
            deadline = time.monotonic() + 5.0
            while link.twin is None or link.twin["state"] != "lost":
                assert time.monotonic() < deadline, link.twin
                time.sleep(0.01)
            assert not link.command([0.0, 0.0, 0.0], 0.01)
            assert link.message.startswith("the twin stopped (at t = "), link.message
    finally:
        done.set()
        fake.disconnect()
        fake.loop_stop()


def back_again(broker, twin: TwinProcess, seconds: float = 1.0) -> list[dict]:
    """The broker run again on its port, the twin's readings over ``seconds`` once it has reconnected."""
    broker.run()
    twin.wait_line("connected to", 10.0)
    readings = Readings(broker)
    time.sleep(seconds)
    readings.close()
    return readings.got


def started(broker, *args) -> TwinProcess:
    twin = TwinProcess(broker, *args)
    twin.wait_line(f"on {broker.address} under {PREFIX}/", STARTUP_S)
    return twin


def test_command_payloads_are_judged():
    assert parse_command(b"0.5") == (0.5, None, None)
    assert parse_command(b'{"t": 12.5, "value": -1}') == (-1.0, 12.5, None)
    assert parse_command(b'{"value": 1}') == (1.0, None, None)
    for payload, kind in ((b"abc", "json"), (b"1.5", "range"), (b"-1.01", "range"), (b"NaN", "nan"),
                          (b"Infinity", "nan"), (b"true", "schema"), (b'"0.5"', "schema"), (b'{"v": 0.5}', "schema"),
                          (b'{"value": 0.5, "x": 1}', "schema"), (b'{"t": "now", "value": 0.5}', "schema"),
                          (b"[0.5]", "schema"), (b"\xff", "json")):
        assert parse_command(payload) == (None, None, kind), payload


def in_process(t_start: float, holds: list[tuple[np.ndarray, float]]) -> list:
    """The readings at the end of each hold, PlantLink from rest, idle to ``t_start`` first."""
    link = PlantLink(Plant(load_machine(MACHINE)))
    link.command(np.zeros(3), t_start)
    out = []
    for u, d in holds:
        assert link.command(u, d)
        out.append(link.read())
    return out, link


def test_open_loop_over_the_wire_equals_in_process_within_the_latency(broker):
    """The sequence at 100 Hz (holds of 10 ms) through RemoteLink against the twin (real time, a reading every step)
    and through PlantLink: (1) the twin's states are the in-process plant's under the commands as the twin applied
    them (to 1e-6 mm: the twin *is* the plant); (2) each command took effect within a few steps of its schedule
    (the wire's latency, one step of quantisation); (3) so the strokes agree within the stroke rate times that
    shift; (4) the twin kept real time."""
    twin = started(broker, "--rate", "500")
    readings = Readings(broker)
    holds = [(np.array(u), 0.01) for u, d in SEQUENCE for _ in range(int(round(d / 0.01)))]
    try:
        with RemoteLink(broker.host, broker.port, PREFIX, connect_timeout=10.0) as link:
            time.sleep(0.3)
            wall0 = time.monotonic()
            wire = []
            for u, d in holds:
                assert link.command(u, d), link.message
                wire.append(link.read())
                begin = link.target - 0.01 if len(wire) == 1 else begin     # the schedule's start
            wall = time.monotonic() - wall0
            latency = link.latency
        time.sleep(0.3)
    finally:
        readings.close()
        rc, err = twin.stop()
    assert rc == 0, err
    summary = twin.wait_line("s of machine time in")
    got = sorted({d["t"]: d for d in readings.got}.values(), key=lambda d: d["t"])
    t = np.array([d["t"] for d in got])
    u = np.array([d["u"] for d in got])
    dt = 0.002
    assert np.allclose(np.diff(t), dt, atol=1e-9), "a reading every step, none lost on loopback"
    # the schedule: hold k from begin + 0.01 k; each command returned at the first reading at or past its end
    # (read() then gives the newest, which may be a step or two later still)
    ends = begin + 0.01 * np.arange(1, len(holds) + 1)
    late = np.array([r.t for r in wire]) - ends
    assert (late > -1e-9).all() and late.max() < 0.05, late
    # (1) the twin's run replayed in process, step by step with the commands it held: the same states
    plant = Plant(load_machine(MACHINE))
    replay = PlantLink(plant)
    i0 = int(np.searchsorted(t, begin - 1e-9))
    replay.command(np.zeros(3), t[i0])
    worst = 0.0
    for k in range(i0 + 1, t.size):
        replay.plant.step(u[k])
        r = replay.read()
        assert abs(r.t - t[k]) < 1e-9
        worst = max(worst, max(abs(r.values[s] - got[k]["values"][s]) for s in ("H", "l_Y", "l_S")))
    assert worst < 1e-6, worst
    # (2) when each valve's changes took effect on the twin against their schedule (each valve its own message)
    nominal = np.array([u for u, _ in SEQUENCE])
    starts = begin + np.cumsum([0.0] + [d for _, d in SEQUENCE[:-1]])
    shifts = []
    for j in range(3):
        changes = np.flatnonzero(np.abs(np.diff(u[i0:, j])) > 0) + i0 + 1
        expected = starts[np.flatnonzero(np.abs(np.diff(nominal[:, j], prepend=0.0)) > 0)]
        assert changes.size == expected.size, (j, t[changes], expected)
        shifts += list(t[changes] - dt - expected)         # the command held over the step ending at t
    shifts = np.array(shifts)
    assert (shifts >= -1e-9).all() and shifts.max() <= 10 * dt, shifts       # a loaded 2-core machine: 20 ms
    # (3) the strokes against the same sequence in process, at each hold's end
    ref, _ = in_process(begin, holds)
    v_max = max(abs(r.values[k]) for r in ref for k in ("H_dot", "l_Y_dot", "l_S_dot"))
    at = {round(d["t"], 6): d["values"] for d in got}
    diff = max(abs(at[round(e, 6)][k] - b.values[k]) for e, b in zip(ends, ref) for k in ("H", "l_Y", "l_S"))
    # a shift of s at each change moves a stroke by at most v_max s (it moves later, at the same rates)
    assert diff <= v_max * (shifts.max() + dt), (diff, v_max, shifts)
    # (4) real time: 2.4 s of holds at 100 Hz took 2.4 s of wall time
    assert abs(wall / (ends[-1] - begin) - 1.0) < 0.1, wall
    print(f"\nwire vs in process: command shifts {np.round(shifts * 1e3, 1)} ms, strokes differ by up to "
          f"{diff:.3f} mm (rates up to {v_max:.1f} mm/s); read() after a hold up to {late.max() * 1e3:.0f} ms late; readings' latency mean {latency.mean * 1e3:.2f} ms, max "
          f"{latency.max * 1e3:.2f} ms; {len(holds)} holds in {wall:.3f} s for {ends[-1] - begin:.3f} s; "
          f"{summary.strip()}")


def test_a_broker_killed_mid_run_closes_the_valves_and_ends_the_command(broker):
    twin = started(broker)
    try:
        link = RemoteLink(broker.host, broker.port, PREFIX, connect_timeout=10.0)
        for _ in range(50):
            assert link.command([0.5, 0.0, 0.0], 0.01), link.message
        moving = link.read()
        assert moving.values["H_dot"] > 1.0
        killer = threading.Timer(0.2, broker.stop)
        killer.start()
        ok, began = True, time.monotonic()
        while ok and time.monotonic() - began < 10:
            ok = link.command([0.5, 0.0, 0.0], 0.01)
        killer.join()
        # the broker's going down is heard as the loss of the connection, or first as the twin's will
        assert not ok and ("lost the broker" in link.message or "lost the twin" in link.message) and \
            "closes its valves" in link.message, link.message
        line = twin.wait_line("lost the broker")
        assert "valves closed (u = 0)" in line
        assert not link.command([0.5, 0.0, 0.0], 0.01)          # stays stopped
        link.close()
        got = back_again(broker, twin)
        assert len(got) > 50
        assert all(d["u"] == [0.0, 0.0, 0.0] for d in got)
        H = np.array([d["values"]["H"] for d in got])
        H_dot = np.array([d["values"]["H_dot"] for d in got])
        rate = moving.values["H_dot"]
        print(f"\nslew at {rate:.2f} mm/s before the loss; after it, H {H[0]:.3f} .. {H[-1]:.3f} mm, |H_dot| "
              f"{abs(H_dot[0]):.3f} -> {abs(H_dot[-1]):.4f} mm/s over {got[-1]['t'] - got[0]['t']:.2f} s")
        # the closed valve leaves the slew ringing on its oil spring (lightly damped), about a point: never the
        # commanded motion, which would have moved it rate x T
        T = got[-1]["t"] - got[0]["t"]
        assert np.ptp(H) < 0.1 * rate * T and abs(H_dot.mean()) < 0.05 * rate, "the slew stands"
    finally:
        rc, err = twin.stop()
    assert rc == 0, err


def test_bad_commands_are_counted_the_watchdog_closes_and_guide_reads_the_sensors(broker):
    from roadheader.guidance.mqtt import MqttTransport
    from roadheader.guidance.service import Guidance
    from roadheader.io.loaders import load_section
    from roadheader.planning.workspace import section_floor

    twin = started(broker, "--timeout", "0.3")
    machine, section = load_machine(MACHINE), load_section("rect-4.5x3.5")
    g = Guidance(machine, section, floor=section_floor(machine, section))
    transport = MqttTransport(g, broker.host, broker.port, PREFIX)
    transport.start()
    readings = Readings(broker)
    sender = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2)
    sender.connect(broker.host, broker.port)
    sender.loop_start()
    try:
        for topic, payload in (("H", "abc"), ("H", "1.5"), ("Y", "NaN"), ("S", '{"value": "x"}'), ("S", '{"v": 1}'),
                               ("Z", "0.1"), ("Y", "true")):
            sender.publish(f"{PREFIX}/command/{topic}", payload).wait_for_publish(2)
        sender.publish(f"{PREFIX}/command/H", "0.2").wait_for_publish(2)
        time.sleep(0.15)
        assert readings.got and readings.got[-1]["u"] == [0.2, 0.0, 0.0], "the good one taken after the bad"
        twin.wait_line("no command for 0.3 s", 5.0)
        time.sleep(0.2)
        assert readings.got[-1]["u"] == [0.0, 0.0, 0.0]
        sender.publish(f"{PREFIX}/command/Y", '{"t": %r, "value": -0.1}' % time.time()).wait_for_publish(2)
        twin.wait_line("commands again", 5.0)
        time.sleep(1.2)                                   # a status after the messages
        assert readings.status["bad"] == {"json": 1, "schema": 3, "nan": 1, "range": 1, "unknown_valve": 1}
        assert readings.status["commands"] == 2 and readings.status["watchdog_trips"] >= 1
        end = time.monotonic() + 20.0                     # the guidance's first estimates compile its kernels
        while g.status()["estimates"] <= 10 and time.monotonic() < end:
            time.sleep(0.1)
        s = g.status()
        assert s["estimates"] > 10 and not any(s["bad"].values()), {k: v for k, v in s.items() if k != "events"}
        assert set(SENSORS) == set(readings.got[-1]["values"])
    finally:
        sender.disconnect()
        sender.loop_stop()
        readings.close()
        transport.stop()
        rc, err = twin.stop(signal.SIGTERM)
    assert rc == 0, err
    summary = twin.wait_line("s of machine time in")
    assert "bad: json 1, schema 3, nan 1, range 1, unknown_valve 1" in summary


def test_a_link_to_no_twin_is_one_line(broker):
    with pytest.raises(InputError, match="no reading on rh/reading within 0.5 s; is roadheader twin running"):
        RemoteLink(broker.host, broker.port, PREFIX, connect_timeout=0.5)


def test_twin_cli_bad_input_is_one_line(broker):
    from brokers import free_port

    for args, text in ((["--mqtt", "nowhere"], "give HOST:PORT"), (["--mqtt", broker.address, "--prefix", "a/#"],
                                                                   "reserves"),
                       (["--mqtt", f"127.0.0.1:{free_port()}"], "cannot connect"),
                       (["--mqtt", broker.address, "--start", "H=x"], "not a number")):
        p = subprocess.run([sys.executable, "-m", "roadheader", "twin", "-m", MACHINE, *args], capture_output=True,
                           text=True, timeout=60)
        assert p.returncode == 2 and text in p.stderr and "Traceback" not in p.stderr and \
            len(p.stderr.strip().splitlines()) == 1, p.stderr


def test_a_twin_faster_than_real_time_ends_after_its_duration_and_its_link_hears_it(broker):
    twin = started(broker, "--speed", "4", "--duration", "3")
    with RemoteLink(broker.host, broker.port, PREFIX, connect_timeout=10.0) as link:
        holds, began = 0, time.monotonic()
        while link.command([0.2, 0.0, 0.0], 0.01) and time.monotonic() - began < 10:
            holds += 1
        assert link.message.startswith("the twin stopped (at t = "), link.message
        assert holds > 100 and link.read().t > 2.9
    rc = twin.p.wait(30)
    assert rc == 0, twin.p.stderr.read()
    summary = twin.wait_line("s of machine time in")
    machine_s, wall_s = map(float, re.search(r"twin: ([\d.]+) s of machine time in ([\d.]+) s", summary).groups())
    # the twin and a link at 100 holds per machine second (400 Hz of wall) share a loaded 2-core machine: 3.6 x
    # measured; it catches up, so its machine time ends exactly
    assert abs(machine_s - 3.0) < 1e-6 and abs(machine_s / wall_s / 4.0 - 1.0) < 0.25, summary
