"""The ``mocap_odometry`` node over real DDS: a pose stream (as a Vicon / OptiTrack driver
publishes it) becomes odometry with the velocity and angular rate estimated; refused samples
are counted as the controller counts them."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from ros_harness import (
    diagnostic_status,
    diagnostic_values,
    sensor_qos,
    stamp_ns,
    wait_until,
)

pytestmark = pytest.mark.ros
VELOCITY = (0.4, -0.2, 0.1)  # world ENU [m/s]
YAW_RATE = 0.5  # [rad/s], about world z = body z (level vehicle)


def _pose(t_ns: int, t0_ns: int) -> PoseStamped:
    msg = PoseStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 10**9)
    msg.header.frame_id = "world"
    s = (t_ns - t0_ns) * 1e-9
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (
        VELOCITY[0] * s, VELOCITY[1] * s, 1.0 + VELOCITY[2] * s)
    msg.pose.orientation.w = math.cos(YAW_RATE * s / 2)
    msg.pose.orientation.z = math.sin(YAW_RATE * s / 2)
    return msg


def _last_status(diagnostics) -> dict | None:
    """The node's last /diagnostics values (None before its first report)."""
    for msg in reversed(diagnostics.messages()):
        status = diagnostic_status(msg, "mocap_odometry")
        if status is not None:
            return diagnostic_values(status)
    return None


def test_pose_stream_becomes_odometry_with_the_estimated_twist(node_launcher, ros_client):
    odom = ros_client.subscribe(Odometry, "odom", sensor_qos())
    diagnostics = ros_client.subscribe(DiagnosticArray, "/diagnostics")
    pub = ros_client.publisher(PoseStamped, "mocap/pose", sensor_qos())
    node = node_launcher.start("mocap_odometry", params_file=None)
    node.wait_for_output("mocap_odometry:")
    wait_until(lambda: pub.get_subscription_count() > 0, 20.0, "the node's subscription")
    odom.wait_matched(20.0)  # and its odom writer ours (the fourth clean-clone CI run lost
    time.sleep(0.5)          # more than 50 of the 300 samples: the count was not reported)
    t0 = time.time_ns()
    sent = []
    for k in range(300):  # 3 s at 100 Hz, stamped now (fresh)
        stamp = t0 + k * 10_000_000
        delay = stamp * 1e-9 - time.time()
        if delay > 0:
            time.sleep(delay)
        msg = _pose(stamp, t0)
        sent.append(stamp)
        pub.publish(msg)
    bad = _pose(sent[-1] + 1_000_000, t0)
    bad.pose.position.x = math.nan
    pub.publish(bad)                                   # non-finite
    pub.publish(_pose(sent[-1] - 50_000_000, t0))      # before the last one: out of order
    time.sleep(0.3)
    pub.publish(_pose(sent[-1] + 2_000_000, t0))       # later, but 0.3 s old on arrival: stale
    try:
        received = odom.wait_for(250, timeout_s=20.0)
    except AssertionError as exc:
        raise AssertionError(f"{exc}: {len(odom)} odometry messages for 300 poses; last "
                             f"node status {_last_status(diagnostics)}\n{node.describe()}") \
            from None
    last = received[-1]
    assert stamp_ns(last.header.stamp) in sent  # one odometry per pose, same stamp
    assert (last.header.frame_id, last.child_frame_id) == ("world", "base_link")
    # the twist in base_link: the world velocity rotated by the current yaw, the yaw rate on z
    yaw = YAW_RATE * (stamp_ns(last.header.stamp) - t0) * 1e-9
    c, s = math.cos(yaw), math.sin(yaw)
    body = (c * VELOCITY[0] + s * VELOCITY[1], -s * VELOCITY[0] + c * VELOCITY[1], VELOCITY[2])
    v, w = last.twist.twist.linear, last.twist.twist.angular
    np.testing.assert_allclose([v.x, v.y, v.z], body, atol=0.02)
    np.testing.assert_allclose([w.x, w.y, w.z], [0, 0, YAW_RATE], atol=0.02)

    def counted() -> dict | None:
        values = _last_status(diagnostics)
        return values if values is not None and int(values["stale"]) >= 1 else None
    wait_until(lambda: counted() is not None, 10.0, "the refusals in /diagnostics")
    values = counted()
    assert (values["non_finite"], values["out_of_order"], values["stale"]) == ("1", "1", "1")
    assert 300 >= int(values["accepted"]) >= len(received) >= 250
