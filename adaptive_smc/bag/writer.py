"""Write a :class:`~adaptive_smc.flight_record.FlightRecord` as one rosbag2 (MCAP) bag.

Each series of the record goes out on its topic (:data:`~adaptive_smc.bag.topics.FLIGHT_TOPICS`),
one message per record row, with ``header.stamp`` = bag log time = the row's ``stamp_ns``.
The fixed-size flight messages are encoded for all rows at once
(:class:`~adaptive_smc.cdr.FixedLayout`); the header JSON and diagnostics, a handful of
messages, go through ``rosbags``' serialiser.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin

from adaptive_smc.bag import scene
from adaptive_smc.bag.diagnostics import Diagnostic, serialize_diagnostic
from adaptive_smc.bag.errors import BagError
from adaptive_smc.bag.paths import PARTIAL_SUFFIX
from adaptive_smc.bag.rosbag2_writer import Rosbag2Writer
from adaptive_smc.bag.topics import (
    DIAGNOSTICS_MSGTYPE,
    DIAGNOSTICS_TOPIC,
    FLIGHT_TOPICS,
    INFO_MSGTYPE,
    INFO_TOPIC,
    MARKER_MSGTYPE,
    MARKERS_TOPIC,
    ODOM,
    STAMP_FIELD,
    STATIC_MARKERS_TOPIC,
    TF_MSGTYPE,
    TF_TOPIC,
    TYPESTORE,
    TopicSpec,
    offered_qos_of,
)
from adaptive_smc.flight_record import FlightRecord

#: Largest stamp a ``builtin_interfaces/Time`` (int32 seconds) holds [ns].
MAX_STAMP_NS = (2**31 - 1) * 10**9

#: (topic, type, log stamps [ns], serialised messages) of one topic's messages.
_Stream = tuple[str, str, Sequence[int], Sequence[bytes | memoryview]]


def _json_default(value: object) -> object:
    """Make NumPy scalars and arrays in ``meta`` JSON-able."""
    if isinstance(value, (np.ndarray, np.generic)):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def flight_info_json(record: FlightRecord) -> str:
    """The record header (name, case, formulation, seed, meta) plus its series names, as JSON."""
    return json.dumps({**record.header(), "series": list(record.series)},
                      default=_json_default)


def topic_values(spec: TopicSpec, record: FlightRecord) -> dict[str, np.ndarray]:
    """Field values of all of one topic's messages, one row per record row.

    Returns ``{field path: (n, k) array}`` for :meth:`FixedLayout.encode`: the header stamp
    ``[sec, nanosec]`` and each slot's series columns; a series absent from the record is NaN.
    """
    n = len(record)
    sec, nanosec = np.divmod(record.stamp_ns, 10**9)
    values = {STAMP_FIELD: np.stack([sec, nanosec], axis=1)}
    for slot in spec.slots:
        series = record.series.get(slot.series)
        values[slot.field] = (np.full((n, len(slot.columns)), np.nan) if series is None
                              else series[:, slot.columns])
    return values


def _flight_stream(spec: TopicSpec, record: FlightRecord) -> _Stream:
    """All of one topic's messages, encoded at once."""
    n = len(record)
    blob = spec.layout.encode(n, topic_values(spec, record)).tobytes()
    size = spec.layout.size
    return (spec.topic, spec.msgtype, record.stamp_ns.tolist(),
            [blob[i:i + size] for i in range(0, n * size, size)])


def _finite_rows(series: np.ndarray | None, n: int) -> np.ndarray:
    """Mask (n,) of the rows where ``series`` (absent: none) has no NaN."""
    if series is None:
        return np.zeros(n, dtype=bool)
    return np.all(np.isfinite(series.reshape(n, -1)), axis=1)


def _linear(record: FlightRecord, name: str) -> np.ndarray:
    """The translational part (n, 3) of a disturbance series (NaN when absent)."""
    series = record.series.get(name)
    return np.full((len(record), 3), np.nan) if series is None else series[:, :3]


def scene_streams(record: FlightRecord) -> list[_Stream]:
    """``/tf``, ``/scene/markers`` and ``/scene/static`` of ``record`` (:mod:`.scene`): the
    vehicle's transform per odometry row, the reference's per reference row, moving markers at
    :data:`~adaptive_smc.bag.scene.MARKER_RATE_HZ`, the static scene at the first stamp (the
    wall from ``meta["wall"]``, if there)."""
    stamps, n = record.stamp_ns, len(record)
    position, attitude = record.series.get("position_m"), record.series.get("orientation_wxyz")
    if not n or position is None or attitude is None:
        return []
    tf_stamps = [stamps]
    tf_data = scene.transforms(scene.VEHICLE_TF, stamps, position, attitude)
    reference = record.series.get("reference_position_m")
    with_reference = _finite_rows(reference, n)
    if with_reference.any():
        reference_attitude = record.series.get("attitude_reference_wxyz")
        q = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        level = _finite_rows(reference_attitude, n)
        if reference_attitude is not None:
            q[level] = reference_attitude[level]
        tf_stamps.append(stamps[with_reference])
        tf_data += scene.transforms(scene.REFERENCE_TF, stamps[with_reference],
                                    reference[with_reference], q[with_reference])
    rows = scene.marker_rows(stamps)
    moving = scene.moving_markers(stamps[rows], position[rows], attitude[rows],
                                  _linear(record, "disturbance_estimate")[rows],
                                  _linear(record, "true_disturbance")[rows])
    static = scene.static_markers(
        int(stamps[0]), scene.Wall.from_meta(record.meta),
        reference[rows] if reference is not None else np.zeros((0, 3)))
    return [(TF_TOPIC, TF_MSGTYPE, np.concatenate(tf_stamps).tolist(), tf_data),
            (MARKERS_TOPIC, MARKER_MSGTYPE, stamps[rows].tolist(), moving),
            (STATIC_MARKERS_TOPIC, MARKER_MSGTYPE, [int(stamps[0])], [static])]


def _check_stamps(path: Path, stamps: np.ndarray, what: str) -> None:
    if stamps.size and (stamps.min() < 0 or stamps.max() > MAX_STAMP_NS):
        raise BagError(f"{path}: {what} stamps must lie in [0, {MAX_STAMP_NS}] ns "
                       f"(builtin_interfaces/Time), got [{stamps.min()}, {stamps.max()}]")


def _streams(path: Path, record: FlightRecord,
             diagnostics: Iterable[Diagnostic | tuple]) -> list[_Stream]:
    stamps = record.stamp_ns
    _check_stamps(path, stamps, "record")
    if np.any(np.diff(stamps) <= 0):
        raise BagError(f"{path}: record stamps must be strictly increasing (one odometry "
                       "sample per row); rows are matched across topics by stamp")
    first = int(stamps[0]) if len(record) else 0
    info = TYPESTORE.types[INFO_MSGTYPE](data=flight_info_json(record))
    streams = [(INFO_TOPIC, INFO_MSGTYPE, [first], [TYPESTORE.serialize_cdr(info, INFO_MSGTYPE)])]
    streams += [_flight_stream(spec, record) for spec in FLIGHT_TOPICS
                if spec is ODOM or any(name in record.series for name in spec.series)]
    streams += scene_streams(record)
    entries = [Diagnostic(*entry) for entry in diagnostics]
    if entries:
        diag_stamps = [int(entry.stamp_ns) for entry in entries]
        _check_stamps(path, np.asarray(diag_stamps), "diagnostics")
        streams.append((DIAGNOSTICS_TOPIC, DIAGNOSTICS_MSGTYPE, diag_stamps,
                        [serialize_diagnostic(entry) for entry in entries]))
    return streams


def _write_bag(path: Path, streams: list[_Stream]) -> None:
    """Write ``streams`` into a new bag at ``path``, interleaved in (stamp, topic) order."""
    stamps = np.concatenate([np.asarray(s[2], dtype=np.int64) for s in streams])
    topic_index = np.concatenate([np.full(len(s[2]), i) for i, s in enumerate(streams)])
    order = np.lexsort((topic_index, stamps))
    with Rosbag2Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections = [writer.add_connection(topic, msgtype, typestore=TYPESTORE,
                                             offered_qos_profiles=offered_qos_of(topic))
                       for topic, msgtype, _, _ in streams]
        data_of = [data for stream in streams for data in stream[3]]
        writer.write_many(connections, topic_index[order], stamps[order],
                          [data_of[k] for k in order.tolist()])


def write_flight_bag(path: str | os.PathLike[str], record: FlightRecord, *,
                     diagnostics: Iterable[Diagnostic | tuple] | None = None,
                     overwrite: bool = False) -> Path:
    """Write ``record`` as one rosbag2 bag directory (MCAP storage, rosbag2 version 9).

    Topics (only those with a series in the record, ``/odom`` always), one message per row:
    ``/odom`` (``nav_msgs/Odometry``, frame ``world`` ENU, child ``base_link`` FLU: pose in
    world, twist in body; zero covariances), ``/cmd/wrench``, ``/cmd/attitude``,
    ``/controller/reference``, ``/controller/disturbance_estimate``,
    ``/plant/true_disturbance``, ``/controller/sliding_surface`` (see
    :data:`~adaptive_smc.bag.topics.FLIGHT_TOPICS`). A series missing from the record but
    sharing a message with one that is present is written as NaN. Every message has
    ``header.stamp`` = bag log time = the row's ``stamp_ns``. The header (name, case,
    formulation, seed, meta and the list of series) is one ``std_msgs/String`` JSON message on
    ``/adaptive_smc/flight_info`` at the first stamp. The 3-D scene (:func:`scene_streams`):
    ``/tf``, ``/scene/markers``, ``/scene/static``. ``metadata.yaml`` is rosbag2's: the
    distribution (``jazzy``) and each topic's offered QoS (:func:`~adaptive_smc.bag.topics.
    offered_qos_of`).

    The bag is built under ``<path>.partial/`` and renamed to ``path`` only when complete, so a
    bag at ``path`` is never half-written; an interrupted write leaves at most the
    ``.partial`` directory, which readers skip and the next write replaces.

    Args:
        path: bag directory to create (parents are created).
        record: the flight; stamps must be strictly increasing, in [0, 2³¹) s; ``meta`` must be
            JSON-able (NumPy scalars/arrays are stored as numbers/lists).
        diagnostics: optional ``(stamp_ns, level, name, message, {key: value})`` entries,
            each written as a one-status ``diagnostic_msgs/DiagnosticArray`` on
            ``/diagnostics`` (values as ``str``).
        overwrite: replace an existing ``path`` instead of refusing.

    Returns:
        The bag directory ``path``.

    Raises:
        BagError: ``path`` exists and ``overwrite`` is false, or the stamps are invalid.
        TypeError: ``meta`` holds a value JSON cannot store.
    """
    final = Path(path)
    if final.exists() and not overwrite:
        raise BagError(f"{final}: already exists; pass overwrite=True to replace it")
    streams = _streams(final, record, diagnostics or ())
    stage = final.with_name(final.name + PARTIAL_SUFFIX)
    shutil.rmtree(stage, ignore_errors=True)
    stage.mkdir(parents=True)
    try:
        _write_bag(stage / final.name, streams)
        previous = stage / (final.name + ".previous")
        if final.exists():
            final.rename(previous)
        try:
            (stage / final.name).rename(final)
        except OSError:
            if previous.exists():
                previous.rename(final)
            raise
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return final
