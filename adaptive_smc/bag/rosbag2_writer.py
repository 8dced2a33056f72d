"""``rosbags``' rosbag2 writer, with the metadata rosbag2 itself writes.

``rosbags`` (0.11) writes ``ros_distro: rosbags`` into ``metadata.yaml`` and into the MCAP
file's ``rosbag2`` metadata record, where rosbag2 writes the ROS distribution it ran on
(``rosbag2_storage/src/rosbag2_storage/yaml.hpp``, key ``ros_distro``). Our bags are ROS 2 Jazzy
bags (Jazzy message definitions, type hashes, rosbag2 version 9), so :class:`Rosbag2Writer`
writes ``ros_distro: jazzy`` in both places; everything else is rosbags' output unchanged.
Offered QoS profiles are the caller's, per connection (``add_connection``).

Speed: rosbags spends ≈ 5 µs of Python per message (a ``BytesIO`` and five integer writes per
record, a list search for the connection), 0.4 s for a flight bag's 73 000 messages — most of
the experiment's end-to-end time. :meth:`Rosbag2Writer.write_many` checks the connections once
and :meth:`Rosbag2McapWriter.write` packs each MCAP Message record's header with one
``struct`` call; the file is byte for byte what rosbags writes (``test/test_bag_io.py``).
"""

from __future__ import annotations

import struct
from collections import Counter
from collections.abc import Iterable, Mapping
from typing import ClassVar

from rosbags.interfaces import Connection
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionMode
from rosbags.rosbag2.errors import WriterError
from rosbags.rosbag2.metadata import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2.storage_mcap import McapWriter

ROS_DISTRO = "jazzy"
INFINITE = QosTime(sec=9223372036, nsec=854775807)
"""RMW's infinite duration as rosbag2 writes it in metadata.yaml."""
_ROSBAGS_DISTRO = "ros_distro: rosbags"
MESSAGE_HEADER = struct.Struct("<BQHIQQ")
"""MCAP Message record up to its data: opcode 0x05, record length, channel id, sequence,
log time, publish time (little endian; the MCAP specification, "Message")."""
MESSAGE_OPCODE = 0x05
CHUNK_SIZE = 2**20
"""rosbags closes a chunk once it holds more than this many bytes."""


def with_ros_distro(metadata_yaml: str) -> str:
    """``metadata_yaml`` (rosbags' text) with :data:`ROS_DISTRO` as the distribution."""
    return metadata_yaml.replace(_ROSBAGS_DISTRO, f"ros_distro: {ROS_DISTRO}")


class Rosbag2McapWriter(McapWriter):
    """rosbags' MCAP storage writer whose ``rosbag2`` metadata record names the distribution."""

    def close(self, version: int, metadata: str) -> None:
        super().close(version, with_ros_distro(metadata))

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        """rosbags' ``McapWriter.write``, the record header packed at once (same bytes)."""
        chunk = self.chunk
        self.message_start_time = min(timestamp, self.message_start_time)
        self.message_end_time = max(timestamp, self.message_end_time)
        self.channel_stats[connection.id] += 1
        chunk.message_start_time = min(timestamp, chunk.message_start_time)
        chunk.message_end_time = max(timestamp, chunk.message_end_time)
        bio = chunk.bio
        chunk.msgs[connection.id].append((timestamp, bio.tell()))
        bio.write(MESSAGE_HEADER.pack(MESSAGE_OPCODE, MESSAGE_HEADER.size - 9 + len(data),
                                      connection.id, 0, timestamp, timestamp))
        bio.write(data)
        if bio.tell() > CHUNK_SIZE:
            self.close_chunk()


class Rosbag2Writer(Writer):
    """``rosbags.rosbag2.Writer`` (MCAP) writing the distribution name (module docstring)."""

    STORAGE_PLUGINS: ClassVar[Mapping[StoragePlugin, type[McapWriter]]] = {
        StoragePlugin.MCAP: Rosbag2McapWriter}

    def write_many(self, messages: Iterable[tuple[Connection, int, bytes]]) -> None:
        """``write`` for each ``(connection, timestamp [ns], data)``, the connections checked
        once each (rosbags checks every message against the list of connections)."""
        if self.compression_mode == CompressionMode.MESSAGE:  # rosbags compresses per message
            for message in messages:
                self.write(*message)
            return
        if not self.storage:
            raise WriterError("Bag was not opened.")
        known = {id(c) for c in self.connections}
        counts: Counter[int] = Counter()
        write = self.storage.write
        for connection, timestamp, data in messages:
            if id(connection) not in known:
                raise WriterError(f"Tried to write to unknown connection {connection!r}.")
            write(connection, timestamp, data)
            counts[connection.id] += 1
            self.min_timestamp = min(timestamp, self.min_timestamp)
            self.max_timestamp = max(timestamp, self.max_timestamp)
        for cid, n in counts.items():
            self.counts[cid] += n

    def close(self) -> None:
        super().close()
        tmp = self.metapath.with_suffix(".yaml.tmp")
        tmp.write_text(with_ros_distro(self.metapath.read_text("utf8")), "utf8")
        tmp.replace(self.metapath)


def offered_qos(*, reliable: bool = True, transient_local: bool = False,
                depth: int = 10) -> Qos:
    """One publisher's QoS as rosbag2 stores it in ``offered_qos_profiles`` (keep-last
    ``depth``; deadline, lifespan and lease infinite; liveliness automatic)."""
    return Qos(history=QosHistory.KEEP_LAST, depth=depth,
               reliability=QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
               durability=(QosDurability.TRANSIENT_LOCAL if transient_local
                           else QosDurability.VOLATILE),
               deadline=INFINITE, lifespan=INFINITE, liveliness=QosLiveliness.AUTOMATIC,
               liveliness_lease_duration=INFINITE, avoid_ros_namespace_conventions=False)
