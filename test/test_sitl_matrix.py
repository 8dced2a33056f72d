"""The SITL tier's release × test table (``sitl_matrix``)."""

from __future__ import annotations

from sitl_matrix import record, table


def test_table_has_a_row_per_release_and_a_failure_in_any_phase_sticks():
    outcomes: dict = {}
    node = "test/test_sitl.py::test_cold_boot_x[{}]"
    for release, phases in {"ArduCopter_V4.7.0-dev": [("setup", "passed"), ("call", "passed"),
                                                      ("teardown", "passed")],
                            "ArduCopter_V4.5.7": [("setup", "passed"), ("call", "failed")],
                            "px4-unset": [("setup", "skipped")],
                            "PX4_px4-main": [("call", "passed"), ("teardown", "failed")]}.items():
        for when, outcome in phases:
            record(outcomes, node.format(release), when, outcome)
    record(outcomes, "test/test_other.py::test_y", "call", "failed")  # not the tier
    record(outcomes, "test/test_sitl.py::test_mocap_z[ArduCopter_V4.5.7]", "call", "passed")
    assert table(outcomes).splitlines() == [
        "| release | cold_boot_x | mocap_z |", "|---|---|---|",
        "| ArduCopter_V4.7.0-dev | pass | – |",
        "| ArduCopter_V4.5.7 | FAIL | pass |",
        "| px4-unset | skip | – |",
        "| PX4_px4-main | ERROR | – |"]
