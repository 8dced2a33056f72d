"""ROS message ↔ core conversions (ENU/FLU on both sides; see docs/interfaces.md).

Only construction and reading of messages lives here; no control or physics.
"""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import (
    AccelStamped,
    PoseStamped,
    QuaternionStamped,
    TwistStamped,
    WrenchStamped,
)
from nav_msgs.msg import Odometry

from ..core.controllers.interface import VehicleState
from ..core.plant.sensors import Odometry as OdometrySample
from ..core.rotations import quat_to_matrix
from ..mavlink.bridge.mocap import MocapSample

WORLD_FRAME = "world"
BODY_FRAME = "base_link"


def stamp_ns(stamp: Time) -> int:
    """A ``builtin_interfaces/Time`` in nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def time_msg(ns: int) -> Time:
    """Nanoseconds → ``builtin_interfaces/Time``."""
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def _set_vec(target, values) -> None:
    target.x, target.y, target.z = (float(v) for v in values)


def _set_quat(target, wxyz) -> None:
    target.w, target.x, target.y, target.z = (float(v) for v in wxyz)


def odometry_msg(ns: int, sample: OdometrySample, index: int = 0) -> Odometry:
    """nav_msgs/Odometry of one flight of an odometry sample (pose world, twist base_link)."""
    msg = Odometry()
    msg.header.stamp = time_msg(ns)
    msg.header.frame_id = WORLD_FRAME
    msg.child_frame_id = BODY_FRAME
    _set_vec(msg.pose.pose.position, sample.position_m[index])
    _set_quat(msg.pose.pose.orientation, sample.orientation_wxyz[index])
    _set_vec(msg.twist.twist.linear, sample.velocity_body_mps[index])
    _set_vec(msg.twist.twist.angular, sample.angular_velocity_body_radps[index])
    return msg


def state_from_odometry(msg: Odometry) -> VehicleState:
    """VehicleState (B = 1) from nav_msgs/Odometry: the body-frame twist is rotated to world."""
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    q = np.array([[o.w, o.x, o.y, o.z]])
    norm = np.linalg.norm(q)
    q = q / norm if norm > 0 else q
    velocity_world = quat_to_matrix(q)[0] @ np.array([v.x, v.y, v.z])
    return VehicleState(np.array([[p.x, p.y, p.z]]), velocity_world[None], q,
                        np.array([[w.x, w.y, w.z]]))


def wrench_msg(ns: int, thrust_n: float, torque_nm) -> WrenchStamped:
    """cmd/wrench: force.z = collective thrust [N], torque = body moments [N·m], base_link."""
    msg = WrenchStamped()
    msg.header.stamp = time_msg(ns)
    msg.header.frame_id = BODY_FRAME
    msg.wrench.force.z = float(thrust_n)
    _set_vec(msg.wrench.torque, torque_nm)
    return msg


def quaternion_msg(ns: int, wxyz) -> QuaternionStamped:
    """cmd/attitude: attitude reference world←base_link."""
    msg = QuaternionStamped()
    msg.header.stamp = time_msg(ns)
    msg.header.frame_id = WORLD_FRAME
    _set_quat(msg.quaternion, wxyz)
    return msg


def pose_msg(ns: int, position_m, wxyz) -> PoseStamped:
    """controller/reference: position and attitude reference in world."""
    msg = PoseStamped()
    msg.header.stamp = time_msg(ns)
    msg.header.frame_id = WORLD_FRAME
    _set_vec(msg.pose.position, position_m)
    _set_quat(msg.pose.orientation, wxyz)
    return msg


def _six_vector_msg(cls, field: str, ns: int, six):
    msg = cls()
    msg.header.stamp = time_msg(ns)
    msg.header.frame_id = WORLD_FRAME
    body = getattr(msg, field)
    _set_vec(body.linear, six[:3])
    _set_vec(body.angular, six[3:])
    return msg


def accel_msg(ns: int, six) -> AccelStamped:
    """A 6-vector [x, y, z, φ, θ, ψ] as AccelStamped (linear m/s², angular rad/s²), world."""
    return _six_vector_msg(AccelStamped, "accel", ns, six)


def twist_msg(ns: int, six) -> TwistStamped:
    """The sliding surface S (m/s, rad/s) as TwistStamped, world."""
    return _six_vector_msg(TwistStamped, "twist", ns, six)


def mocap_sample(msg: Odometry) -> MocapSample:
    """The MAVLink layer's mocap sample (ENU/FLU, covariances row-major) of an ``odom`` message."""
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    return MocapSample(stamp_ns(msg.header.stamp), (p.x, p.y, p.z), (o.w, o.x, o.y, o.z),
                       (v.x, v.y, v.z), (w.x, w.y, w.z), tuple(msg.pose.covariance),
                       tuple(msg.twist.covariance))


def odometry_is_finite(msg: Odometry) -> bool:
    """Every number a controller reads from the message is finite."""
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    return bool(np.all(np.isfinite([p.x, p.y, p.z, o.w, o.x, o.y, o.z, v.x, v.y, v.z,
                                    w.x, w.y, w.z])))
