"""Which record series travel on which topic, in which message field and frame.

The table :data:`FLIGHT_TOPICS` is the single source for both the writer (series -> message
fields) and the reader (message fields -> series); it implements the topic <-> field map of
:mod:`adaptive_smc.flight_record` (brief §2–3: world = ENU, ``base_link`` = FLU).
Quaternions are stored ``[w, x, y, z]`` in a record and ``x, y, z, w`` in a message.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from rosbags.rosbag2.metadata import Qos
from rosbags.typesys import Stores, get_typestore

from adaptive_smc.bag.rosbag2_writer import offered_qos
from adaptive_smc.cdr import FixedLayout

#: Message definitions used for writing and reading (ROS 2 Jazzy common_interfaces).
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)

#: Topic carrying the record header (name, case, formulation, seed, meta, series) as JSON.
INFO_TOPIC = "/adaptive_smc/flight_info"
INFO_MSGTYPE = "std_msgs/msg/String"
DIAGNOSTICS_TOPIC = "/diagnostics"
DIAGNOSTICS_MSGTYPE = "diagnostic_msgs/msg/DiagnosticArray"

WORLD_FRAME = "world"
BODY_FRAME = "base_link"

#: The scene (:mod:`adaptive_smc.bag.scene`): transforms, moving markers, latched markers.
TF_TOPIC = "/tf"
TF_MSGTYPE = "tf2_msgs/msg/TFMessage"
MARKERS_TOPIC = "/scene/markers"
STATIC_MARKERS_TOPIC = "/scene/static"
MARKER_MSGTYPE = "visualization_msgs/msg/MarkerArray"

#: Path of the ``builtin_interfaces/Time`` stamp in every stamped message of the table.
STAMP_FIELD = "header.stamp"

_XYZ = (0, 1, 2)
_ANGULAR = (3, 4, 5)
_WXYZ_AS_XYZW = (1, 2, 3, 0)


@dataclass(frozen=True)
class Slot:
    """Columns of one record series carried by one message sub-structure.

    Attributes:
        field: dotted message field, e.g. ``"pose.pose.orientation"``.
        series: record series name (a key of ``SERIES_SHAPES``).
        columns: the series columns, in the order of the field's scalar leaves.
    """

    field: str
    series: str
    columns: tuple[int, ...]


@dataclass(frozen=True)
class TopicSpec:
    """One topic of a flight bag.

    Attributes:
        topic: fully qualified topic name as written; the reader also accepts a name that
            ends with it (namespaced recordings).
        msgtype: ROS 2 message type.
        strings: fixed string fields (frame ids) written into every message.
        slots: where each series lives in the message.
    """

    topic: str
    msgtype: str
    strings: dict[str, str]
    slots: tuple[Slot, ...]

    @cached_property
    def layout(self) -> FixedLayout:
        """CDR layout of this topic's messages (fixed size, since the frame ids are fixed)."""
        return FixedLayout(TYPESTORE, self.msgtype, self.strings)

    @property
    def series(self) -> tuple[str, ...]:
        """Record series this topic carries (each once, in slot order)."""
        return tuple(dict.fromkeys(slot.series for slot in self.slots))


def _stamped(topic: str, msgtype: str, frame: str, *slots: Slot) -> TopicSpec:
    return TopicSpec(topic, msgtype, {"header.frame_id": frame}, slots)


#: The flight topics. ``/odom`` comes first: its stamps are the record's time base. A series on
#: several topics (``attitude_reference_wxyz``) is read from the first one present in a bag.
FLIGHT_TOPICS: tuple[TopicSpec, ...] = (
    TopicSpec(
        "/odom", "nav_msgs/msg/Odometry",
        {"header.frame_id": WORLD_FRAME, "child_frame_id": BODY_FRAME},
        (Slot("pose.pose.position", "position_m", _XYZ),
         Slot("pose.pose.orientation", "orientation_wxyz", _WXYZ_AS_XYZW),
         Slot("twist.twist.linear", "velocity_body_mps", _XYZ),
         Slot("twist.twist.angular", "angular_velocity_body_radps", _XYZ)),
    ),
    _stamped("/cmd/wrench", "geometry_msgs/msg/WrenchStamped", BODY_FRAME,
             Slot("wrench.force", "force_body_n", _XYZ),
             Slot("wrench.torque", "torque_body_nm", _XYZ)),
    _stamped("/cmd/attitude", "geometry_msgs/msg/QuaternionStamped", WORLD_FRAME,
             Slot("quaternion", "attitude_reference_wxyz", _WXYZ_AS_XYZW)),
    _stamped("/controller/reference", "geometry_msgs/msg/PoseStamped", WORLD_FRAME,
             Slot("pose.position", "reference_position_m", _XYZ),
             Slot("pose.orientation", "attitude_reference_wxyz", _WXYZ_AS_XYZW)),
    _stamped("/controller/disturbance_estimate", "geometry_msgs/msg/AccelStamped", WORLD_FRAME,
             Slot("accel.linear", "disturbance_estimate", _XYZ),
             Slot("accel.angular", "disturbance_estimate", _ANGULAR)),
    _stamped("/plant/true_disturbance", "geometry_msgs/msg/AccelStamped", WORLD_FRAME,
             Slot("accel.linear", "true_disturbance", _XYZ),
             Slot("accel.angular", "true_disturbance", _ANGULAR)),
    _stamped("/controller/sliding_surface", "geometry_msgs/msg/TwistStamped", WORLD_FRAME,
             Slot("twist.linear", "sliding_surface", _XYZ),
             Slot("twist.angular", "sliding_surface", _ANGULAR)),
)

ODOM = FLIGHT_TOPICS[0]

#: What a live flight records (relative names, so a namespace applies): the plant's and the
#: controller's topics (docs/interfaces.md) and /diagnostics.
RECORDED_TOPICS: tuple[str, ...] = (*(spec.topic.lstrip("/") for spec in FLIGHT_TOPICS),
                                    DIAGNOSTICS_TOPIC)

#: Latched topics (transient local, depth 1): a late subscriber still gets their one message.
LATCHED_TOPICS = (INFO_TOPIC, STATIC_MARKERS_TOPIC)


def offered_qos_of(topic: str) -> list[Qos]:
    """The QoS this package's publisher of ``topic`` offers, for the bag's metadata: sensor
    data (best effort, depth 5) for odometry, latched for :data:`LATCHED_TOPICS`, depth 100
    for ``/tf`` (tf2's broadcaster), reliable depth 10 otherwise."""
    name = "/" + topic.lstrip("/")
    if name.endswith("/odom"):
        return [offered_qos(reliable=False, depth=5)]
    if name in LATCHED_TOPICS:
        return [offered_qos(transient_local=True, depth=1)]
    return [offered_qos(depth=100 if name == TF_TOPIC else 10)]


def table_topic(topic: str, table) -> str | None:
    """The entry of ``table`` (topic names) that ``topic`` is, matched by name relative to any
    namespace, or None: ``odom``, ``/odom`` and ``/uav1/odom`` all match ``/odom``."""
    name = topic.lstrip("/")
    for known in table:
        relative = known.lstrip("/")
        if name == relative or name.endswith("/" + relative):
            return known
    return None


def is_odometry(topic: str) -> bool:
    """Whether ``topic`` is the flight's ``/odom`` (relative to any namespace; published with
    sensor-data QoS)."""
    return table_topic(topic, (ODOM.topic,)) is not None


MATCHED_TOPIC = "recorder/matched_publishers"
"""The recorder's latched report of the publishers matched to each of its subscriptions
(``diagnostic_msgs/DiagnosticStatus``; :mod:`adaptive_smc.nodes.recorder`)."""
