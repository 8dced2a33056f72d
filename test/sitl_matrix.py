"""The SITL tier's table: one row per autopilot release, one column per test (``make
sitl-test`` prints it at the end; ``SITL_MATRIX=<file>`` also writes it as Markdown)."""

from __future__ import annotations

import re

NODE = re.compile(r"test_sitl\.py::(?P<test>test_\w+)\[(?P<release>[^\]]+)\]$")
SHORT = {"passed": "pass", "failed": "FAIL", "skipped": "skip", "error": "ERROR"}


def record(outcomes: dict[tuple[str, str], str], nodeid: str, when: str, outcome: str) -> None:
    """One pytest report (phase ``when``) into ``outcomes[(release, test)]``: a failure in any
    phase sticks, else the call's outcome, else a setup skip."""
    match = NODE.search(nodeid)
    if match is None:
        return
    key = (match["release"], match["test"].removeprefix("test_"))
    if outcome == "failed":
        outcomes[key] = "error" if when != "call" else "failed"
    elif when == "call" or (when == "setup" and outcome == "skipped"):
        outcomes.setdefault(key, outcome)
        if outcomes[key] != "failed":
            outcomes[key] = outcome


def table(outcomes: dict[tuple[str, str], str]) -> str:
    """Markdown: releases down, tests across (first-seen order), pass / FAIL / skip."""
    releases = list(dict.fromkeys(r for r, _ in outcomes))
    tests = list(dict.fromkeys(t for _, t in outcomes))
    lines = ["| release | " + " | ".join(tests) + " |", "|---|" + "---|" * len(tests)]
    for release in releases:
        cells = [SHORT.get(outcomes.get((release, t), ""), "–") for t in tests]
        lines.append(f"| {release} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
