"""``scene`` node: the flight's 3-D scene, live, for RViz and Foxglove on a ROS network.

Subscribes the flight topics (``odom``, ``controller/reference``, the disturbance estimate and
truth, raw) and publishes what a bag of the flight holds (:mod:`adaptive_smc.bag.live_scene`,
the same code the recorder uses): ``/scene/markers`` (``visualization_msgs/MarkerArray``) and
``/scene/static`` (latched: transient local, re-sent at most once per second as the
reference path grows) always, and ``/tf`` (``tf2_msgs/TFMessage``) where ``tf2_msgs`` is
installed — a full ROS install; the pip-only wheels lack it, and the node says so once: there
``/tf`` is in the bags (the recorder writes it) and on ``fly --foxglove``. The messages are
published as serialised bytes (rclpy publishes ``bytes`` as they are).

The wall comes from ``wall.point_m`` / ``wall.normal`` (world ENU; ``wall.enabled``), as the
case's ``plant.wall`` sets it.
"""

from __future__ import annotations

import importlib
import time
from functools import partial

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from visualization_msgs.msg import MarkerArray

from ..bag.live_scene import SCENE_INPUTS, LiveScene
from ..bag.scene import Wall
from ..bag.topics import MARKERS_TOPIC, STATIC_MARKERS_TOPIC, TF_TOPIC, is_odometry
from ..params.schema import ParamSpec
from .recorder import KNOWN_TYPES, message_class
from .ros_params import declare
from .runner import run

PARAMS = {
    "wall.enabled": (False, ParamSpec("draw the wall")),
    "wall.point_m": ((0.8, 0.0), ParamSpec("a point (x, y) of the wall plane, world ENU [m]",
                                           low=-1e3, high=1e3)),
    "wall.normal": ((-1.0, 0.0), ParamSpec("the wall's horizontal normal into the free space",
                                           low=-1.0, high=1.0)),
}


def tf_message_class() -> type | None:
    """``tf2_msgs.msg.TFMessage``, or None where ``tf2_msgs`` is not installed."""
    try:
        return importlib.import_module("tf2_msgs.msg").TFMessage
    except ImportError:
        return None


class SceneNode(Node):
    """The live scene (module docstring)."""

    def __init__(self) -> None:
        super().__init__("scene")
        values = {name: declare(self, name, default, spec)
                  for name, (default, spec) in PARAMS.items()}
        self._scene = LiveScene()
        if values["wall.enabled"]:
            self._scene.wall = Wall(tuple(values["wall.point_m"]), tuple(values["wall.normal"]))
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                             reliability=ReliabilityPolicy.RELIABLE)
        # not ``self._publishers``: that is rclpy.Node's own list, which destroy_node walks
        self._scene_publishers = {
            MARKERS_TOPIC: self.create_publisher(MarkerArray, MARKERS_TOPIC, 10),
            STATIC_MARKERS_TOPIC: self.create_publisher(MarkerArray, STATIC_MARKERS_TOPIC, latched)}
        tf_class = tf_message_class()
        if tf_class is not None:
            self._scene_publishers[TF_TOPIC] = self.create_publisher(tf_class, TF_TOPIC, 100)
        else:
            self.get_logger().warning("no tf2_msgs for rclpy here (pip-only install): /tf is "
                                      "not published live; the recorder writes it into bags "
                                      "and `adaptive-smc fly --foxglove` serves it")
        for known in SCENE_INPUTS:
            if known.startswith("/adaptive_smc"):
                continue  # the flight info: bags only
            topic = known.lstrip("/")
            qos = qos_profile_sensor_data if is_odometry(topic) else 10
            self.create_subscription(message_class(KNOWN_TYPES[known]), topic,
                                     partial(self._on_message, known), qos, raw=True)
        self.get_logger().info("scene: " + ", ".join(sorted(self._scene_publishers)))

    def _on_message(self, known: str, data: bytes) -> None:
        log_ns = self.get_clock().now().nanoseconds
        for topic, _, message in self._scene.feed(known, log_ns, data):
            if topic in self._scene_publishers:
                self._scene_publishers[topic].publish(message)
        if (static := self._scene.static_due(time.monotonic())) is not None:
            self._scene_publishers[STATIC_MARKERS_TOPIC].publish(static[2])


def main(argv: list[str] | None = None) -> int:
    """``ros2 run adaptive_smc scene --ros-args --params-file <case>.yaml``."""
    return run(SceneNode, "scene", argv)


if __name__ == "__main__":
    raise SystemExit(main())
