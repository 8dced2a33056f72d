"""Plain-text and Markdown tables from rows of strings (shared by every results table).

The first ``text_columns`` columns are text (left-aligned), the others numbers (right-aligned).
"""

from __future__ import annotations

from collections.abc import Sequence


def text_table(header: Sequence[str], rows: Sequence[Sequence[str]],
               text_columns: int = 2) -> list[str]:
    """Fixed-width lines: the header, a rule, one line per row (columns two spaces apart)."""
    widths = [max(len(cell) for cell in column) for column in zip(header, *rows)]

    def line(cells: Sequence[str]) -> str:
        first = [cell.ljust(width) for cell, width in
                 zip(cells[:text_columns], widths[:text_columns])]
        rest = [cell.rjust(width) for cell, width in
                zip(cells[text_columns:], widths[text_columns:])]
        return "  ".join(first + rest).rstrip()

    head = line(header)
    return [head, "-" * len(head), *(line(row) for row in rows)]


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]],
                   text_columns: int = 2) -> list[str]:
    """GitHub-flavoured Markdown lines (``|`` in cells escaped)."""
    align = [":---"] * text_columns + ["---:"] * (len(header) - text_columns)
    return ["| " + " | ".join(cell.replace("|", r"\|") for cell in cells) + " |"
            for cells in (header, align, *rows)]
