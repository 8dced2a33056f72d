"""The latency baseline of ``bench_nodes.py``: a bare node answering odometry with a command.

Subscribes ``odom`` (nav_msgs/Odometry, sensor-data QoS, as the controller) and publishes, for
each sample, a ``cmd/wrench`` (geometry_msgs/WrenchStamped, depth 10, as the controller) with
the sample's stamp and a constant hover thrust — no control law. It is spun by the package's
own runner (same executor and spin loop as the controller) and publishes the way the
controller does (serialised, :mod:`adaptive_smc.nodes.serialized`), so the latency difference
between the two is the controller's work.

Usage (started by ``bench_nodes.py``): ``python benchmarks/echo_node.py --ros-args [...]``.
Without ``--ros-args`` it only prints this note and exits 0 (``make bench`` runs every
``benchmarks/*.py``; this file is a helper, not a benchmark).
"""

from __future__ import annotations

import sys

HOVER_THRUST_N = 9.81


def make_echo_node():
    """The echo node (imports rclpy lazily, so the note below needs no ROS)."""
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data

    from adaptive_smc.nodes.conversions import stamp_ns
    from adaptive_smc.nodes.serialized import wrench_bytes

    class EchoNode(Node):
        """odom → cmd/wrench with the same stamp."""

        def __init__(self) -> None:
            super().__init__("echo")
            self._pub = self.create_publisher(WrenchStamped, "cmd/wrench", 10)
            self.create_subscription(Odometry, "odom", self._on_odom, qos_profile_sensor_data)
            self.get_logger().info("echo: odom -> cmd/wrench")

        def _on_odom(self, msg: Odometry) -> None:
            self._pub.publish(wrench_bytes(stamp_ns(msg.header.stamp), HOVER_THRUST_N,
                                           (0.0, 0.0, 0.0)))

    return EchoNode()


def main(argv: list[str] | None = None) -> int:
    """Run the echo node until SIGINT/SIGTERM (exit 0)."""
    argv = list(sys.argv if argv is None else argv)
    if "--ros-args" not in argv:
        print("echo_node.py: the baseline node of bench_nodes.py (run that one); "
              "start it by hand with: python benchmarks/echo_node.py --ros-args")
        return 0
    from adaptive_smc.nodes.runner import run

    return run(make_echo_node, "echo", argv)


if __name__ == "__main__":
    raise SystemExit(main())
