"""Case 3 flown over real MAVLink with the plant as a simulated ArduCopter, judged against the
direct run (:mod:`mavlink_flight`, which says how and why)."""

from __future__ import annotations

from pathlib import Path

from mavlink_flight import MARKS, fly_and_judge

pytestmark = MARKS


def test_case3_over_mavlink_ardupilot_tracks_within_the_margin_of_the_direct_run(tmp_path: Path):
    fly_and_judge(tmp_path, "ardupilot", domain_slot=2)
