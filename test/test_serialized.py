"""The nodes' serialised messages read back by rclpy's own deserialiser (the one every
subscriber uses): types, frame ids, stamps, field order (a quaternion given w, x, y, z is
x, y, z, w on the wire); and their layouts, read from rclpy's message classes, equal to the
flight-bag table's, read from rosbags' typestore."""

from __future__ import annotations

import numpy as np
import pytest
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

from adaptive_smc.bag.topics import FLIGHT_TOPICS, TYPESTORE
from adaptive_smc.cdr import FixedLayout
from adaptive_smc.core.plant.sensors import Odometry as OdometrySample
from adaptive_smc.nodes.serialized import (
    ACCEL,
    ATTITUDE,
    ODOMETRY,
    POSE,
    RCLPY_TYPES,
    TWIST,
    WRENCH,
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


SPEC = {spec.topic: spec for spec in FLIGHT_TOPICS}


@pytest.mark.parametrize("topic, ours", [
    ("/odom", ODOMETRY.layout), ("/cmd/wrench", WRENCH.layout),
    ("/cmd/attitude", ATTITUDE.layout), ("/controller/reference", POSE.layout),
    ("/controller/disturbance_estimate", ACCEL.layout), ("/plant/true_disturbance", ACCEL.layout),
    ("/controller/sliding_surface", TWIST.layout)], ids=lambda v: v if isinstance(v, str) else "")
def test_the_nodes_layouts_are_the_bag_tables(topic: str, ours: FixedLayout) -> None:
    table = SPEC[topic].layout
    assert (ours.msgtype, ours.size, ours.leaves) == (table.msgtype, table.size, table.leaves)
    paths = [leaf.path for leaf in table.leaves]
    numbers = [leaf.dtype.type(i + 1).item() for leaf in table.leaves for i in range(leaf.count)]
    assert ours.packer(paths).pack(*numbers) == table.packer(paths).pack(*numbers)


@pytest.mark.parametrize("msgtype, strings", [
    ("sensor_msgs/msg/Imu", {"header.frame_id": "imu"}),
    ("sensor_msgs/msg/Range", {"header.frame_id": "sonar"}),
    ("sensor_msgs/msg/NavSatStatus", {}), ("geometry_msgs/msg/Inertia", {}),
    ("std_msgs/msg/ColorRGBA", {}), ("std_msgs/msg/Bool", {}), ("std_msgs/msg/Int64", {}),
    ("builtin_interfaces/msg/Duration", {})])
def test_rclpy_definitions_give_the_typestores_layout(msgtype: str,
                                                      strings: dict[str, str]) -> None:
    ours, theirs = FixedLayout(RCLPY_TYPES, msgtype, strings), FixedLayout(TYPESTORE, msgtype,
                                                                           strings)
    assert (ours.size, ours.leaves) == (theirs.size, theirs.leaves)


def test_rclpy_definitions_refuse_what_a_fixed_layout_cannot_hold() -> None:
    with pytest.raises(ValueError, match="not supported"):
        FixedLayout(RCLPY_TYPES, "std_msgs/msg/Float64MultiArray", {})
