"""The flight's 3-D scene as ROS messages: ``/tf`` and markers, for RViz and Foxglove.

What a bag needs so that a 3-D panel can show the flight (REP-105 frame names, ENU world):

* ``/tf`` (``tf2_msgs/msg/TFMessage``): ``world → base_link`` from each odometry sample (the
  measured pose, FLU body) and ``world → reference`` from each reference sample (the reference
  position, with the attitude reference as its orientation), one transform per message, stamped
  like the sample it comes from;
* ``/scene/markers`` (``visualization_msgs/msg/MarkerArray``, at most :data:`MARKER_RATE_HZ`):
  the vehicle (a box of the arm span), the disturbance estimate Δ̂ and the true disturbance Δ
  as arrows from the vehicle's position, :data:`ARROW_M_PER_MPS2` metres per m/s² (the
  translational part, world frame) — the paper's Fig. 8/10 quantity, seen where it acts;
* ``/scene/static`` (the same type, once, *transient local* so a late subscriber still gets it:
  latched): the ground plane, the wall (when the case has one) and the reference path.

Every message here has fixed strings and a fixed number of elements, except the static one, so
they are encoded for all rows at once (:class:`~adaptive_smc.cdr.FixedLayout`); the static
one, a single message, is a ``rosbags`` message object. Both the headless bag writer
(:mod:`adaptive_smc.bag.writer`) and the live recorder use this module, so a bag from
``make experiment`` and one from ``adaptive-smc fly`` show the same scene.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adaptive_smc.bag.topics import (
    BODY_FRAME,
    MARKER_MSGTYPE,
    TF_MSGTYPE,
    TYPESTORE,
    WORLD_FRAME,
)
from adaptive_smc.cdr import FixedLayout

REFERENCE_FRAME = "reference"
"""Child frame of the reference pose in ``/tf``."""

MARKER_RATE_HZ = 10.0
"""Largest rate of the moving markers [Hz] (enough to watch; keeps bags small)."""
ARROW_M_PER_MPS2 = 0.1
"""Arrow length per m/s² of disturbance acceleration [m/(m/s²)]."""
VEHICLE_BOX_M = (0.3, 0.3, 0.08)
"""Size of the vehicle box [m] (about the paper's quadrotor's arm span and body height)."""

ARROW, CUBE, LINE_STRIP = 0, 1, 4  # visualization_msgs/Marker types
GROUND_SIZE_M = 6.0
WALL_WIDTH_M, WALL_HEIGHT_M, WALL_THICKNESS_M = 4.0, 3.0, 0.05

#: (namespace, RGBA) of the moving markers, in message order.
MOVING = (("vehicle", (0.2, 0.4, 0.9, 1.0)), ("disturbance_estimate", (1.0, 0.55, 0.0, 1.0)),
          ("true_disturbance", (0.1, 0.7, 0.2, 1.0)))


def _tf_layout(child: str) -> FixedLayout:
    return FixedLayout(TYPESTORE, TF_MSGTYPE, {"transforms.0.header.frame_id": WORLD_FRAME,
                                               "transforms.0.child_frame_id": child},
                       {"transforms": 1})


def _markers_layout() -> FixedLayout:
    empty = ("points", "colors", "uv_coordinates", "texture.data", "mesh_file.data")
    strings = {f"markers.{i}.{field}": value for i, (ns, _) in enumerate(MOVING)
               for field, value in (("header.frame_id", WORLD_FRAME), ("ns", ns))}
    sequences = {"markers": len(MOVING),
                 **{f"markers.{i}.{field}": 0 for i in range(len(MOVING)) for field in empty}}
    return FixedLayout(TYPESTORE, MARKER_MSGTYPE, strings, sequences, default_string="")


VEHICLE_TF = _tf_layout(BODY_FRAME)
REFERENCE_TF = _tf_layout(REFERENCE_FRAME)
MOVING_MARKERS = _markers_layout()


def _stamp_columns(stamp_ns: np.ndarray) -> np.ndarray:
    sec, nanosec = np.divmod(np.asarray(stamp_ns, dtype=np.int64), 10**9)
    return np.stack([sec, nanosec], axis=1)


def _xyzw(wxyz: np.ndarray) -> np.ndarray:
    return np.asarray(wxyz)[:, [1, 2, 3, 0]]


def _rows(blob: np.ndarray) -> list[bytes]:
    return [row.tobytes() for row in blob]


def transforms(layout: FixedLayout, stamp_ns: np.ndarray, position_m: np.ndarray,
               orientation_wxyz: np.ndarray) -> list[bytes]:
    """Serialised ``/tf`` messages of one child frame (``layout``: :data:`VEHICLE_TF` or
    :data:`REFERENCE_TF`), one per row: translation world ENU [m], rotation world←child."""
    n = len(stamp_ns)
    return _rows(layout.encode(n, {
        "transforms.0.header.stamp": _stamp_columns(stamp_ns),
        "transforms.0.transform.translation": position_m,
        "transforms.0.transform.rotation": _xyzw(orientation_wxyz)}))


def arrow_orientation_wxyz(vector: np.ndarray) -> np.ndarray:
    """Rotations (n, 4) taking the x axis onto each (n, 3) ``vector`` (an ARROW marker points
    along its x axis); identity for a zero vector, a half turn about z for −x."""
    v = np.asarray(vector, dtype=float)
    norm = np.linalg.norm(v, axis=1, keepdims=True)
    u = np.divide(v, norm, out=np.zeros_like(v), where=norm > 0)
    q = np.column_stack([1.0 + u[:, 0], np.zeros(len(u)), -u[:, 2], u[:, 1]])  # [1+x·u, x×u]
    opposite = q[:, 0] < 1e-9
    q[opposite] = (0.0, 0.0, 0.0, 1.0)
    q[(norm[:, 0] == 0)] = (1.0, 0.0, 0.0, 0.0)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def moving_markers(stamp_ns: np.ndarray, position_m: np.ndarray, orientation_wxyz: np.ndarray,
                   estimate_mps2: np.ndarray, truth_mps2: np.ndarray) -> list[bytes]:
    """Serialised ``/scene/markers`` messages, one per row: the vehicle box at its pose and the
    Δ̂ / Δ arrows (n, 3) [m/s², world] from its position; NaN (a series not there) draws no
    arrow."""
    n = len(stamp_ns)
    values: dict[str, np.ndarray] = {}
    stamps = _stamp_columns(stamp_ns)
    for i, (_, rgba) in enumerate(MOVING):
        values[f"markers.{i}.header.stamp"] = stamps
        values[f"markers.{i}.id"] = np.full(n, i)
        values[f"markers.{i}.pose.position"] = position_m
        values[f"markers.{i}.color"] = np.broadcast_to(rgba, (n, 4))
    values["markers.0.type"] = np.full(n, CUBE)
    values["markers.0.pose.orientation"] = _xyzw(orientation_wxyz)
    values["markers.0.scale"] = np.broadcast_to(VEHICLE_BOX_M, (n, 3))
    for i, vector in ((1, estimate_mps2), (2, truth_mps2)):
        vector = np.nan_to_num(np.asarray(vector, dtype=float), nan=0.0)
        length = ARROW_M_PER_MPS2 * np.linalg.norm(vector, axis=1)
        values[f"markers.{i}.type"] = np.full(n, ARROW)
        values[f"markers.{i}.pose.orientation"] = _xyzw(arrow_orientation_wxyz(vector))
        values[f"markers.{i}.scale"] = np.column_stack([length, np.full(n, 0.02),
                                                        np.full(n, 0.04)])
    return _rows(MOVING_MARKERS.encode(n, values))


def marker_rows(stamp_ns: np.ndarray) -> np.ndarray:
    """Indices of the rows that get moving markers: the first, then one per
    1/:data:`MARKER_RATE_HZ` of stamps."""
    period_ns = round(1e9 / MARKER_RATE_HZ)
    stamps = np.asarray(stamp_ns, dtype=np.int64)
    if not len(stamps):
        return np.zeros(0, dtype=int)
    slot = (stamps - stamps[0]) // period_ns
    return np.flatnonzero(np.r_[True, np.diff(slot) > 0])


@dataclass(frozen=True)
class Wall:
    """The wall plane as the case sets it (:class:`~adaptive_smc.core.aerodynamics.wall_effect.
    WallParams`): a point (x, y) [m] and the horizontal normal into the free space."""

    point_m: tuple[float, float]
    normal: tuple[float, float]

    @staticmethod
    def from_meta(meta: dict) -> Wall | None:
        """The wall a flight's ``meta["wall"]`` (:func:`~adaptive_smc.flight_record.wall_meta`)
        describes, or None."""
        wall = meta.get("wall")
        return None if not wall else Wall(tuple(wall["point_m"]), tuple(wall["normal"]))



def _marker(stamp_ns: int, ns: str, kind: int, position: tuple[float, float, float],
            yaw_rad: float, scale: tuple[float, float, float],
            rgba: tuple[float, float, float, float], points: np.ndarray | None = None) -> object:
    t = TYPESTORE.types
    sec, nanosec = divmod(int(stamp_ns), 10**9)
    header = t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=sec,
                                                                             nanosec=nanosec),
                                      frame_id=WORLD_FRAME)
    point = t["geometry_msgs/msg/Point"]
    half = yaw_rad / 2.0
    empty = np.zeros(0, dtype=np.uint8)
    return t["visualization_msgs/msg/Marker"](
        header=header, ns=ns, id=0, type=kind, action=0,
        pose=t["geometry_msgs/msg/Pose"](position=point(*map(float, position)),
                                         orientation=t["geometry_msgs/msg/Quaternion"](
                                             x=0.0, y=0.0, z=np.sin(half), w=np.cos(half))),
        scale=t["geometry_msgs/msg/Vector3"](*map(float, scale)),
        color=t["std_msgs/msg/ColorRGBA"](*map(float, rgba)),
        lifetime=t["builtin_interfaces/msg/Duration"](sec=0, nanosec=0), frame_locked=False,
        points=[] if points is None else [point(*map(float, p)) for p in points], colors=[],
        texture_resource="",
        texture=t["sensor_msgs/msg/CompressedImage"](header=header, format="", data=empty),
        uv_coordinates=[], text="", mesh_resource="",
        mesh_file=t["visualization_msgs/msg/MeshFile"](filename="", data=empty),
        mesh_use_embedded_materials=False)


def static_markers(stamp_ns: int, wall: Wall | None, reference_path_m: np.ndarray) -> bytes:
    """The serialised ``/scene/static`` message: ground (z = 0), the wall (if any), the
    reference path (m, 3) [m, world ENU] as a line (NaN rows left out)."""
    markers = [_marker(stamp_ns, "ground", CUBE, (0.0, 0.0, -0.005), 0.0,
                       (GROUND_SIZE_M, GROUND_SIZE_M, 0.01), (0.5, 0.5, 0.5, 0.6))]
    if wall is not None:
        normal = np.asarray(wall.normal, dtype=float) / np.linalg.norm(wall.normal)
        centre = np.asarray(wall.point_m) - normal * WALL_THICKNESS_M / 2.0
        markers.append(_marker(stamp_ns, "wall", CUBE,
                               (centre[0], centre[1], WALL_HEIGHT_M / 2.0),
                               float(np.arctan2(normal[1], normal[0])),
                               (WALL_THICKNESS_M, WALL_WIDTH_M, WALL_HEIGHT_M),
                               (0.8, 0.7, 0.6, 0.8)))
    path = np.asarray(reference_path_m, dtype=float).reshape(-1, 3)
    path = path[np.all(np.isfinite(path), axis=1)]
    if len(path) >= 2:
        markers.append(_marker(stamp_ns, "reference_path", LINE_STRIP, (0.0, 0.0, 0.0), 0.0,
                               (0.01, 0.0, 0.0), (0.9, 0.1, 0.1, 1.0), points=path))
    array = TYPESTORE.types[MARKER_MSGTYPE](markers=markers)
    return bytes(TYPESTORE.serialize_cdr(array, MARKER_MSGTYPE))
