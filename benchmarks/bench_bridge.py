"""The MAVLink bridge's added latency and CPU use, against a bare baseline in the same run.

This process publishes ``cmd/attitude`` then ``cmd/wrench`` (the bridge pairs on the second)
at ``--rate-hz`` for ``--seconds`` per node and receives the MAVLink frames on 127.0.0.1 with
plain pymavlink, timestamping each on arrival. Every command carries a distinct thrust, so the
first SET_ATTITUDE_TARGET with its throttle is the answer to it (the bridge's stream re-sends
are later copies). Latency = arrival − publication of the ``cmd/wrench``.

* ``mavlink_echo`` (``mavlink_echo_node.py``): cmd/wrench → one pymavlink frame, nothing else —
  the cost of rclpy + DDS + a UDP send;
* ``mavlink_bridge``: the node as shipped (pairing by stamp, ENU→NED, thrust model, counters,
  stream thread at 100 Hz, heartbeat, MultiThreadedExecutor), mocap off.

Alternating ``--rounds`` rounds, a fresh process each. Prints p50/p99/max latency [ms], the
bridge/echo ratios, answers missing, and each process' CPU use (utime + stime from
/proc/PID/stat over the measured window, % of one core), also for the bridge streaming alone
(no commands: the idle stream and telemetry handling).

Usage: ``PYTHONPATH=. python benchmarks/bench_bridge.py [--seconds S] [--rounds N]
[--rate-hz HZ]``.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "test"))
os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402
from ros_harness import (  # noqa: E402
    NodeLauncher,
    NodeProcess,
    RosClient,
    isolation,
    ros_environment,
    session_domain_id,
    wait_until,
)

from adaptive_smc.live.fly import free_loopback_port  # noqa: E402
from adaptive_smc.live.process_environment import overridden_environment  # noqa: E402

MAX_THRUST_N = 18.0
BASE_THRUST_N = 5.0
THRUST_STEP_N = 0.005
"""Command k carries BASE + (k mod 1000)·STEP newtons: distinct throttles on the wire."""
WARMUP_TIMEOUT_S = 30.0
CLOCK_TICKS = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process [s] (/proc/PID/stat fields 14 and 15)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS


class Receiver:
    """A pymavlink endpoint timestamping every SET_ATTITUDE_TARGET's first arrival by throttle."""

    def __init__(self, url: str, heartbeat: bool) -> None:
        self.conn = mavutil.mavlink_connection(url, source_system=1, source_component=1)
        self.first_ns: dict[int, int] = {}
        self._heartbeat = heartbeat
        self._running = True
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        next_beat = 0.0
        while self._running:
            if self._heartbeat and time.monotonic() >= next_beat:
                self.conn.mav.heartbeat_send(2, 12, 0, 0, 4)
                next_beat = time.monotonic() + 0.5
            msg = self.conn.recv_match(type="SET_ATTITUDE_TARGET", blocking=True, timeout=0.05)
            if msg is not None:
                now = time.monotonic_ns()
                key = round((msg.thrust * MAX_THRUST_N - BASE_THRUST_N) / THRUST_STEP_N)
                self.first_ns.setdefault(key, now)

    def close(self) -> None:
        self._running = False
        self._thread.join(timeout=1.0)
        self.conn.close()


def publish(client: RosClient, pubs, k: int) -> int:
    """Publish command ``k`` (attitude then wrench); the wrench's publication time [ns]."""
    from geometry_msgs.msg import QuaternionStamped, WrenchStamped

    stamp = client.node.get_clock().now().to_msg()
    att = QuaternionStamped()
    att.header.stamp = stamp
    att.quaternion.w = 1.0
    wrench = WrenchStamped()
    wrench.header.stamp = stamp
    wrench.wrench.force.z = BASE_THRUST_N + (k % 1000) * THRUST_STEP_N
    pubs[0].publish(att)
    t = time.monotonic_ns()
    pubs[1].publish(wrench)
    return t


def measure(node: NodeProcess, receiver: Receiver, client: RosClient, pubs, rate_hz: float,
            seconds: float, first_k: int) -> tuple[np.ndarray, int, float]:
    """Warm up until answered, then a measured burst: (latencies ms, missing, CPU % of a core)."""
    k = first_k

    def answered() -> bool:
        nonlocal k
        if not node.alive():
            raise RuntimeError(node.describe())
        publish(client, pubs, k)
        k += 1
        time.sleep(0.02)
        return (k - 1) % 1000 in receiver.first_ns
    wait_until(answered, WARMUP_TIMEOUT_S, f"{node.name} to answer")
    receiver.first_ns.clear()
    sent: dict[int, int] = {}
    period = 1.0 / rate_hz
    n = round(seconds * rate_hz)
    start, cpu0 = time.perf_counter(), cpu_seconds(node.pid)
    for i in range(n):
        delay = start + i * period - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        sent[(k + i) % 1000] = publish(client, pubs, k + i)
        if len(sent) == 1000:
            raise RuntimeError("thrust keys repeat after 1000 commands: lower --seconds")
    wall = time.perf_counter() - start
    cpu = 100.0 * (cpu_seconds(node.pid) - cpu0) / wall
    time.sleep(0.3)
    lat = [(receiver.first_ns[key] - t) * 1e-6 for key, t in sent.items()
           if key in receiver.first_ns and receiver.first_ns[key] >= t]
    return np.array(lat), len(sent) - len(lat), cpu


def idle_cpu(node: NodeProcess, seconds: float) -> float:
    """CPU % of a core while the bridge streams with no commands."""
    c0, t0 = cpu_seconds(node.pid), time.perf_counter()
    time.sleep(seconds)
    return 100.0 * (cpu_seconds(node.pid) - c0) / (time.perf_counter() - t0)


def main() -> int:
    """Run the benchmark; print the numbers."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=8.0, help="burst per node per round")
    parser.add_argument("--rate-hz", type=float, default=100.0, help="command rate [Hz]")
    parser.add_argument("--rounds", type=int, default=2, help="alternating rounds")
    args = parser.parse_args()
    from geometry_msgs.msg import QuaternionStamped, WrenchStamped

    results: dict[str, dict] = {name: {"lat": [], "missing": 0, "cpu": []}
                                for name in ("mavlink_echo", "mavlink_bridge")}
    idle: list[float] = []
    with tempfile.TemporaryDirectory(prefix="bench_bridge_") as tmp, \
            contextlib.ExitStack() as scope:
        env = ros_environment(session_domain_id(), Path(tmp) / "ros_logs")
        scope.enter_context(overridden_environment(isolation(env)))
        launcher = NodeLauncher(env, Path(tmp) / "nodes")
        client = RosClient("bench_bridge_driver")
        pubs = (client.publisher(QuaternionStamped, "cmd/attitude"),
                client.publisher(WrenchStamped, "cmd/wrench"))
        print(f"bench_bridge: ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}, {args.rate_hz:g} Hz, "
              f"{args.rounds} x {args.seconds:g} s per node")
        try:
            k = 0
            for _ in range(args.rounds):
                for name in results:
                    port = free_loopback_port()
                    if name == "mavlink_echo":
                        receiver = Receiver(f"udpin:127.0.0.1:{port}", heartbeat=False)
                        node = launcher.start_command(name, [
                            sys.executable, str(REPO / "benchmarks/mavlink_echo_node.py"),
                            str(port), "--ros-args"])
                    else:
                        node = launcher.start(
                            "mavlink_bridge", "-p", f"connection.url:=udpin:127.0.0.1:{port}",
                            "-p", "mocap.enabled:=false", params_file=None)
                        node.wait_for_output("mavlink_bridge: udpin")
                        receiver = Receiver(f"udpout:127.0.0.1:{port}", heartbeat=True)
                    try:
                        lat, missing, cpu = measure(node, receiver, client, pubs, args.rate_hz,
                                                    args.seconds, k)
                        k += 2000
                        results[name]["lat"].append(lat)
                        results[name]["missing"] += missing
                        results[name]["cpu"].append(cpu)
                        if name == "mavlink_bridge":
                            idle.append(idle_cpu(node, 3.0))
                    finally:
                        node.stop()
                        receiver.close()
        finally:
            client.close()
            launcher.close()
    print(f"    {'node':<16}{'answers':>8}{'missing':>8}{'p50 [ms]':>10}{'p99 [ms]':>10}"
          f"{'max [ms]':>10}{'CPU [%]':>9}")
    pct = {}
    for name, r in results.items():
        lat = np.concatenate(r["lat"])
        pct[name] = (np.percentile(lat, 50), np.percentile(lat, 99))
        print(f"    {name:<16}{len(lat):>8}{r['missing']:>8}{pct[name][0]:>10.3f}"
              f"{pct[name][1]:>10.3f}{lat.max():>10.3f}{np.mean(r['cpu']):>9.1f}")
    for q, i in (("p50", 0), ("p99", 1)):
        ratio = pct["mavlink_bridge"][i] / pct["mavlink_echo"][i]
        added = pct["mavlink_bridge"][i] - pct["mavlink_echo"][i]
        print(f"    {q} bridge/echo = {ratio:.2f}x (added {added:+.3f} ms)")
    print(f"    bridge CPU streaming idle (100 Hz setpoints + 1 Hz heartbeat, no commands): "
          f"{np.mean(idle):.1f} % of one core")
    if not all(math.isfinite(v) for p in pct.values() for v in p):
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
