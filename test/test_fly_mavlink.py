"""Case 3 flown in closed loop over real MAVLink: plant (as a simulated PX4 / ArduCopter) → odom
→ controller → mavlink_bridge → UDP on 127.0.0.1 → plant, by ``adaptive-smc fly --via-mavlink``.

Judged like a researcher would: the recorded bag's tracking error against the direct
(no-MAVLink, headless) run of the same case and seed. Over MAVLink only the attitude reference
and the thrust reach the vehicle — its own attitude controller replaces the ASMC's torques, and
the loop runs on the wall clock with real latency — so the two flights are not identical; the
stated margin is 15 % per axis on the error 1-norm (measured: 1–3 %).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from adaptive_smc.bag import read_flight_bag
from adaptive_smc.core.metrics import tracking_error_1norm
from adaptive_smc.params.case_file import load_case
from adaptive_smc.sim.batch import simulate_batch
from adaptive_smc.sim.experiment import flight_specs

pytestmark = [pytest.mark.ros, pytest.mark.mavlink, pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "config" / "case3_wall_adaptive.yaml"
DURATION_S = 12.0
MARGIN = 0.15


@pytest.fixture(scope="module")
def direct_run():
    return simulate_batch(flight_specs([load_case(CASE)], 1, 0), DURATION_S).records[0]


def _fly(out: Path, autopilot: str, domain: int) -> subprocess.CompletedProcess:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(domain))
    return subprocess.run([sys.executable, "-m", "adaptive_smc.cli", "fly", "--case", str(CASE),
                           "--via-mavlink", autopilot, "--duration", str(DURATION_S),
                           "--out", str(out), "--seed", "0"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("autopilot,domain_offset", [("px4", 140), ("ardupilot", 160)])
def test_case3_over_mavlink_tracks_within_the_margin_of_the_direct_run(
        tmp_path: Path, direct_run, autopilot: str, domain_offset: int):
    out = tmp_path / autopilot
    result = _fly(out, autopilot, os.getpid() % 20 + domain_offset)
    assert result.returncode == 0, result.stderr[-3000:]
    logs = {p.stem: p.read_text() for p in (out / "logs").glob("*.log")}
    assert set(logs) == {"plant", "controller", "mavlink_bridge", "recorder"}
    assert not any("Traceback" in text for text in logs.values())
    assert f"MAVLink {autopilot} double" in logs["plant"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["cases"]["case3_wall_adaptive"]["failures"] == 0
    live = read_flight_bag(out / "bag")
    assert len(live.stamp_ns) >= 0.95 * DURATION_S * 100  # 100 Hz odometry, commands answered
    ours, direct = tracking_error_1norm(live), tracking_error_1norm(direct_run)
    for axis in "xyz":
        assert ours[axis] <= (1 + MARGIN) * direct[axis], (axis, ours, direct)
