"""The nodes' per-sample messages, serialised directly (CDR bytes for rclpy's
``Publisher.publish(bytes)``): the controller's five, the plant's odometry and true
disturbance, the bridge's vehicle odometry.

Each topic's layout — message type and frame id — is the flight-bag table's
(:data:`adaptive_smc.bag.topics.FLIGHT_TOPICS`), so a node and a bag cannot disagree on a frame;
the bytes are :meth:`adaptive_smc.bag.cdr.FixedLayout.packer`'s. A message costs ≈ 2 µs to
serialise here and ≈ 3 µs to publish, where rclpy's own conversion of a message object is
≈ 10 µs before the same 3 µs (docs/design.md, "Serialised publishing"): on the controller's
odometry → command path that was most of its time. Messages are *read* as rclpy objects
(:mod:`adaptive_smc.nodes.conversions`). Frames: world ENU and base_link FLU, as in
:mod:`adaptive_smc.nodes.conversions`.
"""

from __future__ import annotations

from collections.abc import Sequence

from ..bag.topics import FLIGHT_TOPICS, ODOM, STAMP_FIELD
from ..core.plant.sensors import Odometry as OdometrySample

_LAYOUTS = {spec.topic: spec.layout for spec in FLIGHT_TOPICS}


class StampedSerializer:
    """One stamped message type with its fixed frame: stamp + the numbers of one field."""

    def __init__(self, topic: str, body: str) -> None:
        self._packer = _LAYOUTS[topic].packer((STAMP_FIELD, body))

    def __call__(self, stamp_ns: int, *numbers: float) -> bytes:
        """The message stamped ``stamp_ns`` [ns] with the body's ``numbers`` in declaration
        order (``x, y, z``; a quaternion ``x, y, z, w``)."""
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        return self._packer.pack(sec, nanosec, *numbers)


_WRENCH = StampedSerializer("/cmd/wrench", "wrench")
_ATTITUDE = StampedSerializer("/cmd/attitude", "quaternion")
_POSE = StampedSerializer("/controller/reference", "pose")
_ACCEL = StampedSerializer("/controller/disturbance_estimate", "accel")  # = true_disturbance's
_TWIST = StampedSerializer("/controller/sliding_surface", "twist")
_ODOMETRY = ODOM.layout.packer((STAMP_FIELD, "pose.pose.position", "pose.pose.orientation",
                                "twist.twist.linear", "twist.twist.angular"))


def wrench_bytes(stamp_ns: int, thrust_n: float, torque_nm: Sequence[float]) -> bytes:
    """``cmd/wrench`` (geometry_msgs/WrenchStamped, base_link): force.z = collective thrust
    [N], torque = body moments [N·m]."""
    return _WRENCH(stamp_ns, 0.0, 0.0, thrust_n, *torque_nm)


def attitude_bytes(stamp_ns: int, wxyz: Sequence[float]) -> bytes:
    """``cmd/attitude`` (geometry_msgs/QuaternionStamped): attitude reference world ←
    base_link, given w, x, y, z."""
    w, x, y, z = wxyz
    return _ATTITUDE(stamp_ns, x, y, z, w)


def pose_bytes(stamp_ns: int, position_m: Sequence[float], wxyz: Sequence[float]) -> bytes:
    """``controller/reference`` / ``cmd/position`` (geometry_msgs/PoseStamped, world):
    position [m] and attitude (w, x, y, z)."""
    w, x, y, z = wxyz
    return _POSE(stamp_ns, *position_m, x, y, z, w)


def accel_bytes(stamp_ns: int, six: Sequence[float]) -> bytes:
    """``controller/disturbance_estimate``, ``plant/true_disturbance`` (geometry_msgs/
    AccelStamped, world): the 6-vector [x, y, z, φ, θ, ψ] as linear [m/s²] and angular
    [rad/s²]."""
    return _ACCEL(stamp_ns, *six)


def twist_bytes(stamp_ns: int, six: Sequence[float]) -> bytes:
    """``controller/sliding_surface`` (geometry_msgs/TwistStamped, world): S as linear [m/s]
    and angular [rad/s]."""
    return _TWIST(stamp_ns, *six)


def odometry_bytes(stamp_ns: int, sample: OdometrySample, index: int = 0) -> bytes:
    """``odom``, ``vehicle/odom`` (nav_msgs/Odometry, frame world, child base_link): flight
    ``index`` of an odometry sample — pose in world, twist in base_link; covariances zero."""
    w, x, y, z = sample.orientation_wxyz[index].tolist()
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    return _ODOMETRY.pack(sec, nanosec, *sample.position_m[index].tolist(), x, y, z, w,
                          *sample.velocity_body_mps[index].tolist(),
                          *sample.angular_velocity_body_radps[index].tolist())
