"""Render the node parameter tables (for ``adaptive-smc params`` and docs/parameters.md)."""

from __future__ import annotations

from .bridge import BRIDGE_SCHEMA
from .nodes import CONTROLLER_SCHEMA, PLANT_SCHEMA, NodeSchema
from .vehicle_double import VEHICLE_DOUBLE_SCHEMA

TABLES = ((PLANT_SCHEMA, "plant"),
          (VEHICLE_DOUBLE_SCHEMA, "plant: vehicle double (command.source = mavlink)"),
          (CONTROLLER_SCHEMA, "controller"), (BRIDGE_SCHEMA, BRIDGE_SCHEMA.node))
"""Each table with its title."""


def _format(value: object) -> str:
    if isinstance(value, tuple):
        return "[" + ", ".join(f"{v:g}" for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def _table(schema: NodeSchema, title: str, markdown: bool) -> str:
    defaults = schema.defaults()
    rows = [(name, _format(defaults[name]), spec.allowed() if not isinstance(
        defaults[name], bool) else "true, false", "yes" if spec.read_only else "",
        spec.description) for name, spec in schema.specs.items()]
    header = ("parameter", "default", "allowed", "read-only", "meaning")
    if markdown:
        lines = [f"### `{title}`", "", "| " + " | ".join(header) + " |",
                 "|" + "---|" * len(header)]
        lines += ["| `" + r[0] + "` | " + " | ".join(r[1:]) + " |" for r in rows]
        return "\n".join(lines)
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(4)]
    lines = [f"[{title}]"]
    lines += ["  " + "  ".join(r[i].ljust(widths[i]) for i in range(4)) + "  " + r[4]
              for r in [header, *rows]]
    return "\n".join(lines)


def parameter_tables(markdown: bool = False) -> str:
    """Every node's tables (:data:`TABLES`)."""
    return "\n\n".join(_table(schema, title, markdown) for schema, title in TABLES)
