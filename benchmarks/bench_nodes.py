"""The ROS nodes under load, against a baseline measured in the same run.

(i) Latency odometry → command. This process is the driver: it publishes nav_msgs/Odometry on
    ``odom`` at ``--rate-hz`` (a valid hover state, stamped with its clock *now*) for
    ``--latency-s`` per node and records when the cmd/wrench answering each sample (same
    stamp) arrives. Against a bare echo node (``echo_node.py``: the same runner and executor,
    no control law) and against the controller (case 3: adaptive, N = 40), alternately in
    ``--rounds`` rounds (a fresh process each) so a change of the machine's load hits both.
    Prints p50/p99 latency [ms], the controller/echo ratios (targets: p50 ≤ 1.3× (issue 10),
    p99 ≤ 2×; fifteen rounds of 4 s by default: a round's p50 moves by ±0.1 ms with the
    machine, and single runs of six rounds scattered ±0.05 around the ratio fifteen gave),
    dropped samples (sent − answered) and the controller's own refusal counters.
(ii) The plant holding real time: ``physics_rate_hz 1000``, ``sensor.rate_hz 200``, wall clock,
    flown by the controller, for ``--plant-s``. Prints the ``late_tick_fraction`` of its
    /diagnostics (cumulative, and over the measurement window), the physics real-time factor
    (Δ simulated time / Δ wall time) and the odometry rate measured here.

Every process runs on an own ``ROS_DOMAIN_ID`` (this process' pid % 100 + 1) with localhost
discovery. Usage: ``PYTHONPATH=. python benchmarks/bench_nodes.py [--latency-s S] [--rounds N]
[--rate-hz HZ] [--plant-s S]``.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import math
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "test"))

from ros_harness import (  # noqa: E402
    CASE3,
    NodeLauncher,
    NodeProcess,
    RosClient,
    TopicLog,
    diagnostic_status,
    diagnostic_values,
    isolation,
    ros_environment,
    sensor_qos,
    session_domain_id,
    stamp_ns,
    wait_until,
)

from adaptive_smc.live.process_environment import overridden_environment  # noqa: E402

P50_TARGET = 1.3
P99_TARGET = 2.0
WARMUP_TIMEOUT_S = 60.0
SETTLE_S = 0.5
"""Time after the last sample for late answers."""


@dataclass
class LatencyResult:
    """One node's answers to its bursts of samples (pooled over the rounds)."""

    name: str
    sent: int = 0
    answered: int = 0
    latencies_ms: np.ndarray = field(default_factory=lambda: np.zeros(0))
    send_rates_hz: list[float] = field(default_factory=list)
    round_p50_ms: list[float] = field(default_factory=list)

    def add(self, sent: list[int], answers: dict[int, int], send_rate_hz: float) -> None:
        """One burst: the stamps sent and stamp → first receive time [ns] of the answers."""
        latencies = np.array([answers[s] - s for s in sent if s in answers]) * 1e-6
        self.sent += len(sent)
        self.answered += len(latencies)
        self.latencies_ms = np.concatenate([self.latencies_ms, latencies])
        self.send_rates_hz.append(send_rate_hz)
        self.round_p50_ms.append(float(np.median(latencies)) if len(latencies) else math.nan)

    @property
    def dropped(self) -> int:
        """Samples without an answer."""
        return self.sent - self.answered

    def percentile(self, q: float) -> float:
        """Latency percentile [ms] (nan when nothing was answered)."""
        return float(np.percentile(self.latencies_ms, q)) if self.answered else math.nan


def hover_odometry():
    """nav_msgs/Odometry of a level hover at (0, 0, 1) m, frames world / base_link."""
    from nav_msgs.msg import Odometry

    msg = Odometry()
    msg.header.frame_id = "world"
    msg.child_frame_id = "base_link"
    msg.pose.pose.position.z = 1.0
    msg.pose.pose.orientation.w = 1.0
    return msg


def publish_burst(publisher, rate_hz: float, duration_s: float) -> list[int]:
    """Publish hover odometry at ``rate_hz`` for ``duration_s`` (absolute schedule, no
    catch-up skipping); the stamps sent [ns], each the wall clock at its publication."""
    from builtin_interfaces.msg import Time

    msg = hover_odometry()
    period = 1.0 / rate_hz
    stamps: list[int] = []
    start = time.perf_counter()
    n = round(duration_s * rate_hz)
    for i in range(n):
        delay = start + i * period - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        now = time.time_ns()
        msg.header.stamp = Time(sec=now // 1_000_000_000, nanosec=now % 1_000_000_000)
        publisher.publish(msg)
        stamps.append(now)
    return stamps


def measure_burst(node: NodeProcess, publisher, commands: TopicLog, rate_hz: float,
                  duration_s: float, result: LatencyResult) -> None:
    """Warm ``node`` up (until it answers), then one measured burst into ``result``;
    ``commands`` logs ``cmd/wrench``."""
    def answering() -> bool:
        if not node.alive():
            raise RuntimeError(node.describe())
        sent = set(publish_burst(publisher, 50.0, 0.1))
        return any(s in sent for s in commands.stamps())
    wait_until(answering, WARMUP_TIMEOUT_S, f"{node.name} to answer odometry")
    publish_burst(publisher, rate_hz, 1.0)  # steady state before measuring
    time.sleep(SETTLE_S)
    start = len(commands)
    gc.disable()  # the driver's own collections would delay its receipt stamps (as timeit)
    try:
        t0 = time.perf_counter()
        sent = publish_burst(publisher, rate_hz, duration_s)
        send_rate = len(sent) / (time.perf_counter() - t0)
        time.sleep(SETTLE_S)
    finally:
        gc.enable()
    answers: dict[int, int] = {}
    for item in commands.snapshot(start):
        answers.setdefault(stamp_ns(item.msg.header.stamp), item.received_ns)
    result.add(sent, answers, send_rate)


def controller_counts(diagnostics: TopicLog, start: int) -> dict[str, str]:
    """The controller's sample counters from its latest /diagnostics after index ``start``."""
    def latest() -> dict[str, str] | None:
        found = [diagnostic_status(m, "controller") for m in diagnostics.messages(start)]
        found = [s for s in found if s is not None]
        return diagnostic_values(found[-1]) if found else None
    values = wait_until(latest, 5.0, "controller diagnostics")
    return {k: values[k] for k in ("accepted", "stale", "out_of_order", "saturated",
                                           "failsafe_commands")}


def latency_benchmark(launcher: NodeLauncher, client: RosClient, rate_hz: float,
                      duration_s: float, rounds: int
                      ) -> tuple[LatencyResult, LatencyResult, dict[str, str]]:
    """Echo node and controller alternately (``rounds`` times each, a fresh process each
    round, ``duration_s / rounds`` per burst), each alone on ``odom`` → ``cmd/wrench``.

    Returns the echo's and the controller's results and the controller's last counters.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry

    commands = client.subscribe(WrenchStamped, "cmd/wrench", 5000)
    diagnostics = client.subscribe(DiagnosticArray, "/diagnostics", 100)
    publisher = client.publisher(Odometry, "odom", sensor_qos(5))
    echo, controller = LatencyResult("echo"), LatencyResult("controller")
    counts: dict[str, str] = {}
    echo_command = [sys.executable, str(REPO / "benchmarks/echo_node.py"), "--ros-args"]
    for _ in range(rounds):
        for result in (echo, controller):
            node = (launcher.start_command("echo", echo_command) if result is echo
                    else launcher.start_controller(sim=False))
            try:
                measure_burst(node, publisher, commands, rate_hz, duration_s / rounds, result)
                if result is controller:
                    counts = controller_counts(diagnostics, len(diagnostics))
            finally:
                node.stop()
    return echo, controller, counts


def print_latency(baseline: LatencyResult, result: LatencyResult,
                  counts: dict[str, str]) -> None:
    """The latency table and the ratios against their targets."""
    rates = baseline.send_rates_hz + result.send_rates_hz
    print(f"(i) latency odom -> cmd/wrench; sent at {min(rates):.0f}-{max(rates):.0f} Hz, "
          f"{len(result.send_rates_hz)} alternating round(s) per node")
    print(f"    {'node':<11}{'sent':>7}{'answered':>10}{'dropped':>9}{'p50 [ms]':>10}"
          f"{'p99 [ms]':>10}{'max [ms]':>10}   p50 per round [ms]")
    for r in (baseline, result):
        worst = float(r.latencies_ms.max()) if r.answered else math.nan
        rounds = ", ".join(f"{v:.3f}" for v in r.round_p50_ms)
        print(f"    {r.name:<11}{r.sent:>7}{r.answered:>10}{r.dropped:>9}"
              f"{r.percentile(50):>10.3f}{r.percentile(99):>10.3f}{worst:>10.3f}   {rounds}")
    for q, target in ((50, P50_TARGET), (99, P99_TARGET)):
        ratio = result.percentile(q) / baseline.percentile(q)
        verdict = "ok" if ratio <= target else "ABOVE TARGET"
        print(f"    p{q} controller/echo = {ratio:.2f} (target <= {target:g}x): {verdict}")
    print("    controller counters (last round, its /diagnostics): "
          + ", ".join(f"{k} {v}" for k, v in counts.items()))


def plant_benchmark(launcher: NodeLauncher, client: RosClient, duration_s: float) -> None:
    """Plant at 1 kHz physics / 200 Hz odometry on the wall clock, flown by the controller."""
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Odometry

    odom = client.subscribe(Odometry, "odom", sensor_qos())
    diagnostics = client.subscribe(DiagnosticArray, "/diagnostics", 100)
    controller = launcher.start_controller(sim=False)
    plant = launcher.start_plant("-p", "physics_rate_hz:=1000.0", "-p", "sensor.rate_hz:=200.0",
                                 "-p", "start.odom_subscribers:=2", sim=False)  # + this one

    def plant_status(start: int = 0) -> list[tuple[int, dict[str, str]]]:
        out = []
        for item in diagnostics.snapshot(start):
            status = diagnostic_status(item.msg, "plant")
            if status is not None:
                out.append((item.received_ns, diagnostic_values(status)))
        return out
    try:
        wait_until(lambda: len(odom) > 200 and plant_status(), WARMUP_TIMEOUT_S,
                   "plant odometry and diagnostics")
        first_diag, first_odom = len(diagnostics), len(odom)
        t0 = time.time_ns()
        time.sleep(duration_s)
        t1 = time.time_ns()
        wait_until(lambda: plant_status(first_diag), 5.0, "plant diagnostics")
        counts = controller_counts(diagnostics, first_diag)
        if not (plant.alive() and controller.alive()):
            raise RuntimeError(plant.describe() + controller.describe())
    finally:
        plant.stop()
        controller.stop()
    window = [i for i in odom.snapshot(first_odom) if t0 <= i.received_ns <= t1]
    rate = len(window) / ((t1 - t0) * 1e-9)
    stamps = [stamp_ns(i.msg.header.stamp) for i in window]
    stamp_rate = (len(stamps) - 1) / ((stamps[-1] - stamps[0]) * 1e-9) if len(stamps) > 1 else 0
    statuses = plant_status()
    (ta, a) = [s for s in statuses if s[0] <= t0][-1]
    (tb, b) = statuses[-1]
    late = {k: float(v["late_tick_fraction"]) * int(v["ticks"]) for k, v in (("a", a), ("b", b))}
    ticks = int(b["ticks"]) - int(a["ticks"])
    window_late = (late["b"] - late["a"]) / max(ticks, 1)
    rtf = (float(b["sim_time_s"]) - float(a["sim_time_s"])) / ((tb - ta) * 1e-9)
    print(f"(ii) plant, 1000 Hz physics / 200 Hz odometry, wall clock, {duration_s:g} s "
          f"(with the controller)")
    print(f"    late_tick_fraction (diagnostics, since start): {b['late_tick_fraction']}")
    print(f"    late ticks over the measured window: {window_late:.4f} of {ticks} ticks; "
          f"physics real-time factor {rtf:.3f}")
    print(f"    odometry rate received here: {rate:.1f} Hz (from stamps: {stamp_rate:.1f} Hz); "
          f"vehicle crashed: {b.get('crashed')}")
    print("    controller counters: " + ", ".join(f"{k} {v}" for k, v in counts.items()))


def main() -> int:
    """Run both benchmarks; print the numbers."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--latency-s", type=float, default=60.0,
                        help="bursts per node, summed over the rounds [s]")
    parser.add_argument("--rate-hz", type=float, default=500.0, help="odometry rate [Hz]")
    parser.add_argument("--rounds", type=int, default=15,
                        help="alternating echo/controller rounds (the burst is split)")
    parser.add_argument("--plant-s", type=float, default=20.0, help="plant run [s]")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_nodes_") as tmp, \
            contextlib.ExitStack() as scope:
        env = ros_environment(session_domain_id(), Path(tmp) / "ros_logs")
        scope.enter_context(overridden_environment(isolation(env)))
        print(f"bench_nodes: ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}, controller case "
              f"{CASE3.stem}")
        launcher = NodeLauncher(env, Path(tmp) / "nodes")
        client = RosClient("bench_driver")
        try:
            print_latency(*latency_benchmark(launcher, client, args.rate_hz, args.latency_s,
                                                args.rounds))
            plant_benchmark(launcher, client, args.plant_s)
        finally:
            client.close()
            launcher.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
