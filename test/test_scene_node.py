"""The ``scene`` node over real DDS: the flight topics in, the live markers (and /tf where
tf2_msgs is installed) out — the same scene the recorder writes into bags."""

from __future__ import annotations

import time

import pytest

pytest.importorskip("rclpy")

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, QoSProfile
from ros_harness import sensor_qos, wait_until
from visualization_msgs.msg import MarkerArray

from adaptive_smc.nodes.scene import tf_message_class

pytestmark = pytest.mark.ros


def test_scene_node_publishes_markers_and_the_latched_static_scene(node_launcher, ros_client):
    markers = ros_client.subscribe(MarkerArray, "/scene/markers")
    odom_pub = ros_client.publisher(Odometry, "odom", sensor_qos())
    ref_pub = ros_client.publisher(PoseStamped, "controller/reference", 10)
    node = node_launcher.start("scene", "-p", "wall.enabled:=true", "-p",
                               "wall.point_m:=[0.8, 0.0]", params_file=None)
    node.wait_for_output("scene:")
    wait_until(lambda: odom_pub.get_subscription_count() > 0
               and ref_pub.get_subscription_count() > 0, 20.0, "the node's subscriptions")
    time.sleep(0.5)
    t0 = time.time_ns()
    for k in range(100):  # 2 s at 50 Hz, rising: longer than the static scene's 1-s re-send,
        stamp = t0 + k * 20_000_000  # so a re-send after the first reference has the path
        odom, ref = Odometry(), PoseStamped()
        for msg in (odom, ref):
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 10**9)
            msg.header.frame_id = "world"
        odom.pose.pose.position.z = 0.5 + 0.001 * k
        odom.pose.pose.orientation.w = ref.pose.orientation.w = 1.0
        ref.pose.position.z = 0.5 + 0.001 * k
        odom_pub.publish(odom)
        ref_pub.publish(ref)
        time.sleep(0.02)
    received = markers.wait_for(8, timeout_s=10.0)  # 10 Hz of odometry stamps
    vehicle = received[-1].markers[0]
    assert vehicle.ns == "vehicle" and 0.5 < vehicle.pose.position.z < 0.6
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    static = ros_client.subscribe(MarkerArray, "/scene/static", latched)  # joins late
    (scene,) = static.wait_for(1, timeout_s=10.0)[-1:]
    assert {m.ns for m in scene.markers} == {"ground", "wall", "reference_path"}
    if tf_message_class() is None:  # pip-only: said once, not published
        assert "no tf2_msgs" in node.stderr() + node.stdout()
    assert node.alive(), node.describe()
    assert node.stop() == 0, node.describe()  # SIGINT: a clean exit (it was 1, KeyError: 0)
