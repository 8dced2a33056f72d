"""rosbag2 metadata as YAML text, without a YAML library on the writing path.

``rosbags`` renders ``metadata.yaml``, the MCAP file's ``rosbag2`` metadata record and each
channel's ``offered_qos_profiles`` with ruamel.yaml (safe dumper, block style): ≈ 10 ms of
Python per document, 70 ms a flight bag, a quarter of the experiment's bag time. The metadata
is a small tree of mappings, lists, integers, booleans, ``None`` and identifier-like strings,
so :func:`dump` emits it directly, character for character what ruamel emits for the same tree
(``test/test_metadata_yaml.py`` checks that against ruamel itself, ``test/test_bag_io.py`` a
whole bag against rosbags' own writer):

* mapping keys sorted; a nested mapping or list on the lines below its key, a list's items at
  the key's own indentation (``- `` then the item's first key), mappings indented by 2;
* a scalar that would cross column 80 starts a line of its own, indented by 2 under its key
  (ruamel's "words longer than line length get a line of their own"), after ``key: ``;
* ``None`` → ``null``, booleans ``true``/``false``, ``''`` for the empty string.

Anything else — a string that YAML might read as another type or that needs quoting, a float,
an empty list or mapping — raises :class:`UnsupportedTreeError`; the caller then falls back to
ruamel.
"""

from __future__ import annotations

import re
from typing import Any

WIDTH = 80
"""ruamel's default best width [columns]."""
_PLAIN = re.compile(r"[A-Za-z_/][A-Za-z0-9_/.\-]*")
_RESERVED = {"true", "false", "yes", "no", "on", "off", "null", "y", "n"}
"""Words a YAML reader (1.1 or 1.2) may resolve to a boolean or null: ruamel quotes them."""


class UnsupportedTreeError(ValueError):
    """A value :func:`dump` does not render the way ruamel would (module docstring)."""


def dump(tree: Any) -> str:
    """``tree`` (a mapping or a list) as ruamel's safe, block-style YAML text."""
    lines: list[str] = []
    if isinstance(tree, dict):
        _mapping(tree, 0, "", lines)
    elif isinstance(tree, list):
        _sequence(tree, 0, lines)
    else:
        raise UnsupportedTreeError(f"top level {type(tree).__name__}")
    return "\n".join(lines) + "\n"


def _scalar(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        if value == "":
            return "''"
        if _PLAIN.fullmatch(value) and value.lower() not in _RESERVED:
            return value
    raise UnsupportedTreeError(repr(value))


def _mapping(tree: dict, indent: int, first_prefix: str, lines: list[str]) -> None:
    """Keys at column ``indent``; the first line starts with ``first_prefix`` (``- `` of the
    list item it opens, already counted in ``indent``)."""
    if not tree:
        raise UnsupportedTreeError("empty mapping")
    for k, key in enumerate(sorted(tree)):
        if not isinstance(key, str) or _scalar(key) != key:
            raise UnsupportedTreeError(f"key {key!r}")
        lead = (first_prefix.rjust(indent) if k == 0 else " " * indent) + key + ":"
        value = tree[key]
        if isinstance(value, dict):
            lines.append(lead)
            _mapping(value, indent + 2, "", lines)
        elif isinstance(value, list):
            lines.append(lead)
            _sequence(value, indent, lines)
        else:
            text = _scalar(value)
            if len(lead) + 1 + len(text) > WIDTH:
                lines.append(lead + " ")
                lines.append(" " * (indent + 2) + text)
            else:
                lines.append(f"{lead} {text}")


def _sequence(items: list, indent: int, lines: list[str]) -> None:
    """Items at column ``indent`` (``- ``), their contents at ``indent + 2``."""
    if not items:
        raise UnsupportedTreeError("empty list")
    for item in items:
        if isinstance(item, dict):
            _mapping(item, indent + 2, "- ", lines)
        elif isinstance(item, list):
            raise UnsupportedTreeError("list in a list")
        else:
            text = _scalar(item)
            if indent + 2 + len(text) > WIDTH:
                raise UnsupportedTreeError(f"long list item {text!r}")
            lines.append(" " * indent + "- " + text)
