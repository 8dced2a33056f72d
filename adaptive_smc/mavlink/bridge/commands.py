"""Request/answer transactions: COMMAND_LONG → COMMAND_ACK, PARAM_* → PARAM_VALUE.

The caller's thread sends and waits; the link's receiving thread hands every COMMAND_ACK and
PARAM_VALUE to :meth:`Transactions.deliver`, which wakes the waiter. A command is retried
(with ``confirmation`` incremented, as the MAVLink command protocol asks:
https://mavlink.io/en/services/command.html) until an ACK arrives or the retries run out;
``MAV_RESULT_IN_PROGRESS`` extends the wait.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

MAV_CMD_DO_SET_MODE = 176
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_RESULT_IN_PROGRESS = 5
MAV_PARAM_TYPE_INT32 = 6

MAV_RESULT_NAMES = {0: "ACCEPTED", 1: "TEMPORARILY_REJECTED", 2: "DENIED", 3: "UNSUPPORTED",
                    4: "FAILED", 5: "IN_PROGRESS", 6: "CANCELLED"}


@dataclass(frozen=True)
class CommandResult:
    """The outcome of one command: its ACK's result, or None when no ACK came."""

    command: int
    result: int | None
    attempts: int

    @property
    def accepted(self) -> bool:
        """MAV_RESULT_ACCEPTED."""
        return self.result == 0

    def describe(self) -> str:
        """E.g. ``ACCEPTED``, ``DENIED (result 2)``, ``no COMMAND_ACK after 3 attempts``."""
        if self.result is None:
            return f"no COMMAND_ACK after {self.attempts} attempts"
        name = MAV_RESULT_NAMES.get(self.result, "unknown")
        return name if self.accepted else f"{name} (result {self.result})"


def param_name(msg) -> str:
    """PARAM_VALUE's ``param_id`` as text: pymavlink gives ``str`` or ``bytes`` by version, and
    a name of fewer than 16 characters is NUL-padded on the wire (MAVLink common.xml)."""
    name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
    return name.rstrip("\x00")


class Transactions:
    """Pending COMMAND_LONG and PARAM_REQUEST_READ/PARAM_SET answers, keyed by command / name.

    Args:
        send: sends a pymavlink message; returns False when the link is down.
        mav: returns the link's pymavlink encoder.
    """

    def __init__(self, send, mav) -> None:
        self._send = send
        self._mav = mav
        self._cond = threading.Condition()
        self._acks: dict[int, int] = {}
        self._params: dict[str, float] = {}

    def deliver(self, msg) -> None:
        """Called by the receiving thread with every COMMAND_ACK and PARAM_VALUE."""
        with self._cond:
            if msg.get_type() == "COMMAND_ACK":
                self._acks[int(msg.command)] = int(msg.result)
            else:
                self._params[param_name(msg)] = float(msg.param_value)
            self._cond.notify_all()

    def command(self, target: tuple[int, int], command: int, params: tuple[float, ...],
                timeout_s: float = 1.0, attempts: int = 3) -> CommandResult:
        """Send COMMAND_LONG ``command`` with up to seven ``params``; wait for its ACK."""
        p = (list(params) + [0.0] * 7)[:7]
        for attempt in range(attempts):
            with self._cond:
                self._acks.pop(command, None)
            self._send(self._mav().command_long_encode(target[0], target[1], command, attempt,
                                                       *p))
            result = self._wait(lambda: self._acks.get(command), timeout_s)
            while result == MAV_RESULT_IN_PROGRESS:
                with self._cond:
                    self._acks.pop(command, None)
                result = self._wait(lambda: self._acks.get(command), timeout_s)
            if result is not None:
                return CommandResult(command, result, attempt + 1)
        return CommandResult(command, None, attempts)

    def read_param(self, target: tuple[int, int], name: str, timeout_s: float = 1.0,
                   attempts: int = 3) -> float | None:
        """PARAM_REQUEST_READ ``name``; its PARAM_VALUE's value, or None when none came."""
        return self._param_exchange(name, lambda mav: mav.param_request_read_encode(
            target[0], target[1], name.encode(), -1), timeout_s, attempts)

    def set_param(self, target: tuple[int, int], name: str, value: float,
                  param_type: int = MAV_PARAM_TYPE_INT32, timeout_s: float = 1.0,
                  attempts: int = 3) -> float | None:
        """PARAM_SET ``name``; the value the autopilot echoes in PARAM_VALUE (None: no echo)."""
        return self._param_exchange(name, lambda mav: mav.param_set_encode(
            target[0], target[1], name.encode(), float(value), param_type), timeout_s, attempts)

    def _param_exchange(self, name: str, encode, timeout_s: float, attempts: int) -> float | None:
        """Send ``encode(mav)`` until a PARAM_VALUE for ``name`` answers; its value or None."""
        for _ in range(attempts):
            with self._cond:
                self._params.pop(name, None)
            self._send(encode(self._mav()))
            value = self._wait(lambda: self._params.get(name), timeout_s)
            if value is not None:
                return value
        return None

    def _wait(self, get, timeout_s: float):
        with self._cond:
            self._cond.wait_for(lambda: get() is not None, timeout=timeout_s)
            return get()
