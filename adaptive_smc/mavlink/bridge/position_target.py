"""SET_POSITION_TARGET_LOCAL_NED contents: the reference for the autopilot's own position loop.

``setpoint.mode: position`` flies no ASMC: the controller node publishes its reference as
``cmd/position`` (geometry_msgs/PoseStamped, world ENU) and the bridge sends it as a position +
yaw target (velocity, acceleration and yaw rate ignored) in MAV_FRAME_LOCAL_NED — PX4's
OFFBOARD position control, ArduCopter's GUIDED position target. It is the baseline the ASMC is
measured against on the same (SITL) vehicle.

MAVLink: https://mavlink.io/en/messages/common.html#SET_POSITION_TARGET_LOCAL_NED and
``POSITION_TARGET_TYPEMASK``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..frames import enu_to_ned, yaw_enu_to_ned

MAV_FRAME_LOCAL_NED = 1
VELOCITY_IGNORE = 8 | 16 | 32
ACCELERATION_IGNORE = 64 | 128 | 256
YAW_RATE_IGNORE = 2048
POSITION_YAW_MASK = VELOCITY_IGNORE | ACCELERATION_IGNORE | YAW_RATE_IGNORE
"""Position and yaw used, everything else ignored."""


@dataclass(frozen=True)
class PositionTarget:
    """One SET_POSITION_TARGET_LOCAL_NED (without time and target ids): position NED [m],
    yaw NED [rad]."""

    position_ned_m: tuple[float, float, float]
    yaw_ned_rad: float
    type_mask: int = POSITION_YAW_MASK
    frame: int = MAV_FRAME_LOCAL_NED


def position_target(position_enu_m, yaw_enu_rad: float) -> PositionTarget:
    """The target for a world-ENU position [m] and ENU yaw [rad]; ValueError if not finite."""
    values = [float(v) for v in position_enu_m] + [float(yaw_enu_rad)]
    if not all(math.isfinite(v) for v in values):
        raise ValueError("position target: non-finite position or yaw")
    ned = enu_to_ned(values[:3])
    return PositionTarget((float(ned[0]), float(ned[1]), float(ned[2])),
                          float(yaw_enu_to_ned(values[3])))
