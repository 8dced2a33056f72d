"""``mocap_odometry`` node: a motion-capture pose stream → the odometry the controller flies on.

ROS 2 motion-capture drivers (vrpn_mocap, motion_capture_tracking, the Vicon and OptiTrack
bridges) publish ``geometry_msgs/PoseStamped``; the controller takes ``nav_msgs/Odometry``.
This node subscribes ``mocap/pose`` (sensor-data QoS, which matches reliable and best-effort
publishers; remap it to the driver's topic) and publishes ``odom`` (sensor-data QoS): the
pose as measured, ``header.frame_id`` from the pose (the mocap's world, ENU), child frame
``base_link`` (FLU), the twist — linear velocity and angular rate in ``base_link`` — from the
α–β trackers of :class:`~adaptive_smc.core.pose_twist.PoseTwistEstimator` (the paper computed
the velocities from the Vicon positions). One odometry message per accepted pose, same stamp:
the estimate adds no transport delay, only the trackers' lag (docs/ros.md, "Motion-capture
input").

Samples are refused and counted as the controller refuses odometry
(:mod:`.sample_gate`: non-finite, out of order, older than ``timeout_s`` on arrival); a gap
longer than ``max_gap_s`` restarts the trackers (velocity and rate from zero). ``/diagnostics``
(1 Hz) carries the counts, the gains and the pose rate.

Parameters (read-only): ``rate_hz`` (the nominal pose rate the gains are for),
``position_noise_m``, ``acceleration_noise_mps2``, ``attitude_noise_rad``,
``angular_acceleration_noise_radps2``, ``max_gap_s``, ``timeout_s``, ``child_frame_id``.
"""

from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data

from ..core.pose_twist import PoseTwistEstimator, PoseTwistParams
from ..params.schema import ParamSpec
from .conversions import stamp_ns, time_msg
from .ros_params import declare
from .runner import run
from .sample_gate import REASONS, SampleGate

DEFAULTS = PoseTwistParams()
PARAMS = {
    "rate_hz": (100.0, ParamSpec("nominal pose rate the gains are designed for [Hz]",
                                 low=1.0, high=2000.0)),
    "position_noise_m": (DEFAULTS.position_noise_m, ParamSpec(
        "σ of the measured position [m]", low=0.0, high=1.0, low_exclusive=True)),
    "acceleration_noise_mps2": (DEFAULTS.acceleration_noise_mps2, ParamSpec(
        "σ of the vehicle's white-noise acceleration [m/s²]", low=0.0, high=1000.0,
        low_exclusive=True)),
    "attitude_noise_rad": (DEFAULTS.attitude_noise_rad, ParamSpec(
        "σ of the measured attitude per axis [rad]", low=0.0, high=1.0, low_exclusive=True)),
    "angular_acceleration_noise_radps2": (DEFAULTS.angular_acceleration_noise_radps2, ParamSpec(
        "σ of the white-noise angular acceleration [rad/s²]", low=0.0, high=1e5,
        low_exclusive=True)),
    "max_gap_s": (DEFAULTS.max_gap_s, ParamSpec(
        "a longer gap between poses restarts the trackers [s]", low=0.0, high=10.0,
        low_exclusive=True)),
    "timeout_s": (0.1, ParamSpec("poses older than this on arrival are refused (stale) [s]",
                                 low=0.0, high=10.0, low_exclusive=True)),
    "child_frame_id": ("base_link", ParamSpec("child frame of the odometry (the body, FLU)")),
}


def _pose_arrays(msg: PoseStamped) -> tuple[np.ndarray, np.ndarray]:
    p, q = msg.pose.position, msg.pose.orientation
    return np.array([[p.x, p.y, p.z]]), np.array([[q.w, q.x, q.y, q.z]])


class MocapOdometryNode(Node):
    """PoseStamped → Odometry with an estimated twist (module docstring)."""

    def __init__(self) -> None:
        super().__init__("mocap_odometry")
        values = {name: declare(self, name, default, spec)
                  for name, (default, spec) in PARAMS.items()}
        params = PoseTwistParams(
            position_noise_m=values["position_noise_m"],
            acceleration_noise_mps2=values["acceleration_noise_mps2"],
            attitude_noise_rad=values["attitude_noise_rad"],
            angular_acceleration_noise_radps2=values["angular_acceleration_noise_radps2"],
            max_gap_s=values["max_gap_s"])
        self._estimator = PoseTwistEstimator(1, float(values["rate_hz"]), params)
        self._gate = SampleGate(int(values["timeout_s"] * 1e9))
        self._child = str(values["child_frame_id"])
        self._counts = {"accepted": 0, **dict.fromkeys(REASONS, 0)}
        self._odom_pub = self.create_publisher(Odometry, "odom", qos_profile_sensor_data)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_subscription(PoseStamped, "mocap/pose", self._on_pose,
                                 qos_profile_sensor_data)
        self.create_timer(1.0, self._publish_diagnostics)
        a_p, b_p = self._estimator.position_gains
        a_q, b_q = self._estimator.attitude_gains
        self.get_logger().info(
            f"mocap_odometry: mocap/pose -> odom at {values['rate_hz']:g} Hz nominal; "
            f"position α {a_p:.3f} β {b_p:.3f}, attitude α {a_q:.3f} β {b_q:.3f}")

    def _on_pose(self, msg: PoseStamped) -> None:
        stamp = stamp_ns(msg.header.stamp)
        position, q = _pose_arrays(msg)
        finite = bool(np.all(np.isfinite(position)) and np.all(np.isfinite(q))
                      and np.linalg.norm(q) > 0.0)
        refused, _ = self._gate.check(stamp, self.get_clock().now().nanoseconds, finite)
        if refused is not None:
            self._counts[refused] += 1
            return
        self._counts["accepted"] += 1
        est = self._estimator
        est.update(stamp * 1e-9, position, q)
        out = Odometry()
        out.header.stamp = msg.header.stamp
        out.header.frame_id = msg.header.frame_id
        out.child_frame_id = self._child
        out.pose.pose = msg.pose
        v = est.velocity_body_mps()[0]
        w = est.angular_velocity_body_radps[0]
        out.twist.twist.linear.x, out.twist.twist.linear.y, out.twist.twist.linear.z = map(
            float, v)
        out.twist.twist.angular.x, out.twist.twist.angular.y, out.twist.twist.angular.z = map(
            float, w)
        self._odom_pub.publish(out)

    def _publish_diagnostics(self) -> None:
        status = DiagnosticStatus(name="adaptive_smc: mocap_odometry", hardware_id="mocap")
        waiting = self._counts["accepted"] == 0
        status.level = DiagnosticStatus.WARN if waiting else DiagnosticStatus.OK
        status.message = "waiting for poses" if waiting else "running"
        status.values = [KeyValue(key=k, value=str(v)) for k, v in self._counts.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = time_msg(self.get_clock().now().nanoseconds)
        self._diag_pub.publish(msg)


def main(argv: list[str] | None = None) -> int:
    """``ros2 run adaptive_smc mocap_odometry --ros-args -r mocap/pose:=/vrpn/uav1/pose``."""
    return run(MocapOdometryNode, "mocap_odometry", argv)


if __name__ == "__main__":
    raise SystemExit(main())
