"""The simulated machine as a process of its own on an MQTT broker: a :class:`~roadheader.dynamics.plant.Plant`
stepped in (scaled) real time, publishing its sensors and taking valve commands -- what
:class:`~roadheader.control.remote.RemoteLink` drives, so that a controller written against
:class:`~roadheader.control.interface.MachineLink` runs unchanged over the wire (``roadheader twin``).

Topics under the prefix ``P``:

- ``P/reading`` (QoS 0, every publication): one JSON object ``{"t": s, "wall": s, "stalled": bool, "u": [u_H,
  u_Y, u_S], "values": {NAME: x}}`` -- the whole :class:`~roadheader.control.interface.Reading` (``t`` machine
  time from 0 at the twin's start, ``values`` by :data:`~roadheader.control.interface.SENSORS`, their units), the
  commands held over the step that ended at ``t``, and the wall clock (``time.time()``) it was sent at;
- ``P/sensor/NAME`` for NAME = ``H``, ``l_Y``, ``l_S``, ``theta3``: ``{"t": s, "value": x}`` as ``roadheader
  guide`` reads them (:mod:`roadheader.guidance.service`), ``t`` = the wall clock at the twin's start plus the
  machine time (as ``guide replay`` stamps them; at ``speed`` > 1 the sensors' clock runs ahead of the wall);
- ``P/twin/status`` (QoS 0, retained, at the start, every ``status_s`` and at the end; the broker publishes
  ``{"state": "lost"}`` as the twin's will): the counts of :meth:`Twin.status`, its ``state`` (``running``,
  ``stopped``, ``failed`` with the ``error`` that ended it);
- taken: ``P/command/X`` for X = ``H``, ``Y``, ``S`` (slew, lift, sleeve): a number in [-1, 1] (``0.5``), or JSON
  as the guidance payloads are (``{"t": s, "value": 0.5}``; ``t`` is the sender's wall clock, optional, and gives
  the command's latency).  The last command of each valve is held.  A command that is not a finite number in
  [-1, 1], not one of those forms or for another valve is counted by kind (:data:`BAD_KINDS`) and ignored: one
  bad message never stops the twin.

Safety: no valid command for ``timeout`` s of machine time (the watchdog), or the broker connection lost, closes
the valves (u = 0) and says so in one line; commands taken again reopen them.  A stalled head (the motor's
overload protection, :attr:`Plant.stalled`) stops the plant; the twin goes on publishing its last state, marked
``stalled``.

Timing: the plant is stepped when each step's wall time ``w0 + t / speed`` comes (a command that arrives takes
effect at the next step, at most ``dt`` of machine time later); a twin that falls behind catches up at once and
counts by how much (``lag``).  The readings go out every ``round(1 / (rate dt))`` steps.
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..dynamics.plant import Plant
from ..errors import InputError, one_line
from ..guidance.mqtt import MqttSecurity, client, connect, no_delay, topic_prefix
from .interface import PlantLink

#: The valves by topic letter, in the order of the commands ``u``.
VALVES = ("H", "Y", "S")
#: What :attr:`Twin.bad` counts: not JSON, JSON of another form, not a finite number, outside [-1, 1], a topic
#: ``P/command/Z`` of no valve.
BAD_KINDS = ("json", "schema", "nan", "range", "unknown_valve")
#: The sensors published as ``roadheader guide`` reads them.
GUIDE_SENSORS = ("H", "l_Y", "l_S", "theta3")
#: Defaults: readings per second (Hz), the watchdog (s of machine time), the status period (s of wall time).
RATE, TIMEOUT, STATUS_S = 100.0, 0.5, 1.0
#: Recorded states kept at most: the plant records every state, and a service runs for hours, so the twin
#: forgets all but the newest once there are this many (20 s at dt = 2 ms).
KEEP_STATES = 10_000


def parse_command(payload: bytes | str) -> tuple[float | None, float | None, str | None]:
    """A command payload as ``(value, t, bad kind)``: ``b"0.5"``, ``b'{"value": 0.5}'`` or ``b'{"t": 1.7e9,
    "value": 0.5}'`` give ``(0.5, t or None, None)``; anything else ``(None, None, kind)`` (:data:`BAD_KINDS`)."""
    try:
        data = json.loads(payload)
    except (ValueError, TypeError, UnicodeDecodeError):
        return None, None, "json"
    t = None
    if isinstance(data, dict):
        if "value" not in data or set(data) - {"t", "value"}:
            return None, None, "schema"
        t, data = data.get("t"), data["value"]
        if t is not None and (isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t)):
            return None, None, "schema"
    if isinstance(data, bool) or not isinstance(data, (int, float)):
        return None, None, "schema"
    value = float(data)
    if not math.isfinite(value):
        return None, None, "nan"            # json.loads takes NaN and Infinity
    if not -1.0 <= value <= 1.0:
        return None, None, "range"
    return value, None if t is None else float(t), None


@dataclass
class Latency:
    """Running figures of a delay (s): count, mean and max."""

    n: int = 0
    total: float = 0.0
    max: float = 0.0

    def add(self, x: float) -> None:
        self.n, self.total, self.max = self.n + 1, self.total + x, max(self.max, x)

    @property
    def mean(self) -> float:
        return self.total / self.n if self.n else math.nan


class Twin:
    """``plant`` served on the broker ``host:port`` under ``prefix`` (module docstring): ``speed`` times real
    time, ``rate`` readings per second of machine time, the watchdog ``timeout`` s of machine time; ``say`` is
    told each event in one line (the valves closed, the broker lost or back, the head stalled)."""

    def __init__(self, plant: Plant, host: str, port: int, prefix: str, *, speed: float = 1.0, rate: float = RATE,
                 timeout: float = TIMEOUT, status_s: float = STATUS_S, security: MqttSecurity | None = None,
                 say: Callable[[str], None] = lambda line: None):
        for name, x in (("speed", speed), ("rate", rate), ("timeout", timeout), ("status_s", status_s)):
            if not (isinstance(x, (int, float)) and math.isfinite(x) and x > 0):
                raise InputError(f"--{name.replace('_', '-')} {x!r}: give a finite number > 0", key=name)
        self.plant, self.link = plant, PlantLink(plant)
        self.host, self.port, self.prefix = host, port, topic_prefix(prefix)
        self.speed, self.timeout, self.status_s, self.say = float(speed), float(timeout), float(status_s), say
        self.every = max(1, int(round(1.0 / (rate * plant.dt))))         # steps between readings
        self.security = security or MqttSecurity()
        self.client = client("roadheader-twin", security=self.security)
        self.client.will_set(f"{self.prefix}/twin/status", json.dumps({"state": "lost"}), qos=0, retain=True)
        self.client.on_connect, self.client.on_disconnect = self._on_connect, self._on_disconnect
        self.client.on_message = self._on_message
        self._lock = threading.Lock()
        self._u = np.zeros(3)              # the commands taken (the network thread writes, under the lock)
        self._seq = 0                      # commands taken so far
        self._lost = False                 # the broker connection is down
        self._stopping = False             # run() is ending: a disconnection is ours
        self.bad = dict.fromkeys(BAD_KINDS, 0)
        self.taken, self.readings, self.unsent = 0, 0, 0
        self.connections, self.losses, self.watchdog_trips = 0, 0, 0
        self.latency = Latency()           # commands' (arrival - their t), where they give t
        self.lag = Latency()               # how late each step was (wall, s)
        self.t0_wall, self.wall_s = math.nan, 0.0
        self.error: str | None = None      # what ended the run, if it failed (the plant's one-line error)

    # -- the network thread -----------------------------------------------------------------------------------

    def _on_connect(self, c, userdata, flags, reason, properties) -> None:
        if reason.is_failure:
            return
        self.connections += 1
        no_delay(c)
        c.subscribe(f"{self.prefix}/command/+", qos=0)
        if self.connections > 1:
            with self._lock:
                self._lost = False
            self.say(f"twin: connected to {self.host}:{self.port} again at t = {self.plant.t:.3f} s; the valves "
                     "stay closed until commands come")

    def _on_disconnect(self, c, userdata, flags, reason, properties) -> None:
        if self._stopping:
            return
        with self._lock:
            self._lost, self._u = True, np.zeros(3)
        self.losses += 1
        self.say(f"twin: lost the broker {self.host}:{self.port} at t = {self.plant.t:.3f} s ({reason}): valves "
                 "closed (u = 0); reconnecting")

    def _on_message(self, c, userdata, message) -> None:
        arrived = time.time()
        valve = message.topic.rpartition("/")[2]
        if valve not in VALVES:
            self.bad["unknown_valve"] += 1
            return
        value, t, kind = parse_command(message.payload)
        if kind is not None:
            self.bad[kind] += 1
            return
        if t is not None:
            self.latency.add(arrived - t)
        with self._lock:
            u = self._u.copy()             # a new array: the stepping thread holds the old one over its step
            u[VALVES.index(valve)] = value
            self._u, self._seq = u, self._seq + 1
        self.taken += 1

    # -- the stepping thread ----------------------------------------------------------------------------------

    def status(self) -> dict:
        """The twin's counts (JSON-ready): the machine's and the rock's names and the rock's face (``face_x`` mm),
        machine time, readings, commands taken and bad, watchdog trips,
        broker connections and losses, the commands' latency and the steps' lag (ms)."""
        state = "running" if not self._stopping else "stopped" if self.error is None else "failed"
        rock = self.plant.rock
        return {"state": state, "error": self.error, "machine": self.plant.machine.name,
                "rock": None if rock is None else rock.name, "face_x": None if rock is None else rock.face_x,
                "t": self.plant.t,
                "stalled": self.plant.stalled is not None, "speed": self.speed, "wall_s": self.wall_s, "readings": self.readings,
                "unsent": self.unsent, "commands": self.taken, "bad": dict(self.bad),
                "watchdog_trips": self.watchdog_trips, "connections": self.connections, "losses": self.losses,
                "latency_ms": {"n": self.latency.n, "mean": _ms(self.latency.mean), "max": _ms(self.latency.max)},
                "lag_ms": {"mean": _ms(self.lag.mean), "max": _ms(self.lag.max)}}

    def run(self, duration: float | None = None, stop: threading.Event | None = None) -> dict:
        """Connect, then step and publish until ``duration`` s of machine time (the twin's clock, which runs on
        while a stalled plant stands) or ``stop``; disconnect and return
        :meth:`status`."""
        stop = stop or threading.Event()
        connect(self.client, self.host, self.port, self.security.tls)
        end = math.inf if duration is None else duration
        plant, dt = self.plant, self.plant.dt
        self.t0_wall = time.time()
        w0 = time.monotonic()
        u, seq, commanded, ever, last_cmd, k = np.zeros(3), 0, False, False, plant.t, 0
        self._publish_status()            # before the first reading: a link takes a status after one as this run's
        next_status = w0 + self.status_s
        self._publish(u)
        try:
            while not stop.is_set() and k * dt < end - 1e-9:
                wait = w0 + (k + 1) * dt / self.speed - time.monotonic()
                if wait > 0:
                    stop.wait(wait)
                    continue
                k += 1
                self.lag.add(-wait)
                with self._lock:
                    taken, new, lost = self._u, self._seq, self._lost
                if lost:
                    commanded = False
                elif new != seq:
                    seq, last_cmd = new, plant.t
                    if not commanded and ever:
                        self.say(f"twin: commands again at t = {plant.t:.3f} s")
                    commanded = ever = True
                if commanded and plant.t - last_cmd > self.timeout:
                    commanded = False
                    self.watchdog_trips += 1
                    self.say(f"twin: no command for {self.timeout:g} s of machine time at t = {plant.t:.3f} s: "
                             "valves closed (u = 0)")
                u = taken if commanded else np.zeros(3)
                if plant.stalled is None and not plant.step(u):
                    self.say(f"twin: the head stalled at t = {plant.stalled:.3f} s (the motor's overload "
                             "protection): the machine stopped")
                _forget(plant)
                if k % self.every == 0:
                    self._publish(u)
                if time.monotonic() >= next_status:
                    self.wall_s = time.monotonic() - w0
                    self._publish_status()
                    next_status += self.status_s
        except BaseException as exc:      # said on P/twin/status, so that a controller hears it at once
            self.error = one_line(str(exc)) or type(exc).__name__
            raise
        finally:
            self._stopping = True
            self.wall_s = time.monotonic() - w0
            final = self._publish_status()
            if final.rc == 0:                          # queued: on the wire before the DISCONNECT, so a link
                # hears why the twin ended, not only its will
                try:
                    final.wait_for_publish(timeout=1.0)
                except (RuntimeError, ValueError):     # the connection went meanwhile: the will says it
                    pass
            self.client.disconnect()
            self.client.loop_stop()
        return self.status()

    def _publish(self, u: np.ndarray) -> None:
        wall = time.time()
        r = self.link.read()
        sent = [self.client.publish(f"{self.prefix}/reading", json.dumps(
            {"t": r.t, "wall": wall, "stalled": r.stalled, "u": [float(x) for x in u], "values": r.values},
            allow_nan=False))]
        t = self.t0_wall + r.t
        sent += [self.client.publish(f"{self.prefix}/sensor/{k}", f'{{"t": {t!r}, "value": {r.values[k]!r}}}')
                 for k in GUIDE_SENSORS]
        self.readings += 1
        self.unsent += sum(info.rc != 0 for info in sent)

    def _publish_status(self):
        """The status, retained; paho's MQTTMessageInfo of it."""
        return self.client.publish(f"{self.prefix}/twin/status", json.dumps(self.status(), allow_nan=False), retain=True)


def _ms(x: float):
    return None if math.isnan(x) else round(x * 1e3, 3)


def _forget(plant: Plant, keep: int = KEEP_STATES) -> None:
    """Keep the plant's record bounded: once it holds ``keep`` states, only the newest stays (a service does not
    write the table; the rock stepper holds the cut surface itself)."""
    r = plant.records
    if r.n < keep:
        return
    for name in ("t", "cmd", "x", "accel", "aux", "energy", "clamps", "cut"):
        a = getattr(r, name)
        a[0] = a[r.n - 1]
    r.n = 1
