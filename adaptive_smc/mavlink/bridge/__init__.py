"""The MAVLink bridge without ROS (the ``mavlink_bridge`` node is its thin shell).

* :mod:`.bridge` — :class:`MavlinkBridge`: threads, setpoint stream, link supervision.
* :mod:`.config` — :class:`BridgeConfig`, the node's parameters as one dataclass.
* :mod:`.setpoint` — SET_ATTITUDE_TARGET contents; pairing of cmd/attitude with cmd/wrench.
* :mod:`.mocap`, :mod:`.telemetry` — mocap out, vehicle state in.
* :mod:`.clock_sync` — TIMESYNC with the autopilot: answers, offset, ``vehicle/odom`` stamps.
* :mod:`.commands`, :mod:`.vehicle_commands` — request/answer transactions; arming, offboard.

:class:`MavlinkBridge` and :class:`BridgeStatus` are imported on first use (PEP 562): the
pure modules (``mocap``, ``config``, …) serve nodes that never open a link, and importing them
should not cost those processes pymavlink (≈ 0.2 s a process).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .bridge import BridgeStatus, MavlinkBridge

__all__ = ["BridgeStatus", "MavlinkBridge"]


def __getattr__(name: str):
    if name in __all__:
        return getattr(importlib.import_module(".bridge", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
