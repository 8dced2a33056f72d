"""Crash-safe MCAP bags: a writer that puts data on disk on demand, and recovery of a cut bag.

``rosbags``' MCAP writer keeps the open chunk in memory (up to 1 MiB) behind a buffered file
and writes the summary, the footer and ``metadata.yaml`` only at close. :class:`FlushingWriter`
adds :meth:`~FlushingWriter.flush`: it closes the open chunk (a complete Chunk record plus its
MessageIndex records) and flushes the file to the operating system. A process killed after a
flush (SIGKILL, OOM killer) therefore leaves, in the bag directory, a ``.mcap`` file holding
the header, the schema and channel records, every chunk flushed so far and possibly a torn
tail — but no summary, no footer and no ``metadata.yaml``, so readers refuse it.

:func:`recover_bag` (``adaptive-smc bag-recover BAG``) makes such a bag readable: it keeps
the complete records, drops the torn tail and rewrites a valid MCAP with summary, footer and
``metadata.yaml``, keeping the original file as ``<file>.mcap.orig``. Flushing hands data to
the kernel's page cache, which survives the death of the process; it is not an ``fsync``, so
a power cut may lose more.

The MCAP record layout used here is the one in https://mcap.dev/spec.
"""

from __future__ import annotations

import argparse
import os
import shutil
import struct
import sys
from collections.abc import Iterator, Mapping
from io import BytesIO
from pathlib import Path
from typing import BinaryIO, ClassVar, NamedTuple, cast

from rosbags.interfaces import Connection
from rosbags.rosbag2 import Reader, ReaderError, StoragePlugin, Writer, WriterError
from rosbags.rosbag2.storage_mcap import McapWriter, decompress, get_qos
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

from adaptive_smc.bag.errors import BagError
from adaptive_smc.bag.paths import METADATA, PARTIAL_SUFFIX
from adaptive_smc.bag.rosbag2_writer import Rosbag2McapWriter, Rosbag2Writer

MAGIC = b"\x89MCAP0\r\n"
ORIG_SUFFIX = ".orig"

_OP_HEADER = 0x01
_OP_FOOTER = 0x02
_OP_SCHEMA = 0x03
_OP_CHANNEL = 0x04
_OP_MESSAGE = 0x05
_OP_CHUNK = 0x06
_OP_DATA_END = 0x0F
_RECORD_HEAD = struct.Struct("<BQ")  # opcode, body length
_FOOTER_SIZE = _RECORD_HEAD.size + 20 + len(MAGIC)  # summary start, summary offset start, crc


class _FlushingMcapWriter(Rosbag2McapWriter):
    """rosbags' MCAP storage writer plus :meth:`flush` (rosbags 0.11.x internals)."""

    def flush(self) -> None:
        """Write the open chunk as a complete record and hand the file buffer to the OS."""
        if self.chunk.msgs:
            self.close_chunk()
        elif self.chunk.bio.tell():
            # Only schema/channel records so far: write them unchunked, as MCAP allows.
            self.bio.write(self.chunk.bio.getvalue())
            self.chunk.bio.seek(0)
            self.chunk.bio.truncate()
        self.bio.flush()


class FlushingWriter(Rosbag2Writer):
    """:class:`~adaptive_smc.bag.rosbag2_writer.Rosbag2Writer` (MCAP, rosbag2 version 9) with
    :meth:`flush`.

    Use like ``Writer``: ``open()``, ``add_connection()``, ``write()``, ``close()``. After
    :meth:`flush`, everything written so far survives a kill of the process and
    :func:`recover_bag` restores it.
    """

    STORAGE_PLUGINS: ClassVar[Mapping[StoragePlugin, type[McapWriter]]] = {
        StoragePlugin.MCAP: _FlushingMcapWriter}

    def __init__(self, path: str | os.PathLike[str]) -> None:
        super().__init__(Path(path), version=9, storage_plugin=StoragePlugin.MCAP)

    def flush(self) -> None:
        """Put every message written so far into the ``.mcap`` file (see the module doc).

        Raises:
            WriterError: the bag is not open.
        """
        if self.storage is None:
            raise WriterError("Bag was not opened.")
        cast(_FlushingMcapWriter, self.storage).flush()


class _Schema(NamedTuple):
    name: str
    encoding: str
    text: str


class _Channel(NamedTuple):
    schema_id: int
    topic: str
    message_encoding: str
    metadata: bytes


def _string(body: bytes, pos: int) -> tuple[str, int]:
    (size,) = struct.unpack_from("<I", body, pos)
    return body[pos + 4:pos + 4 + size].decode(), pos + 4 + size


def _parse_schema(body: bytes) -> tuple[int, _Schema]:
    (schema_id,) = struct.unpack_from("<H", body, 0)
    name, pos = _string(body, 2)
    encoding, pos = _string(body, pos)
    text, _ = _string(body, pos)
    return schema_id, _Schema(name, encoding, text)


def _parse_channel(body: bytes) -> tuple[int, _Channel]:
    channel_id, schema_id = struct.unpack_from("<HH", body, 0)
    topic, pos = _string(body, 4)
    encoding, pos = _string(body, pos)
    (size,) = struct.unpack_from("<I", body, pos)
    return channel_id, _Channel(schema_id, topic, encoding, body[pos + 4:pos + 4 + size])


def _chunk_records(body: bytes) -> bytes:
    """The (decompressed, CRC-checked) records inside a Chunk record body."""
    _, _, size, crc = struct.unpack_from("<QQQI", body, 0)
    compression, pos = _string(body, 28)
    (compressed_size,) = struct.unpack_from("<Q", body, pos)
    pos += 8
    return decompress(body[pos:pos + compressed_size], compression, size, crc)


def _records(stream: BinaryIO, end: int) -> Iterator[tuple[int, bytes]]:
    """Complete records ``(opcode, body)`` from the stream position up to ``end``.

    Stops before the first record that does not fit completely (the torn tail).
    """
    pos = stream.tell()
    while pos + _RECORD_HEAD.size <= end:
        op, size = _RECORD_HEAD.unpack(stream.read(_RECORD_HEAD.size))
        if pos + _RECORD_HEAD.size + size > end:
            return
        yield op, stream.read(size)
        pos += _RECORD_HEAD.size + size


def _type_hash(schema: _Schema) -> str:
    """RIHS01 hash of the schema's type, from its own (MCAP-stored) definition."""
    if schema.encoding == "ros2msg":
        types = get_types_from_msg(schema.text, schema.name)
    elif schema.encoding == "ros2idl":
        types = get_types_from_idl(schema.text)
    else:
        raise BagError(f"schema {schema.name!r}: encoding {schema.encoding!r} is not a ROS 2 "
                       "message definition (ros2msg or ros2idl)")
    store = get_typestore(Stores.EMPTY)
    store.register(types)
    return store.hash_rihs01(schema.name)


class _Copier:
    """Copy the complete records of a cut MCAP file into a ``Writer``."""

    def __init__(self, source: Path, writer: Writer) -> None:
        self._source = source
        self._writer = writer
        self._schemas: dict[int, _Schema] = {}
        self._connections: dict[int, Connection] = {}

    def run(self) -> None:
        """Copy schemas, channels and messages of every complete record."""
        size = self._source.stat().st_size
        with self._source.open("rb") as stream:
            if stream.read(len(MAGIC)) != MAGIC:
                raise BagError(f"{self._source}: not an MCAP file (bad magic)")
            records = _records(stream, size)
            header = next(records, None)
            if header is None or header[0] != _OP_HEADER:
                raise BagError(f"{self._source}: MCAP header record missing or cut")
            profile, _ = _string(header[1], 0)
            if profile != "ros2":
                raise BagError(f"{self._source}: MCAP profile {profile!r}; expected 'ros2'")
            for op, body in records:
                if op in (_OP_DATA_END, _OP_FOOTER):
                    break
                if op == _OP_CHUNK:
                    try:
                        inner = _chunk_records(body)
                    except ReaderError as exc:
                        raise BagError(f"{self._source}: corrupt chunk: {exc}") from None
                    for inner_op, inner_body in _records(BytesIO(inner), len(inner)):
                        self._record(inner_op, inner_body)
                else:
                    self._record(op, body)

    def _record(self, op: int, body: bytes) -> None:
        if op == _OP_SCHEMA:
            schema_id, schema = _parse_schema(body)
            self._schemas[schema_id] = schema
        elif op == _OP_CHANNEL:
            channel_id, channel = _parse_channel(body)
            if channel_id not in self._connections:
                self._connections[channel_id] = self._connect(channel)
        elif op == _OP_MESSAGE:
            channel_id, _, log_time, _ = struct.unpack_from("<HIQQ", body, 0)
            if channel_id not in self._connections:
                raise BagError(f"{self._source}: message on channel {channel_id} before that "
                               "channel's record")
            self._writer.write(self._connections[channel_id], log_time, body[22:])

    def _connect(self, channel: _Channel) -> Connection:
        schema = self._schemas.get(channel.schema_id)
        if schema is None:
            raise BagError(f"{self._source}: channel {channel.topic!r} refers to schema "
                           f"{channel.schema_id}, which is not recorded before it")
        return self._writer.add_connection(
            channel.topic, schema.name, msgdef=schema.text, rihs01=_type_hash(schema),
            serialization_format=channel.message_encoding,
            offered_qos_profiles=get_qos(channel.metadata))


def _storage_file(bag: Path) -> Path:
    """The one ``.mcap`` of ``bag`` (or its ``.orig`` when a recovery stopped half-way)."""
    files = sorted(bag.glob("*.mcap")) or sorted(bag.glob("*.mcap" + ORIG_SUFFIX))
    if len(files) != 1:
        found = ", ".join(f.name for f in files) or "none"
        raise BagError(f"{bag}: expected exactly one .mcap file (found: {found}); recovery "
                       "handles single-file MCAP bags")
    return files[0]


def _bag_dir(path: str | os.PathLike[str]) -> Path:
    path = Path(path)
    if path.is_file() and path.suffix == ".mcap":
        return path.parent
    if not path.is_dir():
        raise BagError(f"{path}: no such bag directory; expected a rosbag2 bag directory "
                       "(or its .mcap file)")
    return path


def bag_is_complete(path: str | os.PathLike[str]) -> bool:
    """Whether the MCAP bag at ``path`` (directory or ``.mcap``) was closed properly.

    True when ``metadata.yaml`` exists and the ``.mcap`` file ends with an MCAP footer.

    Raises:
        BagError: ``path`` is not a directory holding exactly one ``.mcap`` file.
    """
    bag = _bag_dir(path)
    source = _storage_file(bag)
    if source.suffix != ".mcap" or not (bag / METADATA).is_file():
        return False
    size = source.stat().st_size
    if size < len(MAGIC) + _FOOTER_SIZE:
        return False
    with source.open("rb") as stream:
        stream.seek(size - _FOOTER_SIZE)
        tail = stream.read(_FOOTER_SIZE)
    return tail[0] == _OP_FOOTER and tail.endswith(MAGIC)


def recover_bag(path: str | os.PathLike[str]) -> Path:
    """Make a bag whose recorder was killed readable again, in place.

    Keeps every complete schema, channel and chunk (or unchunked message) record of the
    ``.mcap`` file, drops the torn tail, and rewrites the file as a valid MCAP with summary and
    footer, plus ``metadata.yaml`` with the recovered message counts. The original file is
    kept next to it as ``<file>.mcap.orig``. A bag that is already complete is left alone.

    Args:
        path: the bag directory (or its ``.mcap`` file).

    Returns:
        The bag directory.

    Raises:
        BagError: not a single-file MCAP bag, not an MCAP file, or corrupt before the tail.
    """
    bag = _bag_dir(path)
    if bag_is_complete(bag):
        return bag
    source = _storage_file(bag)
    name = source.name.removesuffix(ORIG_SUFFIX)
    original = bag / (name + ORIG_SUFFIX)
    if source != original and original.exists():
        raise BagError(f"{original}: exists already (an earlier recovery?); move it away first")
    real = bag.resolve()
    stage = real.with_name(real.name + ".recover" + PARTIAL_SUFFIX)
    shutil.rmtree(stage, ignore_errors=True)
    stage.mkdir()
    staged = stage / Path(name).stem  # rosbags names the file after its directory
    try:
        with Writer(staged, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            _Copier(source, writer).run()
        if source != original:
            source.rename(original)
        (staged / name).replace(bag / name)
        (staged / METADATA).replace(bag / METADATA)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return bag


def cmd_bag_recover(args: argparse.Namespace) -> int:
    """``adaptive-smc bag-recover BAG...``: :func:`recover_bag` on each bag, with a report.

    Returns:
        0 when every bag is readable afterwards, else 2 (each failure is reported).
    """
    prog = "adaptive-smc bag-recover"
    status = 0
    for path in args.bags:
        try:
            if bag_is_complete(path):
                print(f"{path}: complete already; nothing to do")
                continue
            bag = recover_bag(path)
            with Reader(bag) as reader:
                count, topics, duration = (reader.message_count, len(reader.topics),
                                           reader.duration)
        except (BagError, OSError, ReaderError, WriterError) as exc:
            print(f"{prog}: error: {exc}", file=sys.stderr)
            status = 2
            continue
        span = f" over {duration / 1e9:.1f} s" if count else ""
        print(f"{bag}: recovered {count} messages on {topics} topics{span}; "
              f"original kept as {_storage_file(bag).name}{ORIG_SUFFIX}")
    return status


def add_bag_recover_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``bag-recover`` sub-command to an ``adaptive-smc`` sub-parser set."""
    parser = subparsers.add_parser(
        "bag-recover", help="make a bag readable after its recorder was killed",
        description="Rewrite a rosbag2 MCAP bag whose recorder died without closing it "
                    "(SIGKILL, out-of-memory kill, crash): keep every complete chunk, drop the "
                    "torn tail, write summary, footer and metadata.yaml. The original file is "
                    "kept as <file>.mcap.orig. Complete bags are left alone. Run it only once the "
                    "recorder has stopped.")
    parser.add_argument("bags", nargs="+", metavar="BAG",
                        help="bag directories (or their .mcap files)")
    parser.set_defaults(func=cmd_bag_recover)
    return parser
