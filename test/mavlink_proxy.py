"""A loopback MAVLink proxy that can cut the link: UDP (PX4 SITL) or TCP (ArduCopter SITL).

It sits between the bridge and a real autopilot, forwards bytes both ways, can drop
everything for a while (``cut(seconds)``), and parses what the bridge sends with plain
pymavlink (none of our code), so a test can count the bridge's ARM and SET_MODE commands
independently of the bridge's own report.
"""

from __future__ import annotations

import os
import select
import socket
import threading
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil


class _Parser:
    """pymavlink parser of one direction; remembers every message with its time."""

    def __init__(self) -> None:
        self._mav = mavutil.mavlink.MAVLink(None)
        self._mav.robust_parsing = True
        self.messages: list[tuple[float, object]] = []

    def feed(self, data: bytes) -> None:
        try:
            for msg in self._mav.parse_buffer(data) or []:
                self.messages.append((time.monotonic(), msg))
        except Exception:
            pass


class MavlinkProxy:
    """``kind`` ``udp``: listen on ``listen_port`` (where the autopilot sends) and relay to the
    bridge at ``bridge_port`` (the bridge listens there, udpin). ``tcp``: accept the bridge on
    ``bridge_port`` and connect to the autopilot's TCP server at ``listen_port``."""

    def __init__(self, kind: str, listen_port: int, bridge_port: int) -> None:
        self.kind = kind
        self.listen_port = listen_port
        self.bridge_port = bridge_port
        self.from_bridge = _Parser()
        self._cut_until = 0.0
        self._running = True
        self.cuts: list[tuple[float, float]] = []
        target = self._udp if kind == "udp" else self._tcp
        self._thread = threading.Thread(target=target, daemon=True)
        self._thread.start()

    def cut(self, seconds: float) -> None:
        """Drop everything both ways for ``seconds``."""
        now = time.monotonic()
        self._cut_until = now + seconds
        self.cuts.append((now, now + seconds))

    def _open(self) -> bool:
        return time.monotonic() >= self._cut_until

    def commands_from_bridge(self, command: int, after_s: float = 0.0) -> list:
        """The bridge's COMMAND_LONG ``command`` messages sent after monotonic ``after_s``."""
        return [m for t, m in self.from_bridge.messages
                if t > after_s and m.get_type() == "COMMAND_LONG" and m.command == command]

    def _udp(self) -> None:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind(("127.0.0.1", self.listen_port))
        sock.settimeout(0.05)
        bridge = ("127.0.0.1", self.bridge_port)
        vehicle = None
        while self._running:
            try:
                data, source = sock.recvfrom(65536)
            except TimeoutError:
                continue
            if source == bridge:
                self.from_bridge.feed(data)
                if vehicle is not None and self._open():
                    sock.sendto(data, vehicle)
            else:
                vehicle = source
                if self._open():
                    sock.sendto(data, bridge)
        sock.close()

    def _tcp(self) -> None:
        server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        server.bind(("127.0.0.1", self.bridge_port))
        server.listen(1)
        server.settimeout(0.1)
        while self._running:
            try:
                client, _ = server.accept()
            except TimeoutError:
                continue
            try:
                upstream = socket.create_connection(("127.0.0.1", self.listen_port), timeout=5.0)
            except OSError:
                client.close()
                continue
            self._pump(client, upstream)
        server.close()

    def _pump(self, client: socket.socket, upstream: socket.socket) -> None:
        pairs = {client: upstream, upstream: client}
        try:
            while self._running:
                ready, _, _ = select.select(list(pairs), [], [], 0.05)
                for sock in ready:
                    data = sock.recv(65536)
                    if not data:
                        return
                    if sock is client:
                        self.from_bridge.feed(data)
                    if self._open():
                        pairs[sock].sendall(data)
        except OSError:
            return
        finally:
            client.close()
            upstream.close()

    def close(self) -> None:
        """Stop relaying."""
        self._running = False
        self._thread.join(timeout=2.0)
