"""ROS message ↔ core conversions (ENU/FLU on both sides; see docs/interfaces.md).

Only construction and reading of messages lives here; no control or physics. The builders
take an optional ``into`` message to refill instead of building a new one: rclpy serialises a
message when it is published, so a node may reuse one object per publisher (the controller
does, on its latency path: building a stamped message costs several µs of Python).
"""

from __future__ import annotations

import math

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
from ..core.rotations import rotation_matrix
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
    x, y, z = values
    target.x, target.y, target.z = float(x), float(y), float(z)


def _set_quat(target, wxyz) -> None:
    w, x, y, z = wxyz
    target.w, target.x, target.y, target.z = float(w), float(x), float(y), float(z)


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


def odometry_numbers(msg: Odometry) -> tuple[float, ...]:
    """The 13 numbers a controller reads from nav_msgs/Odometry, read once: position (world)
    [m], orientation w, x, y, z (world ← base_link), linear velocity (base_link) [m/s],
    angular velocity (base_link) [rad/s]."""
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    return (p.x, p.y, p.z, o.w, o.x, o.y, o.z, v.x, v.y, v.z, w.x, w.y, w.z)


def numbers_are_finite(numbers: tuple[float, ...]) -> bool:
    """Every number is finite (no NaN, no ±inf)."""
    return all(map(math.isfinite, numbers))


def state_from_odometry(numbers: tuple[float, ...]) -> VehicleState:
    """VehicleState (B = 1) from :func:`odometry_numbers`: the quaternion normalised (a zero
    one kept), the body-frame velocity rotated to world."""
    px, py, pz, qw, qx, qy, qz, vx, vy, vz, wx, wy, wz = numbers
    norm = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    if norm > 0.0:
        qw, qx, qy, qz = qw / norm, qx / norm, qy / norm, qz / norm
    r = rotation_matrix(qw, qx, qy, qz)
    velocity_world = (r[0] * vx + r[1] * vy + r[2] * vz, r[3] * vx + r[4] * vy + r[5] * vz,
                      r[6] * vx + r[7] * vy + r[8] * vz)
    return VehicleState(np.array([[px, py, pz]]), np.array([velocity_world]),
                        np.array([[qw, qx, qy, qz]]), np.array([[wx, wy, wz]]))


def wrench_msg(ns: int, thrust_n: float, torque_nm,
               into: WrenchStamped | None = None) -> WrenchStamped:
    """cmd/wrench: force.z = collective thrust [N], torque = body moments [N·m], base_link."""
    msg = WrenchStamped() if into is None else into
    msg.header.stamp = time_msg(ns)
    msg.header.frame_id = BODY_FRAME
    msg.wrench.force.z = float(thrust_n)
    _set_vec(msg.wrench.torque, torque_nm)
    return msg


def quaternion_msg(ns: int, wxyz, into: QuaternionStamped | None = None) -> QuaternionStamped:
    """cmd/attitude: attitude reference world←base_link."""
    msg = QuaternionStamped() if into is None else into
    msg.header.stamp = time_msg(ns)
    msg.header.frame_id = WORLD_FRAME
    _set_quat(msg.quaternion, wxyz)
    return msg


def pose_msg(ns: int, position_m, wxyz, into: PoseStamped | None = None) -> PoseStamped:
    """controller/reference: position and attitude reference in world."""
    msg = PoseStamped() if into is None else into
    msg.header.stamp = time_msg(ns)
    msg.header.frame_id = WORLD_FRAME
    _set_vec(msg.pose.position, position_m)
    _set_quat(msg.pose.orientation, wxyz)
    return msg


def _six_vector_msg(cls, field: str, ns: int, six, into=None):
    msg = cls() if into is None else into
    msg.header.stamp = time_msg(ns)
    msg.header.frame_id = WORLD_FRAME
    body = getattr(msg, field)
    _set_vec(body.linear, six[:3])
    _set_vec(body.angular, six[3:])
    return msg


def accel_msg(ns: int, six, into: AccelStamped | None = None) -> AccelStamped:
    """A 6-vector [x, y, z, φ, θ, ψ] as AccelStamped (linear m/s², angular rad/s²), world."""
    return _six_vector_msg(AccelStamped, "accel", ns, six, into)


def twist_msg(ns: int, six, into: TwistStamped | None = None) -> TwistStamped:
    """The sliding surface S (m/s, rad/s) as TwistStamped, world."""
    return _six_vector_msg(TwistStamped, "twist", ns, six, into)


def mocap_sample(msg: Odometry) -> MocapSample:
    """The MAVLink layer's mocap sample (ENU/FLU, covariances row-major) of an ``odom`` message."""
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    return MocapSample(stamp_ns(msg.header.stamp), (p.x, p.y, p.z), (o.w, o.x, o.y, o.z),
                       (v.x, v.y, v.z), (w.x, w.y, w.z), tuple(msg.pose.covariance),
                       tuple(msg.twist.covariance))
