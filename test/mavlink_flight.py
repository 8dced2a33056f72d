"""The judge of ``test_fly_mavlink_px4.py`` and ``test_fly_mavlink_ardupilot.py`` (one file each,
so that pytest-xdist hands the two wall-clock flights to two workers at the end of the run:
side by side they passed 3 of 3 times, 32 s instead of 53 s one after the other).

Case 3 flown in closed loop over real MAVLink: plant (as a simulated PX4 / ArduCopter) → odom
→ controller → mavlink_bridge → UDP on 127.0.0.1 → plant, by ``adaptive-smc fly --via-mavlink``.

Judged like a researcher would: the recorded bag's tracking error against the direct
(no-MAVLink, headless) run of the same case and seed. Over MAVLink only the attitude reference
and the thrust reach the vehicle — its own attitude controller replaces the ASMC's torques, and
the loop runs on the wall clock with real latency — so the two flights are not identical. The
stated margins on the error 1-norm: 15 % on x and y (measured within 4 %), 40 % on z. z is the
axis the MAVLink path changes most: the collective thrust reaches the rotors through the
autopilot's thrust mapping one command later, on a 2-core machine with the plant's 500-Hz
loop near its real-time limit, and z's direct 1-norm is small (8 mm), so a few millimetres of
jitter-driven oscillation are a large ratio — measured 0.92–1.10× at real-time priority and
1.25 (ArduCopter) / 1.32 (PX4) in a clean-clone CI run with late-tick fractions 0.08 / 0.13.

A flight in which the plant could not hold real time is not a measurement of the MAVLink path:
an odometry gap longer than the controller's ``odom_timeout_s`` puts the controller into its
failsafe (seen once in CI: a 0.34 s stall of the plant right after engagement, y +18 %), and a
plant whose physics ticks fall behind the wall clock feeds the double's 500-Hz attitude loop
late (seen on a loaded machine: late-tick fraction 0.67, z 1-norm 3–18x the direct run, and
0.17 with z 2.4x; the same flights at real-time priority: 0.02–0.11 and within 4 %/9 %): more
than :data:`LATE_TICKS_MAX` is not a real-time flight. Such a flight — detected
from the bag's odometry stamps and the plant's own ``late_tick_fraction`` in ``/diagnostics``,
independently of the tracking error — is flown once more, and the second flight must be valid;
every assertion applies to the valid flight. When the second flight is not valid either, the
machine cannot measure the MAVLink path at that moment and the test is skipped, saying why (seen
in two clean-clone CI runs on 2026-12-17 while the machine ran ≈ 2× slower than usual for
unchanged code: late-tick fractions 0.32 / 0.48, where an hour earlier the same commit's flights
were valid and within the margins) — a failure would report the machine, not the code.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from ros_harness import private_domain_id

from adaptive_smc.bag import read_diagnostics, read_flight_bag
from adaptive_smc.core.metrics import tracking_error_1norm
from adaptive_smc.params.case_file import load_case
from adaptive_smc.sim.batch import simulate_batch
from adaptive_smc.sim.experiment import flight_specs

MARKS = [pytest.mark.ros, pytest.mark.mavlink, pytest.mark.slow, pytest.mark.realtime]
"""The marks of each autopilot's test file."""
ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "config" / "case3_wall_adaptive.yaml"
DURATION_S = 12.0
MARGIN = {"x": 0.15, "y": 0.15, "z": 0.40}
ODOM_TIMEOUT_S = 0.1
"""The controller's default ``odom_timeout_s``: a longer odometry gap means the plant stalled."""
LATE_TICKS_MAX = 0.15
"""Largest fraction of late physics ticks of a real-time flight (module docstring)."""


def direct_run():
    """The same case and seed flown headless, without MAVLink (the reference run)."""
    return simulate_batch(flight_specs([load_case(CASE)], 1, 0), DURATION_S).records[0]


def _fly(out: Path, autopilot: str, domain: int) -> subprocess.CompletedProcess:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(domain))
    return subprocess.run([sys.executable, "-m", "adaptive_smc.cli", "fly", "--case", str(CASE),
                           "--via-mavlink", autopilot, "--duration", str(DURATION_S),
                           "--out", str(out), "--seed", "0"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)


def _not_real_time(out: Path) -> str | None:
    """Why the flight in ``out`` was not flown in real time, or None: an odometry gap longer
    than the controller's timeout, or too many late physics ticks (the plant's last report)."""
    stamps = read_flight_bag(out / "bag").stamp_ns
    gap_s = float(np.diff(stamps).max()) * 1e-9 if len(stamps) > 1 else math.inf
    if gap_s > ODOM_TIMEOUT_S:
        return f"the plant stalled {gap_s:.3f} s"
    late = [float(values["late_tick_fraction"]) for _, _, name, _, values
            in read_diagnostics(out / "bag") if name.endswith("plant")]
    if not late or late[-1] > LATE_TICKS_MAX:
        return f"late physics ticks {late[-1] if late else 'unreported'}"
    return None


def fly_and_judge(tmp_path: Path, autopilot: str, domain_slot: int) -> None:
    """Fly case 3 via MAVLink as ``autopilot`` (a second time when the first flight was not
    real time; skip when neither was) and judge it against :func:`direct_run` (module
    docstring)."""
    for attempt in (1, 2):
        out = tmp_path / f"{autopilot}-{attempt}"
        result = _fly(out, autopilot, private_domain_id(domain_slot))
        assert result.returncode == 0, result.stderr[-3000:]
        invalid = _not_real_time(out)
        if invalid is None:
            break
        warnings.warn(f"flight {attempt}: not real time ({invalid})", stacklevel=1)
    if invalid is not None:  # no measurement of the MAVLink path here (module docstring)
        pytest.skip(f"the plant could not hold real time twice ({invalid}): this machine cannot "
                    "measure the MAVLink path now")
    logs = {p.stem: p.read_text() for p in (out / "logs").glob("*.log")}
    assert set(logs) == {"plant", "controller", "mavlink_bridge", "recorder"}
    assert not any("Traceback" in text for text in logs.values())
    assert f"MAVLink {autopilot} double" in logs["plant"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["cases"]["case3_wall_adaptive"]["failures"] == 0
    live = read_flight_bag(out / "bag")
    assert len(live.stamp_ns) >= 0.95 * DURATION_S * 100  # 100 Hz odometry, commands answered
    ours, direct = tracking_error_1norm(live), tracking_error_1norm(direct_run())
    for axis in "xyz":
        assert ours[axis] <= (1 + MARGIN[axis]) * direct[axis], (axis, ours, direct)
