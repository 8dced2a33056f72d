"""CDR encoding of fixed-size ROS 2 messages: vectorised for bags, one at a time for nodes.

ROS 2 serialises messages as OMG CDR: a 4-byte encapsulation header (``00 01 00 00`` =
little-endian CDR), then the fields in declaration order, each primitive aligned to its own
size (at most 8) *relative to the end of the encapsulation header*. A string is a ``uint32``
length that counts the terminating NUL, the bytes, then the NUL.

When every string field of a message type holds a constant (the frame ids of this package's
topics) and every sequence a constant number of elements (the transforms of a ``/tf`` message,
the markers of a marker array; a sequence is a ``uint32`` count, then its elements), every
message of that type has the same size and the same field offsets. A
:class:`FixedLayout` computes those offsets once from the type's field definitions — a
``rosbags`` typestore's (the bag writer) or any mapping of the same form
(:class:`adaptive_smc.nodes.serialized.RclpyFieldDefinitions`, read from rclpy's message
classes, so that a node need not load a typestore) — and then encodes ``n`` messages at once
into one ``(n, size)`` byte array through a NumPy structured dtype, instead of serialising
message objects one by one.

The same layout serialises one message at a time for a node's latency path
(:meth:`FixedLayout.packer`): the layout's bytes with the numbers packed in by :mod:`struct`,
published as serialised data (rclpy's ``Publisher.publish(bytes)``), ≈ 2 µs where rclpy's
conversion of a message object costs ≈ 10 µs (docs/design.md, "Serialised publishing").

This module is the *encoder* only; bags are decoded with ``rosbags``' own deserialiser, and the
tests check byte equality against ``rosbags``' ``serialize_cdr``.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike
from rosbags.interfaces import Nodetype

#: CDR encapsulation header: representation CDR_LE, options 0.
ENCAPSULATION_HEADER = b"\x00\x01\x00\x00"

#: ROS 2 primitive type name -> little-endian NumPy dtype.
PRIMITIVE_DTYPES: dict[str, np.dtype] = {
    name: np.dtype(code)
    for name, code in {
        "bool": "?", "byte": "u1", "char": "u1", "int8": "i1", "uint8": "u1",
        "int16": "<i2", "uint16": "<u2", "int32": "<i4", "uint32": "<u4",
        "int64": "<i8", "uint64": "<u8", "float32": "<f4", "float64": "<f8",
    }.items()
}

#: (NumPy kind, size) of a primitive -> its :mod:`struct` code (standard sizes, with ``<``).
STRUCT_CODES: dict[tuple[str, int], str] = {
    ("b", 1): "?", ("i", 1): "b", ("u", 1): "B", ("i", 2): "h", ("u", 2): "H", ("i", 4): "i",
    ("u", 4): "I", ("i", 8): "q", ("u", 8): "Q", ("f", 4): "f", ("f", 8): "d",
}


class FieldDefinitions(Protocol):
    """Where a layout reads message definitions: ``fielddefs[type name][1]`` is the list of
    ``(field name, (Nodetype, detail))`` of that type, as in a ``rosbags`` typestore
    (``"geometry_msgs/msg/Wrench"``; ``detail`` ``("float64", 0)`` for a primitive, a type
    name for a message, ``((Nodetype.BASE, ("float64", 0)), 36)`` for a fixed array)."""

    fielddefs: Mapping[str, tuple[Any, list[tuple[str, tuple[Any, Any]]]]]


@dataclass(frozen=True)
class Leaf:
    """One numeric field of a fixed-size message.

    Attributes:
        path: dotted field path from the message root, e.g. ``"pose.pose.position.x"``.
        dtype: little-endian NumPy dtype of one element.
        count: number of elements (1 for a scalar, N for a fixed array ``float64[N]``).
        offset: byte offset of the first element in the serialised message, counted from the
            start of the encapsulation header.
    """

    path: str
    dtype: np.dtype
    count: int
    offset: int


def _align(pos: int, alignment: int) -> int:
    return -(-pos // alignment) * alignment


class FixedLayout:
    """CDR byte layout of one message type whose string fields all hold fixed values.

    Args:
        typestore: the definitions of ``msgtype`` and the types it contains: a ``rosbags``
            typestore (e.g. ``Stores.ROS2_JAZZY``; :meth:`message` needs one) or any
            :class:`FieldDefinitions`.
        msgtype: ROS 2 type name, e.g. ``"nav_msgs/msg/Odometry"``.
        strings: value of every string field, by dotted path (e.g.
            ``{"header.frame_id": "world"}``); an element of a sequence is addressed by its
            index (``"transforms.0.child_frame_id"``).
        sequences: number of elements of every sequence field, by dotted path (e.g.
            ``{"transforms": 2}``; 0 for an empty one).
        default_string: value of the string fields not in ``strings`` (None: each must be
            given).

    Raises:
        ValueError: the type has a variable-size field (a sequence without an entry in
            ``sequences``, a string without one in ``strings`` and no default), an
            unsupported field kind, or ``strings`` / ``sequences`` names a field that is not
            a string / sequence of the type.
    """

    def __init__(self, typestore: FieldDefinitions, msgtype: str, strings: Mapping[str, str],
                 sequences: Mapping[str, int] | None = None,
                 default_string: str | None = None) -> None:
        self.msgtype = msgtype
        self._typestore = typestore
        self.leaves: tuple[Leaf, ...] = ()
        sequences = dict(sequences or {})
        constants: list[tuple[int, bytes]] = []
        used_strings: dict[str, str] = {}
        unused = set(strings) | set(sequences)
        pos = 0  # CDR position, relative to the end of the encapsulation header

        def constant(data: bytes) -> None:
            nonlocal pos
            pos = _align(pos, 4)
            constants.append((pos, data))
            pos += len(data)

        def walk(typename: str, prefix: str) -> None:
            nonlocal pos
            fields = typestore.fielddefs[typename][1]
            if not fields:
                raise ValueError(f"{msgtype}: empty message {typename} is not supported")
            for name, (kind, detail) in fields:
                path = prefix + name
                if kind == Nodetype.NAME:
                    walk(detail, path + ".")
                    continue
                if kind == Nodetype.BASE and detail[0] == "string":
                    value = strings.get(path, default_string)
                    if value is None:
                        raise ValueError(f"{msgtype}: string field {path!r} needs a fixed "
                                         "value for a fixed-size layout")
                    unused.discard(path)
                    used_strings[path] = value
                    data = value.encode() + b"\x00"
                    constant(len(data).to_bytes(4, "little") + data)
                    continue
                if kind == Nodetype.SEQUENCE:
                    if path not in sequences:
                        raise ValueError(f"{msgtype}: sequence {path!r} needs a fixed length "
                                         "for a fixed-size layout")
                    unused.discard(path)
                    count = sequences[path]
                    constant(count.to_bytes(4, "little"))
                    (element_kind, element), _ = detail
                    if count and element_kind != Nodetype.NAME:
                        raise ValueError(f"{msgtype}: sequence {path!r} of {element!r}: only "
                                         "sequences of messages (or empty ones) are supported")
                    for index in range(count):
                        walk(element, f"{path}.{index}.")
                    continue
                if kind == Nodetype.BASE:
                    element, count = detail[0], 1
                elif kind == Nodetype.ARRAY and detail[0][0] == Nodetype.BASE:
                    element, count = detail[0][1][0], detail[1]
                else:
                    raise ValueError(f"{msgtype}: field {path!r} ({kind.name}) has no fixed "
                                     "size; only primitives, fixed arrays of primitives and "
                                     "fixed strings are supported")
                if element not in PRIMITIVE_DTYPES:
                    raise ValueError(f"{msgtype}: field {path!r} of type {element!r} is not "
                                     "supported")
                dtype = PRIMITIVE_DTYPES[element]
                pos = _align(pos, dtype.itemsize)  # primitives are at most 8 bytes
                self.leaves += (Leaf(path, dtype, count, len(ENCAPSULATION_HEADER) + pos),)
                pos += dtype.itemsize * count

        walk(msgtype, "")
        if unused:
            raise ValueError(f"{msgtype}: no string or sequence field(s) {sorted(unused)}")
        self._strings = used_strings
        self._sequences = sequences

        #: Size of one serialised message [bytes], encapsulation header included.
        self.size = len(ENCAPSULATION_HEADER) + pos
        self.dtype = np.dtype({
            "names": [leaf.path for leaf in self.leaves],
            "formats": [(leaf.dtype, (leaf.count,)) if leaf.count > 1 else leaf.dtype
                        for leaf in self.leaves],
            "offsets": [leaf.offset for leaf in self.leaves],
            "itemsize": self.size,
        })
        template = bytearray(self.size)
        template[:len(ENCAPSULATION_HEADER)] = ENCAPSULATION_HEADER
        for offset, data in constants:
            start = len(ENCAPSULATION_HEADER) + offset
            template[start:start + len(data)] = data
        self._template = np.frombuffer(bytes(template), dtype=np.uint8)

    def leaves_under(self, prefix: str) -> tuple[Leaf, ...]:
        """The leaves at ``prefix`` or below it, in serialisation order.

        Raises:
            KeyError: ``prefix`` names no numeric field of the type.
        """
        found = tuple(leaf for leaf in self.leaves
                      if leaf.path == prefix or leaf.path.startswith(prefix + "."))
        if not found:
            raise KeyError(f"{self.msgtype} has no numeric field {prefix!r}")
        return found

    def packer(self, paths: Sequence[str]) -> MessagePacker:
        """A serialiser of one message at a time whose numbers are the leaves at ``paths`` (leaf
        or sub-message paths, see :meth:`leaves_under`), in that order; the other fields keep
        their fixed values (strings, sequence counts) or zero."""
        return MessagePacker(self._template.tobytes(),
                             [leaf for path in paths for leaf in self.leaves_under(path)])

    def _leaf_values(self, values: Mapping[str, ArrayLike]) -> Iterator[tuple[Leaf, ArrayLike]]:
        """Split ``values`` (see :meth:`encode`) into (leaf, values of that leaf)."""
        for path, value in values.items():
            leaves = self.leaves_under(path)
            if len(leaves) == 1 and leaves[0].path == path:
                yield leaves[0], value
                continue
            array = np.asarray(value)
            if array.shape[-1:] != (len(leaves),) or any(leaf.count > 1 for leaf in leaves):
                raise ValueError(f"{self.msgtype}.{path}: expected {len(leaves)} columns for "
                                 f"scalar fields {[x.path for x in leaves]}, "
                                 f"got shape {array.shape}")
            for column, leaf in enumerate(leaves):
                yield leaf, array[..., column]

    def encode(self, n: int, values: Mapping[str, ArrayLike]) -> np.ndarray:
        """Serialise ``n`` messages at once.

        Args:
            n: number of messages.
            values: field values by dotted path. A leaf path takes an ``(n,)`` array (or
                ``(n, N)`` for a fixed array ``T[N]``); a sub-message path (e.g.
                ``"pose.position"``) takes an ``(n, k)`` array whose columns are its ``k``
                scalar leaves in declaration order (``x, y, z``; ``x, y, z, w``). Values
                are cast to each field's type. Fields not given are zero.

        Returns:
            ``(n, size)`` uint8 array; row ``i`` is the complete CDR serialisation of
            message ``i``, encapsulation header included.
        """
        out = np.empty((n, self.size), dtype=np.uint8)
        out[:] = self._template
        records = out.reshape(-1).view(self.dtype)
        for leaf, value in self._leaf_values(values):
            records[leaf.path] = value
        return out

    def message(self, values: Mapping[str, ArrayLike]) -> object:
        """One message as a ``rosbags`` message object: the per-message reference path (for a
        layout read from a ``rosbags`` typestore).

        Args:
            values: as for :meth:`encode`, but for a single message (a leaf takes a scalar or
                an ``(N,)`` array, a sub-message path a ``(k,)`` array).

        Returns:
            The message object; ``typestore.serialize_cdr(obj, msgtype)`` gives the same bytes
            as one row of :meth:`encode`.
        """
        flat = {leaf.path: value for leaf, value in self._leaf_values(values)}
        by_path = {leaf.path: leaf for leaf in self.leaves}

        def build(typename: str, prefix: str) -> object:
            kwargs: dict[str, object] = {}
            for name, (kind, detail) in self._typestore.fielddefs[typename][1]:
                path = prefix + name
                if kind == Nodetype.NAME:
                    kwargs[name] = build(detail, path + ".")
                elif kind == Nodetype.SEQUENCE:
                    (element_kind, element), _ = detail
                    kwargs[name] = ([build(element, f"{path}.{i}.")
                                     for i in range(self._sequences[path])]
                                    if element_kind == Nodetype.NAME
                                    else np.zeros(0, dtype=PRIMITIVE_DTYPES[element[0]]))
                elif path in self._strings:
                    kwargs[name] = self._strings[path]
                elif by_path[path].count > 1:
                    leaf = by_path[path]
                    kwargs[name] = np.broadcast_to(
                        np.asarray(flat.get(path, 0), dtype=leaf.dtype), (leaf.count,)).copy()
                else:
                    kwargs[name] = by_path[path].dtype.type(flat.get(path, 0)).item()
            return self._typestore.types[typename](**kwargs)

        return build(self.msgtype, "")


class MessagePacker:
    """One serialised message of a :class:`FixedLayout` per call: the layout's bytes with the
    chosen leaves packed in place (:meth:`FixedLayout.packer` makes one).

    Leaves are packed in runs, one ``struct.Struct`` each: a run continues across a gap only
    when the template holds zeros there (alignment padding, which a ``struct`` pad byte writes
    as zero), so the fixed strings and counts between runs are never overwritten.
    """

    def __init__(self, template: bytes, leaves: Sequence[Leaf]) -> None:
        offsets = [leaf.offset for leaf in leaves]
        if offsets != sorted(set(offsets)):
            raise ValueError("packer: the paths must be distinct and in serialisation order")
        self._template = template
        runs: list[tuple[int, str, int]] = []  # (offset, format, number of values)
        end = 0
        for leaf in leaves:
            code = STRUCT_CODES[leaf.dtype.kind, leaf.dtype.itemsize] * leaf.count
            if runs and not template[end:leaf.offset].strip(b"\x00"):
                offset, fmt, n = runs[-1]
                runs[-1] = (offset, fmt + "x" * (leaf.offset - end) + code, n + leaf.count)
            else:
                runs.append((leaf.offset, code, leaf.count))
            end = leaf.offset + leaf.dtype.itemsize * leaf.count
        self._runs: list[tuple[struct.Struct, int, slice]] = []
        start = 0
        for offset, fmt, n in runs:
            self._runs.append((struct.Struct("<" + fmt), offset, slice(start, start + n)))
            start += n
        #: Numbers :meth:`pack` takes.
        self.count = start

    def pack(self, *values: float) -> bytes:
        """The serialised message (encapsulation header included) with ``values`` (
        :attr:`count` numbers, in the order of the paths and their leaves).

        Raises:
            struct.error: the wrong number of values, or one the field's type cannot hold.
        """
        if len(values) != self.count:
            raise struct.error(f"packer: {self.count} values expected, got {len(values)}")
        buffer = bytearray(self._template)
        for run, offset, numbers in self._runs:
            run.pack_into(buffer, offset, *values[numbers])
        return bytes(buffer)
