"""ROS message → core conversions (ENU/FLU on both sides; see docs/interfaces.md).

Reading of messages lives here (and the stamps of the low-rate messages the nodes build), no
control or physics; the per-sample messages the nodes publish are serialised directly
(:mod:`adaptive_smc.nodes.serialized`).
"""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry

from ..core.controllers.interface import VehicleState
from ..core.rotations import rotation_matrix
from ..mavlink.bridge.mocap import MocapSample


def stamp_ns(stamp: Time) -> int:
    """A ``builtin_interfaces/Time`` in nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def time_msg(ns: int) -> Time:
    """Nanoseconds → ``builtin_interfaces/Time``."""
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def odometry_numbers(msg: Odometry) -> tuple[float, ...]:
    """The 13 numbers a controller reads from nav_msgs/Odometry, read once: position (world)
    [m], orientation w, x, y, z (world ← base_link), linear velocity (base_link) [m/s],
    angular velocity (base_link) [rad/s]."""
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    return (p.x, p.y, p.z, o.w, o.x, o.y, o.z, v.x, v.y, v.z, w.x, w.y, w.z)


def numbers_are_finite(numbers: tuple[float, ...]) -> bool:
    """Every number is finite (no NaN, no ±inf)."""
    return all(map(math.isfinite, numbers))


def state_from_odometry(numbers: tuple[float, ...]) -> VehicleState:
    """VehicleState (B = 1) from :func:`odometry_numbers`: the quaternion normalised (a zero
    one kept), the body-frame velocity rotated to world."""
    px, py, pz, qw, qx, qy, qz, vx, vy, vz, wx, wy, wz = numbers
    norm = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    if norm > 0.0:
        qw, qx, qy, qz = qw / norm, qx / norm, qy / norm, qz / norm
    r = rotation_matrix(qw, qx, qy, qz)
    velocity_world = (r[0] * vx + r[1] * vy + r[2] * vz, r[3] * vx + r[4] * vy + r[5] * vz,
                      r[6] * vx + r[7] * vy + r[8] * vz)
    return VehicleState(np.array([[px, py, pz]]), np.array([velocity_world]),
                        np.array([[qw, qx, qy, qz]]), np.array([[wx, wy, wz]]))


def mocap_sample(msg: Odometry) -> MocapSample:
    """The MAVLink layer's mocap sample (ENU/FLU, covariances row-major) of an ``odom`` message."""
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    return MocapSample(stamp_ns(msg.header.stamp), (p.x, p.y, p.z), (o.w, o.x, o.y, o.z),
                       (v.x, v.y, v.z), (w.x, w.y, w.z), tuple(msg.pose.covariance),
                       tuple(msg.twist.covariance))
