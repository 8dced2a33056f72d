"""The MAVLink bridge without ROS (the ``mavlink_bridge`` node is its thin shell).

* :mod:`.bridge` — :class:`MavlinkBridge`: threads, setpoint stream, link supervision.
* :mod:`.config` — :class:`BridgeConfig`, the node's parameters as one dataclass.
* :mod:`.setpoint` — SET_ATTITUDE_TARGET contents; pairing of cmd/attitude with cmd/wrench.
* :mod:`.mocap`, :mod:`.telemetry` — mocap out, vehicle state in.
* :mod:`.clock_sync` — TIMESYNC with the autopilot: answers, offset, ``vehicle/odom`` stamps.
* :mod:`.commands`, :mod:`.vehicle_commands` — request/answer transactions; arming, offboard.
"""

from .bridge import BridgeStatus, MavlinkBridge

__all__ = ["BridgeStatus", "MavlinkBridge"]
