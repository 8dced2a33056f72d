"""Waiting for a recorder: a publisher that must lose nothing to the bag holds its first sample
until the recorder's report says DDS has matched it.

The recorder (:mod:`.recorder`) publishes, latched (transient local), on
``recorder/matched_publishers`` a DiagnosticStatus whose key/values are, per recorded topic,
the number of publishers DDS has *matched* to its subscription
(``Subscription.get_publisher_count()``). A reliable sample sent before that match is lost to
the recorder (the graph shows an endpoint before DDS has matched it), so the plant of ``fly``
holds t = 0, and the SITL tooling's Vicon its first capture, until this report covers the
publishers it sees in the graph.
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile


class RecorderMatch:
    """The latest ``recorder/matched_publishers`` report seen by ``node`` (nothing to wait for
    when ``topic`` is empty)."""

    def __init__(self, node: Node, topic: str) -> None:
        self._node = node
        self.enabled = bool(topic)
        """A recorder is to be waited for."""
        self._matched: dict[str, int] | None = None
        if self.enabled:
            latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
            node.create_subscription(DiagnosticStatus, topic, self._on_report, latched)

    def _on_report(self, msg: DiagnosticStatus) -> None:
        matched = {}
        for kv in msg.values:
            try:
                matched[self._node.resolve_topic_name(kv.key)] = int(kv.value)
            except ValueError:
                continue
        self._matched = matched

    def caught_up(self, topics: list[str] | None = None) -> bool:
        """The recorder has matched every publisher the node sees in the graph on each of
        ``topics`` (default: every topic of the report; a topic the report lacks is not caught
        up): nothing sent from now on is lost to the bag. True when nothing is to be waited
        for."""
        if not self.enabled:
            return True
        matched = self._matched
        if matched is None:
            return False
        wanted = matched if topics is None else [self._node.resolve_topic_name(t) for t in topics]
        return all(matched.get(topic, -1) >= self._node.count_publishers(topic)
                   for topic in wanted)
