"""Serve a live flight to Foxglove over its WebSocket protocol (``adaptive-smc fly --foxglove``).

For pip-only users, who have no ``foxglove_bridge``: the ``fly`` process subscribes to the
flight topics *raw* and hands each message, bytes as received, to a Foxglove WebSocket server
(the ``foxglove-sdk`` package, protocol ``foxglove.sdk.v1``; https://docs.foxglove.dev/docs/sdk)
on a channel of message encoding ``cdr`` with the type's ``ros2msg`` schema — what
``foxglove_bridge`` serves on a full ROS install, so Foxglove decodes it as ROS 2 data. The
scene (``/tf``, ``/scene/markers``, ``/scene/static``; :mod:`adaptive_smc.bag.live_scene`) is
computed from the same messages and served too: the static scene, when it changes (the
reference path grows), at most once per second. The layout shipped as
``share/adaptive_smc/config/foxglove/flight.json`` opens the live flight as it opens a bag.

The server listens on 127.0.0.1 only (``host``), the port is the caller's.
"""

from __future__ import annotations

import time
from functools import partial

import foxglove
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from ..bag.live_scene import SCENE_OUTPUTS, LiveScene, scene_input
from ..bag.topics import TYPESTORE, is_odometry
from ..nodes.recorder import message_class


def _channel(topic: str, msgtype: str) -> foxglove.Channel:
    """A channel carrying ROS 2 CDR messages of ``msgtype`` (schema: its ``ros2msg`` text)."""
    text, _ = TYPESTORE.generate_msgdef(msgtype, ros_version=2)
    return foxglove.Channel(topic, message_encoding="cdr",
                            schema=foxglove.Schema(name=msgtype, encoding="ros2msg",
                                                   data=text.encode()))


class FoxgloveRelay:
    """The flight's topics and scene, served to Foxglove (module docstring).

    Args:
        node: the node whose executor delivers the subscriptions.
        topics: (topic, message type) to relay; ``odom`` is subscribed best effort (its
            publisher's sensor-data QoS), the rest reliable.
        port: TCP port of the WebSocket server on 127.0.0.1.
    """

    def __init__(self, node: Node, topics: list[tuple[str, str]], port: int) -> None:
        self.server = foxglove.start_server(name="adaptive_smc fly", host="127.0.0.1",
                                            port=port)
        self.port = self.server.port
        self._scene = LiveScene()
        self._scene_channels = {topic: _channel(topic, msgtype)
                                for topic, msgtype in SCENE_OUTPUTS}
        for topic, msgtype in topics:
            name = node.resolve_topic_name(topic)
            best_effort = is_odometry(name)
            qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT if best_effort
                             else ReliabilityPolicy.RELIABLE)
            node.create_subscription(message_class(msgtype), topic,
                                     partial(self._relay, _channel(name, msgtype),
                                             scene_input(name, msgtype)), qos, raw=True)

    def _relay(self, channel: foxglove.Channel, known: str | None, data: bytes) -> None:
        log_ns = time.time_ns()
        channel.log(bytes(data), log_time=log_ns)
        if known is None:
            return
        for topic, entry_log_ns, message in self._scene.feed(known, log_ns, data):
            self._scene_channels[topic].log(message, log_time=entry_log_ns)
        if (static := self._scene.static_due(time.monotonic())) is not None:
            topic, _, message = static
            self._scene_channels[topic].log(message, log_time=log_ns)

    def close(self) -> None:
        """Stop the server (clients are disconnected)."""
        self.server.stop()
