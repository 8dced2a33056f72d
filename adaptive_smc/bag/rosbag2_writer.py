"""``rosbags``' rosbag2 writer, with the metadata rosbag2 itself writes.

``rosbags`` (0.11) writes ``ros_distro: rosbags`` into ``metadata.yaml`` and into the MCAP
file's ``rosbag2`` metadata record, where rosbag2 writes the ROS distribution it ran on
(``rosbag2_storage/src/rosbag2_storage/yaml.hpp``, key ``ros_distro``). Our bags are ROS 2 Jazzy
bags (Jazzy message definitions, type hashes, rosbag2 version 9), so :class:`Rosbag2Writer`
writes ``ros_distro: jazzy`` in both places; everything else is rosbags' output unchanged.
Offered QoS profiles are the caller's, per connection (``add_connection``).

Metadata text: rosbags renders it with ruamel.yaml, ≈ 70 ms of Python a flight bag. For an
uncompressed bag :class:`Rosbag2Writer` renders the same trees with
:mod:`~adaptive_smc.bag.metadata_yaml` (the same characters; ruamel stays the fallback for a
tree that module does not handle) in ``add_connection`` and ``close``.

Speed: rosbags spends ≈ 5 µs of Python per message (a ``BytesIO`` and five integer writes per
record, a list search for the connection), 0.4 s for a flight bag's 73 000 messages — most of
the experiment's end-to-end time. :meth:`Rosbag2Writer.write_many` takes a whole time-ordered
bag at once: the connections are checked once, and :meth:`Rosbag2McapWriter.write_batch`
builds each chunk's Message records with NumPy (all headers in one array, joined with the
data), closing chunks exactly where rosbags would. The file is byte for byte what rosbags'
per-message path writes (``test/test_bag_io.py``).
"""

from __future__ import annotations

import struct
from collections import defaultdict
from collections.abc import Mapping, Sequence
from io import BytesIO, StringIO
from typing import ClassVar

import numpy as np
from rosbags.interfaces import (
    Connection,
    ConnectionExtRosbag2,
    MessageDefinition,
    MessageDefinitionFormat,
)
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
    dump_qos_v8,
    dump_qos_v9,
)
from rosbags.rosbag2.storage_mcap import (
    McapWriter,
    PendingChunk,
    write_record,
    write_string,
    write_uint32,
    write_uint64,
)
from rosbags.typesys.store import Typestore
from ruamel.yaml import YAML

from . import metadata_yaml

ROS_DISTRO = "jazzy"
INFINITE = QosTime(sec=9223372036, nsec=854775807)
"""RMW's infinite duration as rosbag2 writes it in metadata.yaml."""
_ROSBAGS_DISTRO = "ros_distro: rosbags"
MESSAGE_HEADER = np.dtype([("opcode", "u1"), ("length", "<u8"), ("channel", "<u2"),
                           ("sequence", "<u4"), ("log_time", "<u8"), ("publish_time", "<u8")])
"""MCAP Message record up to its data (packed, 31 bytes; the MCAP specification, "Message")."""
MESSAGE_OPCODE = 0x05
RECORD_PREFIX = 9
"""Opcode and length: the bytes of a record not counted in its length."""
MESSAGE_INDEX_HEADER = struct.Struct("<BQHI")
"""MCAP Message Index record up to its entries: opcode 0x07, length, channel id, entries'
byte length (each entry: log time and offset in the chunk, two uint64)."""
CHUNK_SIZE = 2**20
"""rosbags closes a chunk once it holds more than this many bytes."""


def with_ros_distro(metadata_yaml: str) -> str:
    """``metadata_yaml`` (rosbags' text) with :data:`ROS_DISTRO` as the distribution."""
    return metadata_yaml.replace(_ROSBAGS_DISTRO, f"ros_distro: {ROS_DISTRO}")


class Rosbag2McapWriter(McapWriter):
    """rosbags' MCAP storage writer whose ``rosbag2`` metadata record names the distribution."""

    def close(self, version: int, metadata: str) -> None:
        super().close(version, with_ros_distro(metadata))

    def write_batch(self, channels: np.ndarray, timestamps: np.ndarray,
                    data: list[bytes]) -> None:
        """rosbags' ``McapWriter.write`` for each message in turn, vectorised (same bytes):
        channel ids (n,), log times [ns] (n,) and serialised messages, in writing order."""
        n = len(data)
        record = np.fromiter(map(len, data), dtype=np.int64, count=n) + MESSAGE_HEADER.itemsize
        start = 0
        while start < n:
            base = self.chunk.bio.tell()
            ends = base + np.cumsum(record[start:])
            over = np.flatnonzero(ends > CHUNK_SIZE)  # rosbags closes after such a record
            stop = start + int(over[0]) + 1 if over.size else n
            self._append(channels[start:stop], timestamps[start:stop], data[start:stop],
                         ends[:stop - start] - record[start:stop], record[start:stop])
            if over.size:
                self.close_chunk()
            start = stop

    def close_chunk(self) -> None:
        """rosbags' ``McapWriter.close_chunk`` (Chunk record, a Message Index per channel, the
        Chunk Index kept for the summary), the index entries written as one array each."""
        chunk = self.chunk
        rec = BytesIO()
        write_uint64(rec, chunk.message_start_time)
        write_uint64(rec, chunk.message_end_time)
        write_uint64(rec, chunk.bio.tell())
        write_uint32(rec, 0)
        compressed = self.compressor(chunk.bio.getvalue())
        write_string(rec, self.compression)
        write_uint64(rec, len(compressed))
        rec.write(compressed)
        chunk_start = self.bio.tell()
        write_record(self.bio, 0x06, rec)
        chunk_end = self.bio.tell()
        offsets: list[tuple[int, int]] = []
        for cid, msgs in chunk.msgs.items():
            offsets.append((cid, self.bio.tell()))
            entries = np.array(msgs, dtype="<u8").tobytes()
            self.bio.write(MESSAGE_INDEX_HEADER.pack(0x07, 6 + len(entries), cid, len(entries)))
            self.bio.write(entries)
        rec = BytesIO()
        write_uint64(rec, chunk.message_start_time)
        write_uint64(rec, chunk.message_end_time)
        write_uint64(rec, chunk_start)
        write_uint64(rec, chunk_end - chunk_start)
        write_uint32(rec, len(offsets) * 10)
        for cid, offset in offsets:
            rec.write(struct.pack("<HQ", cid, offset))
        write_uint64(rec, self.bio.tell() - chunk_end)
        write_string(rec, self.compression)
        write_uint64(rec, len(compressed))
        write_uint64(rec, chunk.bio.tell())
        self.chunks.append(rec)
        self.chunk = PendingChunk(2**63 - 1, 0, BytesIO(), defaultdict(list))

    def _append(self, channels: np.ndarray, timestamps: np.ndarray, data: list[bytes],
                offsets: np.ndarray, record_bytes: np.ndarray) -> None:
        """Message records (``record_bytes`` each, starting at ``offsets`` in the chunk) into
        the open chunk, with its index entries and statistics."""
        chunk = self.chunk
        headers = np.zeros(len(data), MESSAGE_HEADER)
        headers["opcode"] = MESSAGE_OPCODE
        headers["length"] = record_bytes - RECORD_PREFIX
        headers["channel"] = channels
        headers["log_time"] = headers["publish_time"] = timestamps
        chunk.bio.write(_interleave(headers, data))
        first, last = int(timestamps.min()), int(timestamps.max())
        self.message_start_time = min(first, self.message_start_time)
        self.message_end_time = max(last, self.message_end_time)
        chunk.message_start_time = min(first, chunk.message_start_time)
        chunk.message_end_time = max(last, chunk.message_end_time)
        _, first_index = np.unique(channels, return_index=True)
        for cid in channels[np.sort(first_index)].tolist():  # index order: first appearance
            mine = channels == cid
            chunk.msgs[cid].extend(zip(timestamps[mine].tolist(), offsets[mine].tolist()))
            self.channel_stats[cid] += int(mine.sum())


def _interleave(headers: np.ndarray, data: list[bytes]) -> bytes:
    """``headers[0] data[0] headers[1] data[1] …`` as one byte string."""
    size, packed = MESSAGE_HEADER.itemsize, headers.tobytes()
    parts: list[bytes] = [b""] * (2 * len(data))
    parts[0::2] = [packed[k:k + size] for k in range(0, len(packed), size)]
    parts[1::2] = data
    return b"".join(parts)


class Rosbag2Writer(Writer):
    """``rosbags.rosbag2.Writer`` (MCAP) writing the distribution name (module docstring)."""

    STORAGE_PLUGINS: ClassVar[Mapping[StoragePlugin, type[McapWriter]]] = {
        StoragePlugin.MCAP: Rosbag2McapWriter}

    def write_many(self, connections: list[Connection], which: np.ndarray,
                   timestamps: np.ndarray, data: list[bytes]) -> None:
        """``write(connections[which[k]], timestamps[k], data[k])`` for every k in turn — a
        whole bag at once (module docstring); timestamps in ns."""
        if not self.storage:
            raise WriterError("Bag was not opened.")
        if self.compression_mode == CompressionMode.MESSAGE:  # rosbags compresses per message
            for k, timestamp in enumerate(timestamps.tolist()):
                self.write(connections[which[k]], timestamp, data[k])
            return
        for connection in connections:
            if connection not in self.connections:
                raise WriterError(f"Tried to write to unknown connection {connection!r}.")
        if not data:
            return
        ids = np.array([c.id for c in connections], dtype=np.int64)
        self.storage.write_batch(ids[which], np.asarray(timestamps, dtype=np.int64), data)
        for index, count in enumerate(np.bincount(which, minlength=len(connections)).tolist()):
            self.counts[connections[index].id] += count
        self.min_timestamp = min(int(timestamps.min()), self.min_timestamp)
        self.max_timestamp = max(int(timestamps.max()), self.max_timestamp)

    def add_connection(self, topic: str, msgtype: str, *, typestore: Typestore | None = None,
                       msgdef: str | None = None, rihs01: str | None = None,
                       serialization_format: str = "cdr",
                       offered_qos_profiles: Sequence[Qos] = ()) -> Connection:
        """rosbags' ``add_connection`` (same checks, same Connection, same channel record),
        the QoS list rendered by :func:`_yaml_text`."""
        if self.compression_mode != CompressionMode.NONE or self.version < 9:
            return super().add_connection(
                topic, msgtype, typestore=typestore, msgdef=msgdef, rihs01=rihs01,
                serialization_format=serialization_format,
                offered_qos_profiles=offered_qos_profiles)
        if not self.storage:
            raise WriterError("Bag was not opened.")
        if msgdef is None or rihs01 is None:
            if typestore is None:
                raise WriterError("Cannot determine message definition. "
                                  "Use either the typestore or msgdef+rihs01 arguments.")
            msgdef, _ = typestore.generate_msgdef(msgtype, ros_version=2)
            rihs01 = typestore.hash_rihs01(msgtype)
        idl = msgdef.startswith("=" * 80 + "\nIDL: ")
        connection = Connection(
            id=len(self.connections) + 1, topic=topic, msgtype=msgtype,
            msgdef=MessageDefinition(MessageDefinitionFormat.IDL if idl
                                     else MessageDefinitionFormat.MSG, msgdef),
            digest=rihs01, msgcount=0,
            ext=ConnectionExtRosbag2(serialization_format=serialization_format,
                                     offered_qos_profiles=list(offered_qos_profiles)),
            owner=self)
        if any(c.topic == topic and c.msgtype == msgtype and c.ext == connection.ext
               for c in self.connections):
            raise WriterError(f"Connection can only be added once: {connection!r}.")
        if msgtype not in self.added_types:
            self.storage.add_msgtype(connection)
            self.added_types.add(msgtype)
        self.storage.add_connection(
            connection, _yaml_text(dump_qos_v9(list(offered_qos_profiles))).strip())
        self.connections.append(connection)
        self.counts[connection.id] = 0
        return connection

    def close(self) -> None:
        """Close the storage with the rosbag2 metadata record and write ``metadata.yaml``
        (what rosbags' ``close`` writes, with :data:`ROS_DISTRO`)."""
        if self.compression_mode != CompressionMode.NONE:
            super().close()
            tmp = self.metapath.with_suffix(".yaml.tmp")
            tmp.write_text(with_ros_distro(self.metapath.read_text("utf8")), "utf8")
            tmp.replace(self.metapath)
            return
        if not self.storage:
            raise WriterError("Bag was not opened.")
        name = self.storage.path.name
        start = self.min_timestamp
        duration = max(0, self.max_timestamp - start)
        count = sum(self.counts.values())
        dump_qos = dump_qos_v9 if self.version >= 9 else dump_qos_v8
        information = {
            "version": self.version,
            "storage_identifier": self.storage_plugin.name.lower(),
            "relative_file_paths": [name],
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {"topic_metadata": {
                    "name": c.topic, "type": c.msgtype,
                    "serialization_format": c.ext.serialization_format,
                    "offered_qos_profiles": dump_qos(c.ext.offered_qos_profiles),
                    "type_description_hash": c.digest},
                 "message_count": self.counts[c.id]}
                for c in self.connections if isinstance(c.ext, ConnectionExtRosbag2)],
            "compression_format": "",
            "compression_mode": "",
            "files": [{"path": name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": count}],
            "custom_data": self.custom_data or None,
            "ros_distro": ROS_DISTRO,
        }
        self.storage.close(self.version, _yaml_text(information).strip())
        self.storage = None
        tmp = self.metapath.with_suffix(".yaml.tmp")
        tmp.write_text(_yaml_text({"rosbag2_bagfile_information": information}), "utf8")
        tmp.replace(self.metapath)


def _yaml_text(tree: object) -> str:
    """``tree`` as rosbags writes it (ruamel, safe, block style): :func:`metadata_yaml.dump`,
    or ruamel itself for a tree that function does not render."""
    try:
        return metadata_yaml.dump(tree)
    except metadata_yaml.UnsupportedTreeError:
        yaml = YAML(typ="safe")
        yaml.default_flow_style = False
        stream = StringIO()
        yaml.dump(tree, stream)
        return stream.getvalue()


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
