"""``recorder`` node: write topics into a rosbag2 (MCAP) bag, bytes exactly as received.

For pip-only installs, where ``ros2 bag record`` is missing. Each configured topic is
subscribed *raw* (``create_subscription(..., raw=True)``): the callback gets the serialised
CDR bytes off the wire and they go into the bag untouched — nothing is decoded or re-encoded.
The log time of a message is its receive time on the node clock (sim time with
``use_sim_time``; 0 until the first ``/clock``). Relative topic names take the node's
namespace; the bag stores the resolved names.

QoS: keep-last ``qos_depth``, volatile; *reliable* for every topic except those listed in
``best_effort_topics`` (default: ``odom``, published with sensor-data QoS — a reliable
subscription would not match a best-effort publisher). A best-effort subscription to a reliable
publisher would also match, but drops samples under load (measured: 15 % of the controller's
topics in a busy 20 s flight), so reliable is used wherever the publisher offers it.

Parameters (all read-only: they fix the bag's layout):

* ``topics`` — topics to record (default: the flight topics, see :data:`DEFAULT_TOPICS`).
* ``types`` — one message type per topic (``nav_msgs/msg/Odometry``); an empty entry (the
  default: all empty) looks that topic up in the package's table
  (:mod:`adaptive_smc.bag.topics`). A topic that is neither typed nor in the table is refused
  at start.
* ``output`` — the bag directory to create (default ``bags/flight_<UTC time>``); it must not
  exist yet.
* ``flush_period_s`` — at least this often the received messages reach the ``.mcap`` file.
* ``qos_depth`` — subscription queue per topic.
* ``best_effort_topics`` — topics subscribed best effort (their publishers are).
* ``scene`` — also write the 3-D scene computed from the recorded flight topics
  (:mod:`adaptive_smc.bag.live_scene`): ``/tf``, ``/scene/markers`` and, at the end,
  ``/scene/static`` (default true; needs ``odom`` among the topics).

Matching report: the recorder publishes, latched, on ``recorder/matched_publishers``
(``diagnostic_msgs/DiagnosticStatus``, a key per recorded topic, the value the number of
publishers DDS has *matched* to its subscription — ``Subscription.get_publisher_count()``, not
the graph) whenever those numbers change. A message sent before its writer is matched to this
reader is lost to the bag; a plant started with ``start.recorder_status`` holds t = 0 until
this report covers every publisher it sees (``adaptive-smc fly`` does).

``metadata.yaml`` is rosbag2's: ``ros_distro: jazzy`` and, per topic, the QoS this package's
publisher of it offers (:func:`~adaptive_smc.bag.topics.offered_qos_of`).

Crash safety: on SIGINT/SIGTERM the bag is closed completely (summary, footer,
``metadata.yaml``) and the process exits 0. On SIGKILL the file holds every message up to
the last flush, i.e. all but at most the last ``flush_period_s``; ``adaptive-smc bag-recover
BAG`` (:func:`adaptive_smc.bag.recover.recover_bag`) then makes it readable.
"""

from __future__ import annotations

import importlib
from datetime import datetime, timezone
from functools import partial
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import Connection
from rosbags.rosbag2 import WriterError

from ..bag.live_scene import SCENE_OUTPUTS, LiveScene, has_odometry, scene_input
from ..bag.recover import FlushingWriter
from ..bag.topics import (
    DIAGNOSTICS_MSGTYPE,
    DIAGNOSTICS_TOPIC,
    FLIGHT_TOPICS,
    INFO_MSGTYPE,
    INFO_TOPIC,
    MATCHED_TOPIC,
    RECORDED_TOPICS,
    TYPESTORE,
    is_odometry,
    offered_qos_of,
    table_topic,
)
from ..params.schema import ParameterError, ParamSpec
from .ros_params import declare
from .runner import run

#: Recorded by default: what the plant and controller publish (docs/interfaces.md).
DEFAULT_TOPICS = RECORDED_TOPICS

#: Topic -> type of the package's topics, for topics given without a type.
KNOWN_TYPES: dict[str, str] = {
    **{spec.topic: spec.msgtype for spec in FLIGHT_TOPICS},
    DIAGNOSTICS_TOPIC: DIAGNOSTICS_MSGTYPE,
    INFO_TOPIC: INFO_MSGTYPE,
}

SPECS = {
    "output": ParamSpec("bag directory to create; must not exist yet", read_only=True),
    "flush_period_s": ParamSpec("received messages reach the bag file at least this often; "
                                "a SIGKILL loses at most this much [s]", low=0.0, high=10.0,
                                low_exclusive=True, read_only=True),
    "qos_depth": ParamSpec("subscription queue depth per topic (keep-last) [messages]",
                           low=1, high=100000, read_only=True),
    "scene": ParamSpec("also write /tf and the scene markers computed from the recorded "
                       "flight topics (needs odom among them)", read_only=True),
}


def default_output(now: datetime | None = None) -> str:
    """``bags/flight_<UTC time, e.g. 20260101T120000Z>`` for ``now`` (default: the present)."""
    return f"bags/flight_{(now or datetime.now(timezone.utc)):%Y%m%dT%H%M%SZ}"


def known_type(topic: str) -> str | None:
    """The table's type for ``topic`` (:func:`table_topic` of :data:`KNOWN_TYPES`), or None."""
    known = table_topic(topic, KNOWN_TYPES)
    return None if known is None else KNOWN_TYPES[known]


def topic_types(topics: list[str], types: list[str]) -> list[str]:
    """The message type of each topic: its entry of ``types``, or the table's when that is "".

    Raises:
        ParameterError: ``types`` has the wrong length, a topic has no type, or a type is not
            one that rosbags knows the definition of (ROS 2 Jazzy).
    """
    if len(types) != len(topics):
        raise ParameterError(f"types: {len(types)} entries for {len(topics)} topics; allowed: "
                             "one type per topic ('' = the package's table)")
    result = []
    for topic, given in zip(topics, types):
        msgtype = given or known_type(topic)
        if msgtype is None:
            raise ParameterError(
                f"topics: no message type known for topic {topic!r} (not a topic of this "
                "package); give one type per topic in 'types', e.g. nav_msgs/msg/Odometry")
        if msgtype not in TYPESTORE.types:
            raise ParameterError(f"types: {msgtype!r} (topic {topic!r}) is not a ROS 2 Jazzy "
                                 "message type known to rosbags; allowed: e.g. "
                                 "nav_msgs/msg/Odometry")
        result.append(msgtype)
    return result


def message_class(msgtype: str) -> type:
    """The rclpy message class of ``msgtype`` (``pkg/msg/Name``).

    Raises:
        ParameterError: the type's Python package is not installed.
    """
    package, kind, name = msgtype.split("/")
    try:
        return getattr(importlib.import_module(f"{package}.{kind}"), name)
    except (ImportError, AttributeError):
        raise ParameterError(f"types: {msgtype!r} is not installed for rclpy (no {package}."
                             f"{kind}.{name}); allowed: an installed message type") from None


MATCHED_PERIOD_S = 0.05
"""How often the matched-publisher counts are checked (steady time) [s]."""


class RecorderNode(Node):
    """Records topics raw into an MCAP bag (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__("recorder")
        topics = self._declare_strings(
            "topics", list(DEFAULT_TOPICS),
            "topics to record; relative names take the node's namespace")
        if not topics:
            raise ParameterError("topics: empty; allowed: a list of one or more topic names")
        table = [""] * len(topics)
        types = self._declare_strings(
            "types", table,
            "message type per topic (e.g. nav_msgs/msg/Odometry), same length as topics; "
            "'' = the package's table (default: all '')") or table
        output = Path(declare(self, "output", default_output(), SPECS["output"]))
        flush_period_s = declare(self, "flush_period_s", 1.0, SPECS["flush_period_s"])
        qos_depth = declare(self, "qos_depth", 100, SPECS["qos_depth"])
        with_scene = bool(declare(self, "scene", True, SPECS["scene"]))

        msgtypes = topic_types(topics, types)
        classes = [message_class(msgtype) for msgtype in msgtypes]
        try:
            resolved = [self.resolve_topic_name(topic) for topic in topics]
        except RuntimeError as exc:  # rclpy's RCLError
            raise ParameterError(f"topics: {exc}") from None
        if len(set(resolved)) != len(resolved):
            raise ParameterError(f"topics: a topic appears twice in {resolved}; allowed: "
                                 "distinct topics")
        if output.exists():
            raise ParameterError(f"output: {str(output)!r} exists already; allowed: a new path")

        self._output = output
        self._writer = FlushingWriter(output)
        try:
            self._writer.open()
        except (OSError, WriterError) as exc:
            raise ParameterError(f"output: cannot create {str(output)!r}: {exc}") from None
        connections = [self._writer.add_connection(topic, msgtype, typestore=TYPESTORE,
                                                   offered_qos_profiles=offered_qos_of(topic))
                       for topic, msgtype in zip(resolved, msgtypes)]
        self._scene: LiveScene | None = None
        self._scene_inputs: dict[int, str] = {}  # connection id -> scene input
        if with_scene and has_odometry(topics):
            self._scene = LiveScene()
            self._scene_outputs = {
                topic: self._writer.add_connection(topic, msgtype, typestore=TYPESTORE,
                                                   offered_qos_profiles=offered_qos_of(topic))
                for topic, msgtype in SCENE_OUTPUTS}
            for topic, msgtype, connection in zip(topics, msgtypes, connections):
                if (known := scene_input(topic, msgtype)) is not None:
                    self._scene_inputs[connection.id] = known
        self._writer.flush()

        best_effort = {self.resolve_topic_name(t) for t in self._declare_strings(
            "best_effort_topics", ["odom"], "topics subscribed best effort (their publishers "
            "use sensor-data QoS); all others reliable")}

        def qos(topic: str) -> QoSProfile:
            return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=qos_depth,
                              reliability=ReliabilityPolicy.BEST_EFFORT if topic in best_effort
                              else ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.VOLATILE)

        self._receipt_clock = self.get_clock()
        # odom last: a plant that starts once its odom has subscribers (start.odom_subscribers)
        # then finds every other subscription of this recorder already created.
        subscriptions = sorted(zip(topics, resolved, classes, connections),
                               key=lambda entry: is_odometry(entry[0]))
        self._recorded = [
            (name, self.create_subscription(cls, topic, partial(self._on_message, connection),
                                            qos(name), raw=True))
            for topic, name, cls, connection in subscriptions]
        self._matched: dict[str, str] | None = None
        self._matched_pub = self.create_publisher(
            DiagnosticStatus, MATCHED_TOPIC,
            QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.create_timer(MATCHED_PERIOD_S, self._report_matched,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        # Wall (steady) time, not the node clock: flushing must go on when sim time stalls.
        self.create_timer(flush_period_s, self._writer.flush,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"recording {len(topics)} topics into {output} (flushed every {flush_period_s:g} s): "
            + ", ".join(f"{t} [{m}]" for t, m in zip(resolved, msgtypes)))

    def _declare_strings(self, name: str, default: list[str], description: str) -> list[str]:
        """Declare a read-only string-array parameter (``default`` not empty); its value.

        An override ``[]`` carries no type in ROS and leaves the parameter unset; it reads as
        ``[]``.
        """
        descriptor = ParameterDescriptor(type=ParameterType.PARAMETER_STRING_ARRAY,
                                         description=description, read_only=True)
        try:
            value = self.declare_parameter(name, default, descriptor).value
        except InvalidParameterTypeException as exc:
            raise ParameterError(f"{name}: wrong type ({exc}); allowed: a list of strings, "
                                 "e.g. [odom, cmd/wrench]") from None
        return [] if value is None else list(value)

    def _report_matched(self) -> None:
        """``recorder/matched_publishers`` when a subscription's matched count changed."""
        matched = {name: str(sub.get_publisher_count()) for name, sub in self._recorded}
        if matched == self._matched:
            return
        self._matched = matched
        self._matched_pub.publish(DiagnosticStatus(
            name="recorder", message="matched publishers per topic",
            values=[KeyValue(key=k, value=v) for k, v in matched.items()]))

    def _on_message(self, connection: Connection, data: bytes) -> None:
        """Store one message's serialised bytes, stamped with the receive time (and the scene
        messages it makes)."""
        log_ns = self._receipt_clock.now().nanoseconds
        self._writer.write(connection, log_ns, data)
        if self._scene is not None and connection.id in self._scene_inputs:
            self._write_scene(self._scene.feed(self._scene_inputs[connection.id], log_ns, data))

    def _write_scene(self, entries) -> None:
        for topic, log_ns, data in entries:
            self._writer.write(self._scene_outputs[topic], log_ns, data)

    def close(self) -> None:
        """Close the bag completely (the static scene first): last chunk, summary, footer and
        ``metadata.yaml``."""
        if self._scene is not None and (static := self._scene.static()) is not None:
            self._write_scene([static])
        count = sum(self._writer.counts.values())
        self._writer.close()
        self.get_logger().info(f"closed bag {self._output}: {count} messages")


def main(argv: list[str] | None = None) -> int:
    """``ros2 run adaptive_smc recorder --ros-args -p output:=bags/flight1``."""
    return run(RecorderNode, "recorder", argv)


if __name__ == "__main__":
    raise SystemExit(main())
