"""The nodes' per-sample messages, serialised directly (CDR bytes for rclpy's
``Publisher.publish(bytes)``): the controller's five, the plant's odometry and true
disturbance, the bridge's vehicle odometry.

The bytes are :meth:`adaptive_smc.cdr.FixedLayout.packer`'s, the layouts read from rclpy's own
message classes (:class:`RclpyFieldDefinitions`), so a node loads no ``rosbags`` typestore
(0.16 s of start-up); the types and frame ids are the flight-bag table's
(:data:`adaptive_smc.bag.topics.FLIGHT_TOPICS`; ``test_serialized.py`` checks that both give the
same bytes). A message costs ≈ 2 µs to serialise here and ≈ 3 µs to publish, where rclpy's own
conversion of a message object is ≈ 10 µs before the same 3 µs (docs/design.md, "Serialised
publishing"): on the controller's odometry → command path that was most of its time.
Messages are *read* as rclpy objects (:mod:`adaptive_smc.nodes.conversions`). Frames: world
ENU, base_link FLU.
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Sequence

from geometry_msgs.msg import (
    AccelStamped,
    PoseStamped,
    QuaternionStamped,
    TwistStamped,
    WrenchStamped,
)
from nav_msgs.msg import Odometry
from rosbags.interfaces import Nodetype

from ..cdr import FixedLayout
from ..core.plant.sensors import Odometry as OdometrySample

WORLD_FRAME = "world"
BODY_FRAME = "base_link"
STAMP_FIELD = "header.stamp"

#: rosidl primitive names (rclpy's ``get_fields_and_field_types``) → ROS 2 ``.msg`` names.
_PRIMITIVES = {
    "double": "float64", "float": "float32", "boolean": "bool", "octet": "byte",
    **{name: name for name in ("char", "int8", "uint8", "int16", "uint16", "int32", "uint32",
                               "int64", "uint64", "string")},
}
_ARRAY = re.compile(r"^(\w+)\[(\d+)\]$")


def type_name(message_class: type) -> str:
    """``geometry_msgs/msg/WrenchStamped`` of rclpy's ``WrenchStamped`` class."""
    return f"{message_class.__module__.split('.')[0]}/msg/{message_class.__name__}"


class RclpyFieldDefinitions:
    """Message definitions read from rclpy's generated classes, in the form of a ``rosbags``
    typestore's ``fielddefs`` (:class:`adaptive_smc.cdr.FieldDefinitions`): primitives,
    strings, fixed arrays of primitives and nested messages; a type with anything else
    (sequences, bounded strings) raises ValueError when a layout reads it."""

    def __init__(self) -> None:
        self.fielddefs = _Definitions()


class _Definitions(dict):
    def __missing__(self, name: str):
        package, _, message = name.split("/")
        cls = getattr(importlib.import_module(f"{package}.msg"), message)
        fields = [(field, self._field(name, field, kind))
                  for field, kind in cls.get_fields_and_field_types().items()]
        self[name] = ([], fields)
        return self[name]

    @staticmethod
    def _field(owner: str, field: str, kind: str) -> tuple[Nodetype, object]:
        if kind in _PRIMITIVES:
            return Nodetype.BASE, (_PRIMITIVES[kind], 0)
        if (array := _ARRAY.match(kind)) and array.group(1) in _PRIMITIVES:
            return Nodetype.ARRAY, ((Nodetype.BASE, (_PRIMITIVES[array.group(1)], 0)),
                                    int(array.group(2)))
        if re.fullmatch(r"\w+/\w+", kind):
            package, message = kind.split("/")
            return Nodetype.NAME, f"{package}/msg/{message}"
        raise ValueError(f"{owner}.{field}: field type {kind!r} is not supported")


RCLPY_TYPES = RclpyFieldDefinitions()


def layout(message_class: type, frame_id: str, child_frame_id: str | None = None
           ) -> FixedLayout:
    """The fixed layout of ``message_class`` with its header's (and child) frame id."""
    strings = {"header.frame_id": frame_id}
    if child_frame_id is not None:
        strings["child_frame_id"] = child_frame_id
    return FixedLayout(RCLPY_TYPES, type_name(message_class), strings)


class StampedSerializer:
    """One stamped message type with its fixed frame (and child frame): stamp + the numbers of
    the ``body`` fields, the other fields zero."""

    def __init__(self, message_class: type, frame_id: str, *body: str,
                 child_frame_id: str | None = None) -> None:
        self.layout = layout(message_class, frame_id, child_frame_id)
        self._packer = self.layout.packer((STAMP_FIELD, *body))

    def __call__(self, stamp_ns: int, *numbers: float) -> bytes:
        """The message stamped ``stamp_ns`` [ns] with the body's ``numbers`` in declaration
        order (``x, y, z``; a quaternion ``x, y, z, w``)."""
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        return self._packer.pack(sec, nanosec, *numbers)


WRENCH = StampedSerializer(WrenchStamped, BODY_FRAME, "wrench")
ATTITUDE = StampedSerializer(QuaternionStamped, WORLD_FRAME, "quaternion")
POSE = StampedSerializer(PoseStamped, WORLD_FRAME, "pose")
ACCEL = StampedSerializer(AccelStamped, WORLD_FRAME, "accel")
TWIST = StampedSerializer(TwistStamped, WORLD_FRAME, "twist")
ODOMETRY = StampedSerializer(Odometry, WORLD_FRAME, "pose.pose.position",
                             "pose.pose.orientation", "twist.twist.linear",
                             "twist.twist.angular", child_frame_id=BODY_FRAME)


def wrench_bytes(stamp_ns: int, thrust_n: float, torque_nm: Sequence[float]) -> bytes:
    """``cmd/wrench`` (geometry_msgs/WrenchStamped, base_link): force.z = collective thrust
    [N], torque = body moments [N·m]."""
    return WRENCH(stamp_ns, 0.0, 0.0, thrust_n, *torque_nm)


def attitude_bytes(stamp_ns: int, wxyz: Sequence[float]) -> bytes:
    """``cmd/attitude`` (geometry_msgs/QuaternionStamped): attitude reference world ←
    base_link, given w, x, y, z."""
    w, x, y, z = wxyz
    return ATTITUDE(stamp_ns, x, y, z, w)


def pose_bytes(stamp_ns: int, position_m: Sequence[float], wxyz: Sequence[float]) -> bytes:
    """``controller/reference`` / ``cmd/position`` (geometry_msgs/PoseStamped, world):
    position [m] and attitude (w, x, y, z)."""
    w, x, y, z = wxyz
    return POSE(stamp_ns, *position_m, x, y, z, w)


def accel_bytes(stamp_ns: int, six: Sequence[float]) -> bytes:
    """``controller/disturbance_estimate``, ``plant/true_disturbance`` (geometry_msgs/
    AccelStamped, world): the 6-vector [x, y, z, φ, θ, ψ] as linear [m/s²] and angular
    [rad/s²]."""
    return ACCEL(stamp_ns, *six)


def twist_bytes(stamp_ns: int, six: Sequence[float]) -> bytes:
    """``controller/sliding_surface`` (geometry_msgs/TwistStamped, world): S as linear [m/s]
    and angular [rad/s]."""
    return TWIST(stamp_ns, *six)


def odometry_bytes(stamp_ns: int, sample: OdometrySample, index: int = 0) -> bytes:
    """``odom``, ``vehicle/odom`` (nav_msgs/Odometry, frame world, child base_link): flight
    ``index`` of an odometry sample — pose in world, twist in base_link; covariances zero."""
    w, x, y, z = sample.orientation_wxyz[index].tolist()
    return ODOMETRY(stamp_ns, *sample.position_m[index].tolist(), x, y, z, w,
                    *sample.velocity_body_mps[index].tolist(),
                    *sample.angular_velocity_body_radps[index].tolist())
