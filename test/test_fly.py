"""A live flight (``adaptive-smc fly``: plant, controller, recorder as processes over DDS)
against the headless simulator for the same case and seed.

In lockstep mode the live loop has the headless loop's semantics (the command answering sample
k acts from sample k on), so the recorded flight must *be* the headless flight: tolerance 1e-9 m
on every common position sample (matched by stamp; ≥ 99 % of the samples must be in the bag),
and 2 % on the per-axis error 1-norms (the bag holds a few samples more at the end, recorded
while the nodes were being stopped).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap_reader import decoded_messages
from ros_harness import private_domain_id

from adaptive_smc.bag import read_flight_bag
from adaptive_smc.core.metrics import tracking_error_1norm
from adaptive_smc.params.case_file import load_case
from adaptive_smc.sim.batch import simulate_batch
from adaptive_smc.sim.experiment import flight_specs

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "config" / "case3_wall_adaptive.yaml"
DURATION_S = 20.0


@pytest.fixture(scope="module")
def live_flight(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("fly") / "case3"
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=str(private_domain_id(0)))
    result = subprocess.run([sys.executable, "-m", "adaptive_smc.cli", "fly", "--case", str(CASE),
                             "--duration", str(DURATION_S), "--out", str(out), "--seed", "0"],
                            cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    return out


def test_fly_writes_bag_summary_figures_and_logs(live_flight: Path):
    summary = json.loads((live_flight / "summary.json").read_text())
    entry = summary["cases"]["case3_wall_adaptive"]
    assert entry["flights"] == 1 and entry["formulation"] == "paper"
    assert list((live_flight / "figures").glob("*.png"))
    for node in ("plant", "controller", "recorder"):
        log = (live_flight / "logs" / f"{node}.log").read_text()
        assert "Traceback" not in log


def test_live_bag_holds_the_scene_for_rviz_and_foxglove(live_flight: Path):
    """The recorder computed /tf and the markers from the flight topics (pip-only: no tf2_msgs
    to subscribe to); read by the independent mcap decoder."""
    messages = decoded_messages(live_flight / "bag")
    odom_stamps = [_stamp(m.header) for _, m in messages["/odom"]]
    children: dict[str, list[int]] = {}
    for _, msg in messages["/tf"]:
        (transform,) = msg.transforms
        children.setdefault(transform.child_frame_id, []).append(_stamp(transform.header))
    assert children["base_link"] == odom_stamps
    assert len(children["reference"]) >= 0.99 * len(odom_stamps)
    slots = {(stamp - odom_stamps[0]) // 100_000_000 for stamp in odom_stamps}
    assert len(messages["/scene/markers"]) == len(slots) >= 10 * DURATION_S  # 10 Hz
    ((log_time, static),) = messages["/scene/static"]
    assert log_time == messages["/odom"][0][0]  # latched from the first sample on
    kinds = {m.ns: m for m in static.markers}
    assert sorted(kinds) == ["ground", "reference_path", "wall"]  # case 3 has the wall
    assert len(kinds["reference_path"].points) >= 10 * DURATION_S - 2


def _stamp(header) -> int:
    return header.stamp.sec * 10**9 + header.stamp.nanosec


def test_live_lockstep_flight_reproduces_the_headless_run(live_flight: Path):
    live = read_flight_bag(live_flight / "bag")
    case = load_case(CASE)
    headless = simulate_batch(flight_specs([case], 1, 0), DURATION_S).records[0]
    common, live_rows, headless_rows = np.intersect1d(live.stamp_ns, headless.stamp_ns,
                                                      return_indices=True)
    assert len(common) >= 0.99 * len(headless), "the bag misses odometry samples"
    np.testing.assert_allclose(live.series["position_m"][live_rows],
                               headless.series["position_m"][headless_rows], rtol=0, atol=1e-9)
    assert not np.isnan(live.series["force_body_n"][live_rows]).any(), "commands dropped"
    ours, theirs = tracking_error_1norm(live), tracking_error_1norm(headless)
    for axis in "xyz":
        assert ours[axis] == pytest.approx(theirs[axis], rel=0.02), axis
