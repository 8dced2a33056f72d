"""Read a flight bag (this package's writer, or ``ros2 bag record``) into a FlightRecord.

Messages are decoded by ``rosbags``' own CDR deserialiser (``Typestore.deserialize_cdr``),
independently of the vectorised encoder of :mod:`adaptive_smc.cdr`; only the field *names*
come from the shared topic table. Topic names match exactly or by suffix, so namespaced
recordings (``/uav1/odom``) are read too.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from operator import attrgetter
from pathlib import Path

import numpy as np
from rosbags.interfaces import Connection
from rosbags.rosbag2 import Reader, ReaderError

from adaptive_smc.bag.diagnostics import Diagnostic, deserialize_diagnostics
from adaptive_smc.bag.errors import BagError
from adaptive_smc.bag.paths import resolve_bag
from adaptive_smc.bag.topics import (
    DIAGNOSTICS_MSGTYPE,
    DIAGNOSTICS_TOPIC,
    FLIGHT_TOPICS,
    INFO_MSGTYPE,
    INFO_TOPIC,
    ODOM,
    STAMP_FIELD,
    TYPESTORE,
    TopicSpec,
)
from adaptive_smc.flight_record import SERIES_SHAPES, FlightRecord


@contextmanager
def _open(path: str | os.PathLike[str]) -> Iterator[tuple[Path, Reader]]:
    bag = resolve_bag(path)
    try:
        reader = Reader(bag)
        reader.open()
    except Exception as exc:  # rosbags raises ReaderError, OSError, YAML errors, ...
        raise BagError(f"{bag}: cannot open as a rosbag2 bag: {exc}") from exc
    try:
        yield bag, reader
    except ReaderError as exc:
        raise BagError(f"{bag}: cannot read messages: {exc}") from exc
    finally:
        reader.close()


def _find_topic(bag: Path, reader: Reader, topic: str, msgtype: str) -> list[Connection]:
    """Connections of the bag topic that stands for ``topic`` (empty if there is none).

    A bag topic stands for ``topic`` if its name equals it or ends with ``/`` + its relative
    name. The exact name wins, else the name with the fewest segments; a tie is ambiguous.

    Raises:
        BagError: the matching topics have another type, or the match is ambiguous.
    """
    relative = topic.lstrip("/")
    by_name: dict[str, list[Connection]] = {}
    for conn in reader.connections:
        if conn.topic.lstrip("/") == relative or conn.topic.endswith("/" + relative):
            by_name.setdefault(conn.topic, []).append(conn)
    typed = {name: conns for name, conns in by_name.items()
             if all(conn.msgtype == msgtype for conn in conns)}
    if by_name and not typed:
        found = {name: conns[0].msgtype for name, conns in by_name.items()}
        raise BagError(f"{bag}: topic(s) {found} found for {topic!r}, expected type {msgtype}")
    ranked = sorted(typed, key=lambda name: (name.lstrip("/") != relative, name.count("/")))
    if len(ranked) > 1 and ranked[0].count("/") == ranked[1].count("/") \
            and ranked[0].lstrip("/") != relative:
        raise BagError(f"{bag}: ambiguous topics for {topic!r}: {ranked}")
    return typed[ranked[0]] if ranked else []


def _raw_messages(reader: Reader, connections: dict[str, list[Connection]]
                  ) -> dict[str, list[bytes]]:
    """Serialised messages per key of ``connections``, in log-time order."""
    key_of = {conn.id: key for key, conns in connections.items() for conn in conns}
    raws: dict[str, list[bytes]] = {key: [] for key in connections}
    wanted = [conn for conns in connections.values() for conn in conns]
    if wanted:
        for conn, _, raw in reader.messages(connections=wanted):
            raws[key_of[conn.id]].append(raw)
    return raws


def _decode(spec: TopicSpec, raws: Sequence[bytes]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Header stamps [ns] and the series of one topic's messages (one row per message)."""
    layout = spec.layout
    groups = [layout.leaves_under(STAMP_FIELD)] + [layout.leaves_under(s.field)
                                                    for s in spec.slots]
    paths = [leaf.path for leaves in groups for leaf in leaves]
    get = attrgetter(*paths)
    deserialize = TYPESTORE.deserialize_cdr
    msgtype = spec.msgtype
    table = np.array([get(deserialize(raw, msgtype)) for raw in raws],
                     dtype=np.float64).reshape(len(raws), len(paths))
    stamps = table[:, 0].astype(np.int64) * 10**9 + table[:, 1].astype(np.int64)
    series = {name: np.full((len(raws), *SERIES_SHAPES[name]), np.nan) for name in spec.series}
    column = len(groups[0])
    for slot in spec.slots:
        width = len(slot.columns)
        series[slot.series][:, slot.columns] = table[:, column:column + width]
        column += width
    return stamps, series


def _flight_info(bag: Path, raws: list[bytes]) -> dict:
    if not raws:
        return {}
    text = TYPESTORE.deserialize_cdr(raws[0], INFO_MSGTYPE).data
    try:
        info = json.loads(text)
    except json.JSONDecodeError as exc:
        raise BagError(f"{bag}: {INFO_TOPIC} is not valid JSON: {exc}") from exc
    if not isinstance(info, dict):
        raise BagError(f"{bag}: {INFO_TOPIC} holds {type(info).__name__}, expected an object")
    return info


def read_flight_bag(path: str | os.PathLike[str]) -> FlightRecord:
    """Read one flight bag into a :class:`FlightRecord`.

    Rows are the ``/odom`` messages sorted by ``header.stamp``; ``stamp_ns`` is that stamp
    [ns]. Every other topic's message is put in the row whose stamp equals its
    ``header.stamp`` (commands carry the stamp of the odometry sample they answer); rows
    without one are NaN, messages matching no row are dropped. A series carried by several
    topics is read from the first of them (in table order) that the bag has. Frames and units
    are those of the topic table (pose in world ENU, twist in body FLU, ...).

    The header comes from ``/adaptive_smc/flight_info``, whose series list also selects the
    series returned. Without it (a plain ``ros2 bag record``): name = the bag directory's name,
    case = formulation = ``""``, seed = -1, and every series of every topic present.

    Args:
        path: bag directory (MCAP or sqlite3), or a storage file inside one.

    Raises:
        BagError: not a bag, no odometry topic, a topic of the wrong type, or bad header JSON.
    """
    with _open(path) as (bag, reader):
        found = {spec.topic: _find_topic(bag, reader, spec.topic, spec.msgtype)
                 for spec in FLIGHT_TOPICS}
        if not found[ODOM.topic]:
            raise BagError(f"{bag}: missing topic {ODOM.topic!r} ({ODOM.msgtype}); the bag has "
                           f"{sorted({c.topic for c in reader.connections})}")
        found[INFO_TOPIC] = _find_topic(bag, reader, INFO_TOPIC, INFO_MSGTYPE)
        raws = _raw_messages(reader, {key: conns for key, conns in found.items() if conns})

    info = _flight_info(bag, raws.pop(INFO_TOPIC, []))
    odom_stamps, odom_series = _decode(ODOM, raws[ODOM.topic])
    order = np.argsort(odom_stamps, kind="stable")
    stamps = odom_stamps[order]
    series = {name: values[order] for name, values in odom_series.items()}
    for spec in FLIGHT_TOPICS[1:]:
        if spec.topic not in raws:
            continue
        topic_stamps, topic_series = _decode(spec, raws[spec.topic])
        row = np.minimum(np.searchsorted(stamps, topic_stamps), max(len(stamps) - 1, 0))
        hit = (stamps[row] == topic_stamps if len(stamps)
               else np.zeros(len(topic_stamps), dtype=bool))
        for name, values in topic_series.items():
            if name not in series:
                series[name] = np.full((len(stamps), *SERIES_SHAPES[name]), np.nan)
                series[name][row[hit]] = values[hit]

    if "series" in info:
        series = {name: series[name] for name in info["series"] if name in series}
    return FlightRecord(name=str(info.get("name", bag.name)), case=str(info.get("case", "")),
                        formulation=str(info.get("formulation", "")),
                        seed=int(info.get("seed", -1)), stamp_ns=stamps, series=series,
                        meta=dict(info.get("meta", {})))


def read_diagnostics(path: str | os.PathLike[str]) -> list[Diagnostic]:
    """All statuses on ``/diagnostics``, in log-time order, as
    ``(stamp_ns, level, name, message, {key: value})`` (values are strings).

    An array with several statuses gives several entries with the array's stamp; a bag without
    the topic gives ``[]``.

    Raises:
        BagError: not a bag, or the diagnostics topic has another type.
    """
    with _open(path) as (bag, reader):
        conns = _find_topic(bag, reader, DIAGNOSTICS_TOPIC, DIAGNOSTICS_MSGTYPE)
        raws = _raw_messages(reader, {DIAGNOSTICS_TOPIC: conns} if conns else {})
    return [entry for raw in raws.get(DIAGNOSTICS_TOPIC, []) for entry in
            deserialize_diagnostics(raw)]
