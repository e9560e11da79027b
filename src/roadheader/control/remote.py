"""The controller's side of the wire: :class:`RemoteLink`, a :class:`~roadheader.control.interface.MachineLink`
over MQTT to a twin (:mod:`roadheader.control.twin`, ``roadheader twin``) or a machine that speaks its topics.

:meth:`RemoteLink.read` is the newest ``P/reading``; :meth:`RemoteLink.command` publishes the three valve commands
on ``P/command/H|Y|S`` (``{"t": wall s, "value": u}``, QoS 0: a lost one is followed by the next, and the
twin's watchdog covers a silence) and waits until the twin's clock, as its readings give it, has reached the end
of the hold.  The holds are scheduled on the twin's clock: a hold that follows the last one in time (the
controller is at most ``catch_up`` s of machine time behind it) starts where the last one ended, not at the
reading that ended it, so that the publication period and the latency do not add up over a cycle (a hold that
starts late ends on time, shorter; as a PLC's periodic task keeps its period); a controller further behind (it
paused) starts from the newest reading.  During a long hold the commands are sent again every ``refresh`` s of machine time (the twin's
watchdog closes the valves after half a second without any).

Over the wire against in process (:class:`~roadheader.control.interface.PlantLink`): the same commands, each
taking effect later by the one-way latency plus up to one step (``dt``), and each hold ending at the first reading
at or past its end (up to one publication period late, ``1 / rate``); tests/test_twin.py measures it.

A broker that goes away, a twin that says it ended (``P/twin/status``: stopped, failed with its error, or its
will, lost) or falls silent for ``silence_s`` s of wall time ends :meth:`command` with False and :attr:`RemoteLink.message` saying why; the link then stays stopped (a controller does not carry on
after it lost the machine), and the twin closes its valves on its own (on losing the broker, or by its
watchdog).
"""

from __future__ import annotations

import json
import math
import threading
import time

import numpy as np

from ..errors import InputError
from ..guidance.mqtt import CONNECT_TIMEOUT, MqttSecurity, client, connect, no_delay, topic_prefix
from .interface import SENSORS, MachineLink, Reading
from .twin import VALVES, Latency

#: Defaults: the commands re-sent during a hold every REFRESH s of machine time; the twin given up after
#: SILENCE_S s of wall time without a reading; a controller up to CATCH_UP s of machine time behind its
#: schedule catches up (module docstring).
REFRESH, SILENCE_S, CATCH_UP = 0.1, 1.0, 0.1
#: Slack of a hold's end against the readings' times (s): they are sums of steps.
_EPS = 1e-7


class RemoteLink(MachineLink):
    """The machine on the broker ``host:port`` under ``prefix`` (module docstring); connects at once and waits
    (``connect_timeout`` s) for the first reading, else an :class:`InputError`.  Use as a context manager, or
    :meth:`close` it (which closes the valves)."""

    def __init__(self, host: str, port: int, prefix: str, *, security: MqttSecurity | None = None,
                 refresh: float = REFRESH, silence_s: float = SILENCE_S, catch_up: float = CATCH_UP,
                 connect_timeout: float = CONNECT_TIMEOUT):
        self.host, self.port, self.prefix = host, port, topic_prefix(prefix)
        self.refresh, self.silence_s, self.catch_up = float(refresh), float(silence_s), float(catch_up)
        self.security = security or MqttSecurity()
        #: Why the link stopped (None while it works).
        self.message: str | None = None
        #: Readings' one-way delay (their receipt against the ``wall`` they were sent at; one host, one clock).
        self.latency = Latency()
        self.bad_readings = 0
        self._cond = threading.Condition()
        self._latest: Reading | None = None
        self._received = 0
        self._lost: str | None = None
        self._ended: str | None = None     # the twin said it ended
        #: The twin's newest status (P/twin/status, :meth:`~roadheader.control.twin.Twin.status`; None before one).
        self.twin: dict | None = None
        #: Every reading received, in order of arrival: (t, the values by SENSORS, the commands held u_H, u_Y, u_S;
        #: :func:`~roadheader.control.wire.readings_table`).
        self.received: list[tuple] = []
        #: Where the last hold ended on the twin's clock (s; None before the first): the schedule.
        self.target: float | None = None
        self.client = client("roadheader-remote", security=self.security)
        self.client.on_connect = self._on_connect
        self.client.on_disconnect = self._on_disconnect
        self.client.on_message = self._on_message
        connect(self.client, host, port, self.security.tls, timeout=connect_timeout)
        with self._cond:
            first = self._cond.wait_for(lambda: self._latest is not None, connect_timeout)
        if not first:
            self._shut()
            raise InputError(f"--mqtt {host}:{port}: no reading on {self.prefix}/reading within "
                                 f"{connect_timeout:g} s; is roadheader twin running there with --prefix "
                                 f"{self.prefix}?", key="prefix")

    def __enter__(self) -> RemoteLink:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- the network thread -----------------------------------------------------------------------------------

    def _on_connect(self, c, userdata, flags, reason, properties) -> None:
        if not reason.is_failure:
            no_delay(c)
            c.subscribe([(f"{self.prefix}/twin/status", 0), (f"{self.prefix}/reading", 0)])

    def _on_disconnect(self, c, userdata, flags, reason, properties) -> None:
        with self._cond:
            self._lost = self._lost or str(reason)
            self._cond.notify_all()

    def _on_message(self, c, userdata, message) -> None:
        received = time.time()
        if message.topic.endswith("/twin/status"):
            self._on_status(message.payload)
            return
        try:
            d = json.loads(message.payload)
            r = Reading(float(d["t"]), {k: float(d["values"][k]) for k in SENSORS}, bool(d["stalled"]))
            wall, u = float(d["wall"]), [float(x) for x in d["u"]]
            if len(u) != len(VALVES):
                raise ValueError(d["u"])
        except (ValueError, TypeError, KeyError, UnicodeDecodeError):
            self.bad_readings += 1
            return
        self.latency.add(received - wall)
        self.received.append((r.t, *r.values.values(), *u))
        with self._cond:
            self._latest, self._received = r, self._received + 1
            self._cond.notify_all()

    def _on_status(self, payload: bytes) -> None:
        """The twin's status: one that says it ended (stopped, failed, or its will: lost) ends the link -- if it
        comes after a reading (the retained one of an earlier run comes first, on subscribing).  The first end
        heard is the reason: a twin that stopped and whose will the broker then published stopped, it was not
        lost."""
        try:
            d = json.loads(payload)
            state, error = d["state"], d.get("error")
        except (ValueError, TypeError, KeyError, UnicodeDecodeError):
            return
        with self._cond:
            self.twin = d
            if state != "running" and self._latest is not None and self._ended is None:
                self._ended = (f"the twin failed: {error}" if error else
                               "the broker lost the twin (its will on P/twin/status: the twin died, or the broker "
                               "is going down); the twin closes its valves on losing the broker" if state == "lost"
                               else f"the twin {state}")
                self._cond.notify_all()

    # -- the controller's side ----------------------------------------------------------------------------------

    def read(self) -> Reading:
        """The newest reading."""
        with self._cond:
            return self._latest

    def command(self, u, duration: float) -> bool:
        """Hold ``u`` ``(3,)`` (clipped to [-1, 1], as the in-process plant does) for ``duration`` s of the twin's
        machine time (module docstring); False, with :attr:`message`, once the link has stopped."""
        if self.message is not None:
            return False
        u = np.asarray(u, dtype=float)
        if u.shape != (3,) or not np.isfinite(u).all():
            raise InputError(f"valve commands must be 3 finite numbers (slew, lift, sleeve), got shape {u.shape}",
                             key="u")
        if not (math.isfinite(duration) and duration > 0):
            raise InputError(f"a hold of {duration!r} s: give a finite duration > 0", key="duration")
        u = np.clip(u, -1.0, 1.0)
        with self._cond:
            now = self._latest.t
        follows = self.target is not None and now < self.target + self.catch_up
        target = (self.target if follows else now) + duration
        self._send(u)
        resend = now + self.refresh
        with self._cond:
            while True:
                seen = self._received
                self._cond.wait_for(lambda: self._lost is not None or self._ended is not None or
                                    self._received != seen, self.silence_s)
                r = self._latest
                if self._ended is not None:
                    return self._stop(f"{self._ended} (at t = {r.t:.3f} s of the twin, during a hold to t = "
                                      f"{target:.3f} s)")
                if self._lost is not None:
                    return self._stop(f"lost the broker {self.host}:{self.port} at t = {r.t:.3f} s of the twin "
                                      f"({self._lost}) during a hold to t = {target:.3f} s; the twin closes its valves "
                                      "on losing it (or by its watchdog, without commands)")
                if self._received == seen:
                    return self._stop(f"no reading from the twin on {self.prefix}/reading for {self.silence_s:g} s "
                                      f"(its last at t = {r.t:.3f} s); the valves were told to close")
                if r.stalled:
                    return self._stop(f"the twin's head stalled by t = {r.t:.3f} s: the machine stopped")
                if r.t >= target - _EPS:
                    self.target = target
                    return True
                if r.t >= resend:
                    resend = r.t + self.refresh
                    self._send(u)

    def _send(self, u: np.ndarray) -> None:
        wall = time.time()
        for X, x in zip(VALVES, u.tolist()):
            self.client.publish(f"{self.prefix}/command/{X}", f'{{"t": {wall!r}, "value": {x!r}}}', qos=0)

    def _stop(self, why: str) -> bool:
        """Stop the link for ``why`` (called with the lock held): the valves told to close, if the broker still
        listens, and no more reconnecting."""
        self.message = why
        if self._lost is None:
            self._send(np.zeros(3))
        return False

    def close(self) -> None:
        """Close the valves (if the broker still listens) and disconnect."""
        if self._lost is None:
            self._send(np.zeros(3))
        self._shut()

    def _shut(self) -> None:
        self._lost = self._lost or "closed"
        self.client.disconnect()
        self.client.loop_stop()
