"""Shared pytest fixtures. The ROS ones (``ros_session``, ``node_launcher``, ``ros_client``)
live in :mod:`ros_harness` and are offered here only when rclpy is importable, so the
non-ROS tests still collect on a machine without ROS."""

from __future__ import annotations

import importlib.util

from hypothesis import settings

# No per-example deadline: a property's first example may compile kernels (seconds, once per
# source version: adaptive_smc.core.jit), and timing belongs in benchmarks/, not in tests.
settings.register_profile("adaptive_smc", deadline=None)
settings.load_profile("adaptive_smc")

if importlib.util.find_spec("rclpy") is not None:
    from ros_harness import node_launcher, ros_client, ros_session  # noqa: F401


def pytest_collection_modifyitems(config, items) -> None:
    """The ``sitl`` tier (real autopilot binaries, minutes per flight) is opt-in: it runs only
    when asked for with ``-m sitl`` (``make sitl-test``); otherwise its tests are skipped with
    the reason, so the default run stays as it is."""
    import pytest

    if "sitl" in (config.getoption("-m") or ""):
        return
    skip = pytest.mark.skip(reason="opt-in SITL tier: run it with `make sitl-test` (needs "
                                   "ARDUPILOT_SITL / PX4_SITL)")
    for item in items:
        if "sitl" in item.keywords:
            item.add_marker(skip)
