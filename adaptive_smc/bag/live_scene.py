"""The 3-D scene of a live recording, built from the flight topics as they arrive.

The recorder (:mod:`adaptive_smc.nodes.recorder`) records the flight topics raw; this module
turns the decoded ``odom``, ``controller/reference``, disturbance and flight-info messages into
the same scene messages the headless writer puts in a bag (:mod:`adaptive_smc.bag.scene`):
``/tf`` for every odometry and reference sample, the moving markers once per
1/:data:`~adaptive_smc.bag.scene.MARKER_RATE_HZ` of odometry stamps, and — when the recording
ends, since only then is the reference path known — the static scene, logged at the time of
the first odometry sample so that a player shows it (latched) from the start. pip-only
installs have no ``tf2_msgs`` for rclpy, so ``/tf`` cannot be subscribed there; computed here
it is in every bag either way.
"""

from __future__ import annotations

import json

import numpy as np

from adaptive_smc.bag import scene
from adaptive_smc.bag.topics import (
    FLIGHT_TOPICS,
    INFO_MSGTYPE,
    INFO_TOPIC,
    MARKER_MSGTYPE,
    MARKERS_TOPIC,
    STATIC_MARKERS_TOPIC,
    TF_MSGTYPE,
    TF_TOPIC,
    TYPESTORE,
    is_odometry,
    table_topic,
)

#: (topic, log time [ns], serialised message) to write.
Entry = tuple[str, int, bytes]

STATIC_PERIOD_S = 1.0
"""A live publisher re-sends the static scene at most this often [s] (:meth:`LiveScene.
static_due`)."""

#: The scene's inputs: flight topic -> the :class:`LiveScene` method that takes its messages.
SCENE_INPUTS = {"/odom": "on_odometry", "/controller/reference": "on_reference",
                "/controller/disturbance_estimate": "on_estimate",
                "/plant/true_disturbance": "on_truth", INFO_TOPIC: "on_info"}
_INPUT_TYPES = {**{spec.topic: spec.msgtype for spec in FLIGHT_TOPICS}, INFO_TOPIC: INFO_MSGTYPE}
#: The scene's outputs: (topic, type).
SCENE_OUTPUTS = ((TF_TOPIC, TF_MSGTYPE), (MARKERS_TOPIC, MARKER_MSGTYPE),
                 (STATIC_MARKERS_TOPIC, MARKER_MSGTYPE))


def scene_input(topic: str, msgtype: str) -> str | None:
    """The scene input (a key of :data:`SCENE_INPUTS`) that ``topic`` of type ``msgtype`` is
    (matched relative to any namespace), or None."""
    known = table_topic(topic, SCENE_INPUTS)
    return known if known is not None and _INPUT_TYPES[known] == msgtype else None


def has_odometry(topics) -> bool:
    """Whether the odometry, which the scene is built around, is among ``topics``."""
    return any(is_odometry(topic) for topic in topics)


def _stamp_ns(header) -> int:
    return int(header.stamp.sec) * 10**9 + int(header.stamp.nanosec)


def _position(point) -> np.ndarray:
    return np.array([[point.x, point.y, point.z]], dtype=float)


def _wxyz(q) -> np.ndarray:
    return np.array([[q.w, q.x, q.y, q.z]], dtype=float)


def _vector(v) -> np.ndarray:
    return np.array([v.x, v.y, v.z], dtype=float)


class LiveScene:
    """Scene messages from decoded flight messages (``rosbags`` message objects). Every
    ``on_*`` takes (log time [ns], message) and returns the entries to write."""

    def __init__(self) -> None:
        self._estimate = np.full(3, np.nan)
        self._truth = np.full(3, np.nan)
        self._first: tuple[int, int] | None = None  # (log time, stamp) of the first odometry
        self._slot = -1
        self._path: list[np.ndarray] = []
        self._path_slot = -1
        self._static_sent_s = -float("inf")
        self.wall: scene.Wall | None = None
        """The wall to draw: from the flight info's ``meta["wall"]``, or set directly."""

    def _marker_slot(self, stamp_ns: int) -> int:
        assert self._first is not None
        return (stamp_ns - self._first[1]) // round(1e9 / scene.MARKER_RATE_HZ)

    def on_odometry(self, log_ns: int, msg) -> list[Entry]:
        """``/tf`` world → base_link; the moving markers when a new marker period begins."""
        stamp = _stamp_ns(msg.header)
        if self._first is None:
            self._first = (log_ns, stamp)
        position, q = _position(msg.pose.pose.position), _wxyz(msg.pose.pose.orientation)
        out = [(TF_TOPIC, log_ns,
                scene.transforms(scene.VEHICLE_TF, np.array([stamp]), position, q)[0])]
        slot = self._marker_slot(stamp)
        if slot > self._slot:
            self._slot = slot
            out.append((MARKERS_TOPIC, log_ns, scene.moving_markers(
                np.array([stamp]), position, q, self._estimate[None], self._truth[None])[0]))
        return out

    def on_reference(self, log_ns: int, msg) -> list[Entry]:
        """``/tf`` world → reference (the attitude reference as its orientation); the path
        keeps one point per marker period."""
        stamp = _stamp_ns(msg.header)
        position, q = _position(msg.pose.position), _wxyz(msg.pose.orientation)
        if not np.linalg.norm(q) > 0:
            q = np.array([[1.0, 0.0, 0.0, 0.0]])
        if self._first is not None and (slot := self._marker_slot(stamp)) > self._path_slot:
            self._path_slot = slot
            self._path.append(position[0])
        return [(TF_TOPIC, log_ns,
                 scene.transforms(scene.REFERENCE_TF, np.array([stamp]), position, q)[0])]

    def on_estimate(self, _log_ns: int, msg) -> list[Entry]:
        """The latest disturbance estimate Δ̂ (its translational part) for the arrows."""
        self._estimate = _vector(msg.accel.linear)
        return []

    def on_truth(self, _log_ns: int, msg) -> list[Entry]:
        """The latest true disturbance Δ (its translational part) for the arrows."""
        self._truth = _vector(msg.accel.linear)
        return []

    def on_info(self, _log_ns: int, msg) -> list[Entry]:
        """The flight-info JSON: its ``meta`` names the wall (``meta["wall"]``)."""
        try:
            self.wall = scene.Wall.from_meta(dict(json.loads(msg.data).get("meta") or {}))
        except (ValueError, AttributeError, KeyError, TypeError):
            self.wall = None
        return []

    def feed(self, known: str, log_ns: int, data: bytes | memoryview) -> list[Entry]:
        """The entries a message of scene input ``known`` (:func:`scene_input`), serialised as
        received, makes."""
        msg = TYPESTORE.deserialize_cdr(bytes(data), _INPUT_TYPES[known])
        return getattr(self, SCENE_INPUTS[known])(log_ns, msg)

    def static_due(self, now_s: float) -> Entry | None:
        """For a live publisher: :meth:`static` at most once per :data:`STATIC_PERIOD_S` of
        ``now_s`` (a monotonic clock [s]; the reference path grows), else None."""
        if now_s - self._static_sent_s < STATIC_PERIOD_S:
            return None
        entry = self.static()
        if entry is not None:
            self._static_sent_s = now_s
        return entry

    def static(self) -> Entry | None:
        """The static scene (ground, wall, reference path) at the first odometry's log time,
        or None before any odometry."""
        if self._first is None:
            return None
        path = np.array(self._path) if self._path else np.zeros((0, 3))
        return (STATIC_MARKERS_TOPIC, self._first[0],
                scene.static_markers(self._first[1], self.wall, path))
