"""An independent MAVLink endpoint for wire-level tests: plain pymavlink, none of our code.

It plays a scripted autopilot on loopback: sends HEARTBEATs with a chosen identity, answers
COMMAND_LONG with a chosen result, answers PARAM_REQUEST_READ / PARAM_SET from a dict and
TIMESYNC requests with a chosen clock, and records every message the bridge sends, with its
arrival time.
"""

from __future__ import annotations

import os
import threading
import time
from collections import defaultdict

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

MAV_AUTOPILOT_PX4 = 12
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_TYPE_QUADROTOR = 2


class ScriptedAutopilot:
    """See the module docstring. ``url`` is a pymavlink URL (e.g. ``udpout:127.0.0.1:P``)."""

    def __init__(self, url: str, system: int = 1, component: int = 1,
                 autopilot: int = MAV_AUTOPILOT_PX4, key: bytes | None = None) -> None:
        self.conn = mavutil.mavlink_connection(url, source_system=system,
                                               source_component=component)
        if key is not None:
            self.conn.setup_signing(key, sign_outgoing=True)
        self.autopilot = autopilot
        self.custom_mode = 0
        self.base_mode = 1
        self.command_results: dict[int, int | None] = {}
        self.params: dict[str, float] = {}
        self.param_types: dict[str, int] = {}
        """MAV_PARAM_TYPE per name in PARAM_VALUE answers (default 6, INT32)."""
        self.read_only: set[str] = set()
        """Names whose PARAM_SET is answered with the unchanged value (a refused write)."""
        self.received: dict[str, list] = defaultdict(list)
        self.heartbeats = True
        self.timesync_clock_ns = None
        """When set, TIMESYNC requests are answered with ``timesync_clock_ns()`` [ns]."""
        self.on_command = None
        """Called with each COMMAND_LONG before it is answered (a test's vehicle behaviour)."""
        self._lock = threading.Lock()
        self._running = True
        self._threads = [threading.Thread(target=self._rx, daemon=True),
                         threading.Thread(target=self._beat, daemon=True)]
        for t in self._threads:
            t.start()

    def _beat(self) -> None:
        while self._running:
            if self.heartbeats:
                with self._lock:
                    self.conn.mav.heartbeat_send(MAV_TYPE_QUADROTOR, self.autopilot,
                                                 self.base_mode, self.custom_mode, 4)
            time.sleep(0.2)

    def send(self, name: str, *args, **kwargs) -> None:
        """``conn.mav.<name>_send(*args)`` under the send lock."""
        with self._lock:
            getattr(self.conn.mav, name + "_send")(*args, **kwargs)

    def _rx(self) -> None:
        while self._running:
            try:
                msg = self.conn.recv_match(blocking=True, timeout=0.05)
            except OSError:
                continue
            if msg is None:
                continue
            kind = msg.get_type()
            self.received[kind].append((time.monotonic(), msg))
            if kind == "COMMAND_LONG":
                result = self.command_results.get(msg.command, 0)
                if self.on_command is not None and result == 0:
                    self.on_command(msg)
                if result is not None:  # None: never answer
                    self.send("command_ack", msg.command, result)
            elif kind == "TIMESYNC" and msg.tc1 == 0 and self.timesync_clock_ns is not None:
                self.send("timesync", self.timesync_clock_ns(), msg.ts1)
            elif kind == "PARAM_SET":
                name = msg.param_id
                if name not in self.read_only:
                    self.params[name] = msg.param_value
                self.send("param_value", name.encode(), self.params.get(name, msg.param_value),
                          self.param_types.get(name, 6), 1, 0)
            elif kind == "PARAM_REQUEST_READ" and msg.param_id in self.params:
                self.send("param_value", msg.param_id.encode(), self.params[msg.param_id],
                          self.param_types.get(msg.param_id, 6), 1, 0)

    def messages(self, kind: str) -> list:
        """The ``kind`` messages received so far."""
        return [m for _, m in self.received[kind]]

    def wait_for(self, kind: str, count: int = 1, timeout_s: float = 5.0) -> list:
        """Block until ``count`` ``kind`` messages arrived; they (or AssertionError)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if len(self.received[kind]) >= count:
                return self.messages(kind)
            time.sleep(0.01)
        raise AssertionError(f"only {len(self.received[kind])} {kind} in {timeout_s} s")

    def close(self) -> None:
        """Stop the threads and close the socket."""
        self._running = False
        for t in self._threads:
            t.join(timeout=1.0)
        self.conn.close()
