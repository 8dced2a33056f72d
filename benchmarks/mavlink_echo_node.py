"""The latency baseline of ``bench_bridge.py``: ROS command in → one MAVLink frame out, bare.

Subscribes ``cmd/wrench`` (depth 10, as the bridge) and, for each message, sends one
SET_ATTITUDE_TARGET (identity quaternion, throttle = ``force.z`` / 18 N) with pymavlink to
``udpout:127.0.0.1:<port>`` — no pairing, no frame conversion, no thrust model, no stream
thread. It is spun by the package's runner (the EventsExecutor), so the latency difference
against the bridge is the bridge's own work plus its executor.

Usage (started by ``bench_bridge.py``): ``python benchmarks/mavlink_echo_node.py <port>
--ros-args``. Without ``--ros-args`` it only prints this note and exits 0 (``make bench`` runs
every ``benchmarks/*.py``; this file is a helper, not a benchmark).
"""

from __future__ import annotations

import os
import sys

MAX_THRUST_N = 18.0


def make_echo_node(port: int):
    """The echo node (imports rclpy and pymavlink lazily)."""
    os.environ.setdefault("MAVLINK20", "1")
    from geometry_msgs.msg import WrenchStamped
    from pymavlink import mavutil
    from rclpy.node import Node

    class MavlinkEchoNode(Node):
        """cmd/wrench → SET_ATTITUDE_TARGET."""

        def __init__(self) -> None:
            super().__init__("mavlink_echo")
            self._conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}",
                                                    source_system=1, source_component=191)
            self.create_subscription(WrenchStamped, "cmd/wrench", self._on_wrench, 10)
            self.get_logger().info(f"mavlink_echo: cmd/wrench -> udpout:127.0.0.1:{port}")

        def _on_wrench(self, msg: WrenchStamped) -> None:
            self._conn.mav.set_attitude_target_send(0, 1, 1, 7, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0,
                                                    0.0, msg.wrench.force.z / MAX_THRUST_N)

    return MavlinkEchoNode()


def main(argv: list[str] | None = None) -> int:
    """Run the echo node until SIGINT/SIGTERM (exit 0)."""
    argv = list(sys.argv if argv is None else argv)
    if "--ros-args" not in argv:
        print("mavlink_echo_node.py: the baseline node of bench_bridge.py (run that one)")
        return 0
    from adaptive_smc.nodes.runner import run

    port = int(argv[1])
    return run(lambda: make_echo_node(port), "mavlink_echo", argv)


if __name__ == "__main__":
    raise SystemExit(main())
