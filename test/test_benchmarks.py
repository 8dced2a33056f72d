"""Every ``benchmarks/*.py`` script starts: it imports (the helpers it shares with the tests
included) and answers ``--help``. ``make bench`` is not part of ``make test``, so without this a
renamed helper breaks a benchmark unnoticed."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SCRIPTS = sorted((REPO / "benchmarks").glob("*.py"))
HELPERS = {"echo_node.py", "mavlink_echo_node.py"}
"""Nodes the benchmarks start, not benchmarks: without ``--ros-args`` they print a note."""


def test_there_are_benchmarks() -> None:
    assert {p.name for p in SCRIPTS} >= {"bench_speed.py", "bench_nodes.py", "bench_bridge.py"}


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_benchmark_script_answers_help(script: Path) -> None:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        p for p in (str(REPO), os.environ.get("PYTHONPATH")) if p)}
    done = subprocess.run([sys.executable, str(script), "--help"], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr[-2000:]
    expected = "the baseline node of" if script.name in HELPERS else "usage:"
    assert expected in done.stdout, done.stdout
