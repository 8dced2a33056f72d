"""The nodes' serialised messages read back by rclpy's own deserialiser (the one every
subscriber uses): types, frame ids, stamps, field order (a quaternion given w, x, y, z is
x, y, z, w on the wire)."""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import (
    AccelStamped,
    PoseStamped,
    QuaternionStamped,
    TwistStamped,
    WrenchStamped,
)
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message

from adaptive_smc.core.plant.sensors import Odometry as OdometrySample
from adaptive_smc.nodes.serialized import (
    accel_bytes,
    attitude_bytes,
    odometry_bytes,
    pose_bytes,
    twist_bytes,
    wrench_bytes,
)

stamps = st.integers(0, 2**31 * 10**9 - 1)  # builtin_interfaces/Time: int32 seconds
numbers = st.floats(allow_nan=False, width=64)
three = st.tuples(numbers, numbers, numbers)
four = st.tuples(numbers, numbers, numbers, numbers)
six = st.tuples(*[numbers] * 6)


def xyz(v) -> tuple[float, float, float]:
    return (v.x, v.y, v.z)


def header_of(msg, frame: str, stamp_ns: int) -> None:
    assert msg.header.frame_id == frame
    assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == stamp_ns
    assert 0 <= msg.header.stamp.nanosec < 10**9


@settings(max_examples=40, deadline=None)
@given(stamp=stamps, thrust=numbers, torque=three)
def test_wrench(stamp: int, thrust: float, torque: tuple[float, ...]) -> None:
    msg = deserialize_message(wrench_bytes(stamp, thrust, torque), WrenchStamped)
    header_of(msg, "base_link", stamp)
    assert xyz(msg.wrench.force) == (0.0, 0.0, thrust)
    assert xyz(msg.wrench.torque) == torque


@settings(max_examples=40, deadline=None)
@given(stamp=stamps, wxyz=four, position=three)
def test_attitude_and_pose(stamp: int, wxyz: tuple[float, ...],
                           position: tuple[float, ...]) -> None:
    attitude = deserialize_message(attitude_bytes(stamp, wxyz), QuaternionStamped)
    header_of(attitude, "world", stamp)
    q = attitude.quaternion
    assert (q.w, q.x, q.y, q.z) == wxyz
    pose = deserialize_message(pose_bytes(stamp, position, wxyz), PoseStamped)
    header_of(pose, "world", stamp)
    o = pose.pose.orientation
    assert xyz(pose.pose.position) == position and (o.w, o.x, o.y, o.z) == wxyz


@settings(max_examples=40, deadline=None)
@given(stamp=stamps, values=six)
def test_estimate_and_surface(stamp: int, values: tuple[float, ...]) -> None:
    accel = deserialize_message(accel_bytes(stamp, values), AccelStamped)
    header_of(accel, "world", stamp)
    assert xyz(accel.accel.linear) + xyz(accel.accel.angular) == values
    twist = deserialize_message(twist_bytes(stamp, values), TwistStamped)
    header_of(twist, "world", stamp)
    assert xyz(twist.twist.linear) + xyz(twist.twist.angular) == values


@settings(max_examples=40, deadline=None)
@given(stamp=stamps, position=three, wxyz=four, velocity=three, rates=three)
def test_odometry(stamp: int, position: tuple[float, ...], wxyz: tuple[float, ...],
                  velocity: tuple[float, ...], rates: tuple[float, ...]) -> None:
    sample = OdometrySample(np.array([position]), np.array([wxyz]), np.array([velocity]),
                            np.array([rates]))
    msg = deserialize_message(odometry_bytes(stamp, sample), Odometry)
    header_of(msg, "world", stamp)
    assert msg.child_frame_id == "base_link"
    pose, twist = msg.pose.pose, msg.twist.twist
    o = pose.orientation
    assert xyz(pose.position) == position and (o.w, o.x, o.y, o.z) == wxyz
    assert xyz(twist.linear) == velocity and xyz(twist.angular) == rates
    assert not any(msg.pose.covariance) and not any(msg.twist.covariance)
