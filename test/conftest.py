"""Shared pytest fixtures. The ROS ones (``ros_session``, ``node_launcher``, ``ros_client``)
live in :mod:`ros_harness` and are offered here only when rclpy is importable, so the
non-ROS tests still collect on a machine without ROS."""

from __future__ import annotations

import importlib.util
import json
import os
from pathlib import Path

from hypothesis import settings
from sitl_matrix import record, table

# No per-example deadline: a property's first example may compile kernels (seconds, once per
# source version: adaptive_smc.core.jit), and timing belongs in benchmarks/, not in tests.
settings.register_profile("adaptive_smc", deadline=None)
settings.load_profile("adaptive_smc")

if importlib.util.find_spec("rclpy") is not None:
    from ros_harness import node_launcher, ros_client, ros_session  # noqa: F401


DURATIONS = Path(__file__).with_name("durations.json")
"""Seconds each test file took in a recorded ``make test`` run (two workers), the order of
files only: refresh it with ``make test PYTEST_ARGS=--record-durations`` after adding a long
test. A file it does not know costs 3 s a test."""
UNKNOWN_TEST_COST_S = 3.0


def pytest_addoption(parser) -> None:
    parser.addoption("--record-durations", action="store_true",
                     help=f"write each test file's total duration to {DURATIONS.name}")


def pytest_collection_modifyitems(config, items) -> None:
    """Files in order of their recorded duration (:data:`DURATIONS`), the longest first, each
    file's tests in their own order: ``make test`` hands a whole file to each of its
    pytest-xdist workers (``--dist loadfile``) in this order, so the long files start at once
    and the short ones fill the end instead of one long file running alone at the end
    (longest-processing-time scheduling). Files with ``realtime`` tests come last of all: they
    judge flights on the wall clock, and at the end the other workers run out of work, so the
    machine is quiet for them (first in the order, the MAVLink closed-loop flight could not hold
    real time in three of four clean-clone CI runs with three workers and skipped; started
    earlier, beside the shortest single-process files, a PX4 flight valid by its real-time check
    failed its z margin). The two MAVLink flights are one file each, so that two workers fly
    them side by side at the end (3 of 3 passed so, 32 s instead of 53 s one after the other).

    The ``sitl`` tier (real autopilot binaries, minutes per flight) is opt-in: it runs only
    when asked for with ``-m sitl`` (``make sitl-test``); otherwise its tests are skipped with
    the reason, so the default run stays as it is."""
    import pytest

    recorded = json.loads(DURATIONS.read_text()) if DURATIONS.exists() else {}
    cost: dict[str, float] = {}
    realtime: set[str] = set()
    for item in items:
        name = Path(item.fspath.strpath).name
        cost[name] = recorded.get(name, cost.get(name, 0.0) + UNKNOWN_TEST_COST_S)
        if "realtime" in item.keywords:
            realtime.add(name)

    def order(item) -> tuple[bool, float]:
        name = Path(item.fspath.strpath).name
        return name in realtime, -cost[name]

    items.sort(key=order)  # stable sort
    if "sitl" in (config.getoption("-m") or ""):
        return
    skip = pytest.mark.skip(reason="opt-in SITL tier: run it with `make sitl-test` (needs "
                                   "ARDUPILOT_SITL / PX4_SITL)")
    for item in items:
        if "sitl" in item.keywords:
            item.add_marker(skip)


_durations: dict[str, float] = {}
_sitl_outcomes: dict[tuple[str, str], str] = {}


def pytest_runtest_logreport(report) -> None:
    """Sums each file's setup, call and teardown times (in the controlling process too), and
    keeps the SITL tier's outcomes per release (:mod:`sitl_matrix`)."""
    name = Path(report.nodeid.split("::")[0]).name
    _durations[name] = _durations.get(name, 0.0) + report.duration
    record(_sitl_outcomes, report.nodeid, report.when, report.outcome)


def pytest_terminal_summary(terminalreporter) -> None:
    """The SITL tier's release × test table, when SITL tests ran."""
    if not any(v != "skipped" for v in _sitl_outcomes.values()):
        return
    text = table(_sitl_outcomes)
    terminalreporter.write_sep("=", "SITL release matrix")
    terminalreporter.write_line(text)
    if os.environ.get("SITL_MATRIX"):
        Path(os.environ["SITL_MATRIX"]).write_text(text + "\n", encoding="utf-8")


def pytest_sessionfinish(session) -> None:
    if session.config.getoption("--record-durations") and not hasattr(session.config,
                                                                      "workerinput"):
        DURATIONS.write_text(json.dumps({k: round(v, 1) for k, v in sorted(
            _durations.items(), key=lambda kv: -kv[1])}, indent=1) + "\n")
