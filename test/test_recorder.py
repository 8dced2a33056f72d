"""The ``recorder`` node, run as its own process against messages published from here.

* SIGINT/SIGTERM: exit 0, a complete bag holding every message exactly as published
  (raw subscriptions: nothing re-encoded — even CDR padding bytes pass through).
* SIGKILL: the bag is unreadable until ``adaptive-smc bag-recover``; afterwards it holds all
  but at most the last flush period (+ slack) of the messages, byte for byte.
* Bad parameters: refused at start with the parameter's name, non-zero exit, no bag.
* :func:`recover_bag` on files cut at arbitrary offsets keeps exactly the flushed chunks.

DDS isolation (localhost discovery, one ``ROS_DOMAIN_ID`` per session) and the node processes
come from :mod:`ros_harness`.
"""

from __future__ import annotations

import argparse
import math
import random
import signal
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip("rclpy")

from geometry_msgs.msg import WrenchStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.publisher import Publisher  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from ros_harness import NodeLauncher, NodeProcess, RosClient, wait_until  # noqa: E402
from rosbags.highlevel import AnyReader  # noqa: E402
from rosbags.rosbag2 import Reader  # noqa: E402

from adaptive_smc.bag import BagError, read_flight_bag  # noqa: E402
from adaptive_smc.bag.recover import (  # noqa: E402
    FlushingWriter,
    add_bag_recover_parser,
    bag_is_complete,
    recover_bag,
)
from adaptive_smc.bag.topics import TYPESTORE  # noqa: E402
from adaptive_smc.nodes.recorder import DEFAULT_TOPICS  # noqa: E402

RATE_HZ = 100.0
ODOM_TYPE = "nav_msgs/msg/Odometry"
PARAMETERS = ("topics", "types", "output", "flush_period_s", "qos_depth")


def odometry(i: int) -> Odometry:
    """The i-th sample of a slow circle, stamped at i / RATE_HZ."""
    msg = Odometry()
    msg.header.stamp.sec, ns = divmod(round(i * 1e9 / RATE_HZ), 10**9)
    msg.header.stamp.nanosec = ns
    msg.header.frame_id = "world"
    msg.child_frame_id = "base_link"
    msg.pose.pose.position.x = math.cos(0.01 * i)
    msg.pose.pose.position.y = math.sin(0.01 * i)
    msg.pose.pose.position.z = 1.0 + 1e-3 * i
    msg.pose.pose.orientation.w = 1.0
    msg.twist.twist.linear.x = -0.01 * i
    return msg


def odometry_bytes(i: int) -> bytes:
    """``serialize_message(odometry(i))`` with its CDR padding bytes set to 0xA5.

    Padding is ignored when decoding (and ``serialize_message`` leaves whatever was in memory
    there), so only a recorder that stores the received bytes untouched keeps this marker.
    """
    data = bytearray(serialize_message(odometry(i)))
    # After "world\0" (to align the next string length) and "base_link\0" (to align the pose).
    for pos in (*range(22, 24), *range(38, 44)):
        data[pos] = 0xA5
    assert deserialize_message(bytes(data), Odometry) == odometry(i)
    return bytes(data)


def wrench(i: int) -> WrenchStamped:
    """The command answering odometry sample i (same stamp)."""
    msg = WrenchStamped()
    msg.header.stamp = odometry(i).header.stamp
    msg.header.frame_id = "base_link"
    msg.wrench.force.z = 14.7 + 1e-3 * i
    msg.wrench.torque.x = 1e-4 * i
    return msg


def start_recorder(launcher: NodeLauncher, *params: str) -> NodeProcess:
    """``python -m adaptive_smc.nodes.recorder --ros-args -p <param> ...``."""
    args = [arg for param in params for arg in ("-p", param)]
    return launcher.start("recorder", *args, params_file=None)


def wait_matched(proc: NodeProcess, *publishers: Publisher) -> None:
    """Wait until the recorder subscribes to every publisher (then a little more, so that its
    side of the discovery is done as well)."""
    proc.wait_for_output("recording")
    wait_until(lambda: all(pub.get_subscription_count() for pub in publishers), 20.0,
               "the recorder's subscriptions")
    time.sleep(0.5)


def publish_at_rate(count: int, step, stop_after_s: float | None = None) -> int:
    """Call ``step(i)`` at RATE_HZ for i < count (or until ``stop_after_s``); return the calls."""
    start = time.monotonic()
    for i in range(count):
        delay = start + i / RATE_HZ - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        if stop_after_s is not None and time.monotonic() - start >= stop_after_s:
            return i
        step(i)
    return count


def raw_messages(bag: Path) -> dict[str, list[bytes]]:
    """Every message's serialised bytes per topic, in log-time order."""
    with AnyReader([bag]) as reader:
        out: dict[str, list[bytes]] = {c.topic: [] for c in reader.connections}
        for connection, _, data in reader.messages():
            out[connection.topic].append(bytes(data))
    return out


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_stop_signal_closes_a_complete_bag_with_the_messages_as_published(
        tmp_path: Path, node_launcher: NodeLauncher, ros_client: RosClient,
        stop: signal.Signals) -> None:
    output = tmp_path / "flight"
    proc = start_recorder(node_launcher, f"output:={output}", "topics:=[odom, cmd/wrench]")
    odom_pub = ros_client.publisher(Odometry, "odom", qos_profile_sensor_data)  # best effort
    wrench_pub = ros_client.publisher(WrenchStamped, "cmd/wrench", 10)  # reliable
    wait_matched(proc, odom_pub, wrench_pub)
    sent_odom: list[bytes] = []
    sent_wrench: list[WrenchStamped] = []

    def step(i: int) -> None:
        sent_odom.append(odometry_bytes(i))
        odom_pub.publish(sent_odom[-1])  # serialised bytes, published as they are
        sent_wrench.append(wrench(i))
        wrench_pub.publish(sent_wrench[-1])  # a message object, serialised by rclpy

    t_start = time.time_ns()
    publish_at_rate(300, step)
    t_end = time.time_ns()
    time.sleep(0.5)
    assert proc.stop(stop) == 0, proc.describe()
    assert "Traceback" not in proc.stderr(), proc.describe()

    assert bag_is_complete(output)
    recorded = raw_messages(output)
    assert recorded["/odom"] == sent_odom
    assert [deserialize_message(data, WrenchStamped) for data in recorded["/cmd/wrench"]] \
        == sent_wrench
    with Reader(output) as reader:  # metadata.yaml counts and receive-time log stamps
        assert {c.topic: c.msgcount for c in reader.connections} == {
            "/odom": 300, "/cmd/wrench": 300,  # and the scene computed from the odometry:
            "/tf": 300, "/scene/markers": 30, "/scene/static": 1}
        stamps = [stamp for _, stamp, _ in reader.messages()]
    assert stamps == sorted(stamps)
    assert t_start <= stamps[0] and stamps[-1] <= t_end + 1_000_000_000
    for data, tf in zip(sent_odom, recorded["/tf"]):
        odom = deserialize_message(data, Odometry)
        (transform,) = TYPESTORE.deserialize_cdr(tf, "tf2_msgs/msg/TFMessage").transforms
        assert (transform.header.stamp.sec, transform.header.stamp.nanosec) == \
            (odom.header.stamp.sec, odom.header.stamp.nanosec)
        t, p = transform.transform.translation, odom.pose.pose.position
        assert (transform.child_frame_id, t.x, t.y, t.z) == ("base_link", p.x, p.y, p.z)
    record = read_flight_bag(output)  # the package's analysis reads recorder bags
    assert len(record) == 300
    assert record.series["force_body_n"][:, 2].tolist() == [m.wrench.force.z
                                                            for m in sent_wrench]


def test_parameters_are_described_and_read_only(tmp_path: Path, node_launcher: NodeLauncher,
                                                ros_client: RosClient) -> None:
    proc = start_recorder(node_launcher, f"output:={tmp_path / 'bag'}")
    proc.wait_for_output("recording")
    descriptors = ros_client.describe_parameters("/recorder", PARAMETERS)
    assert all(d.read_only and d.description for d in descriptors.values()), descriptors
    values = ros_client.get_parameters("/recorder", PARAMETERS)
    assert values["topics"] == list(DEFAULT_TOPICS) and values["types"] == [""] * 8
    assert values["flush_period_s"] == 1.0 and values["output"] == str(tmp_path / "bag")
    assert proc.stop() == 0, proc.describe()
    assert bag_is_complete(tmp_path / "bag")


def test_sigkill_loses_at_most_the_last_flush_period_after_bag_recover(
        tmp_path: Path, node_launcher: NodeLauncher, ros_client: RosClient) -> None:
    output = tmp_path / "killed"
    proc = start_recorder(node_launcher, f"output:={output}", "topics:=[odom]",
                          "flush_period_s:=1.0")
    odom_pub = ros_client.publisher(Odometry, "odom", qos_profile_sensor_data)
    wait_matched(proc, odom_pub)
    sent: list[bytes] = []

    def step(i: int) -> None:
        sent.append(odometry_bytes(i))
        odom_pub.publish(sent[-1])

    publish_at_rate(1000, step, stop_after_s=3.5)
    proc.kill()  # while the flight is still going on
    assert proc.returncode == -signal.SIGKILL

    # On disk: the .mcap with the flushed chunks, no footer, no metadata.yaml.
    mcap = output / "killed.mcap"
    assert mcap.stat().st_size > 0 and not (output / "metadata.yaml").exists()
    assert not bag_is_complete(output)
    with pytest.raises(FileNotFoundError, match="metadata"):
        Reader(output)

    parser = argparse.ArgumentParser()
    add_bag_recover_parser(parser.add_subparsers())
    args = parser.parse_args(["bag-recover", str(output)])
    assert args.func(args) == 0

    got = raw_messages(output)["/odom"]
    assert got == sent[:len(got)]  # a prefix of what was sent, byte for byte
    missing = len(sent) - len(got)
    slack_s = 0.5  # discovery, scheduling, the kill landing just before a flush completes
    assert missing <= (1.0 + slack_s) * RATE_HZ, f"lost {missing} of {len(sent)} messages"
    assert (output / "killed.mcap.orig").exists()
    assert bag_is_complete(output)
    before = mcap.stat().st_mtime_ns
    assert recover_bag(output) == output and mcap.stat().st_mtime_ns == before  # idempotent
    assert len(read_flight_bag(output)) == len(got)


@pytest.mark.parametrize(("params", "named"), [
    (["flush_period_s:=0.0"], "flush_period_s"),
    (["flush_period_s:=0"], "flush_period_s"),  # an integer where a double is expected
    (["flush_period_s:=10.5"], "flush_period_s"),
    (["qos_depth:=0"], "qos_depth"),
    (["topics:=[odom, some/unknown]"], "'some/unknown'"),
    (["topics:=[odom, cmd/wrench]", "types:=[nav_msgs/msg/Odometry]"], "types"),
    (["topics:=[odom, extra]", "types:=['', no_such_pkg/msg/Thing]"], "no_such_pkg/msg/Thing"),
])
def test_bad_parameter_is_refused_naming_it(tmp_path: Path, node_launcher: NodeLauncher,
                                            params: list[str], named: str) -> None:
    output = tmp_path / "never"
    proc = start_recorder(node_launcher, f"output:={output}", *params)
    assert proc.wait() != 0
    assert named in proc.stderr() and "Traceback" not in proc.stderr(), proc.describe()
    assert not output.exists()


def test_existing_output_is_refused(tmp_path: Path, node_launcher: NodeLauncher) -> None:
    proc = start_recorder(node_launcher, f"output:={tmp_path}")
    assert proc.wait() != 0
    assert "output" in proc.stderr(), proc.describe()


def _flushed_bag(path: Path, payloads: list[bytes], every: int) -> list[tuple[int, int]]:
    """Write ``payloads`` flushing every ``every`` messages, never closing; return
    ``(file size, messages flushed)`` after each flush."""
    writer = FlushingWriter(path)
    writer.open()
    connection = writer.add_connection("/odom", ODOM_TYPE, typestore=TYPESTORE)
    writer.flush()
    mcap = path / f"{path.name}.mcap"
    flushes = [(mcap.stat().st_size, 0)]
    for i, data in enumerate(payloads):
        writer.write(connection, 1_000 + i, data)
        if (i + 1) % every == 0:
            writer.flush()
            flushes.append((mcap.stat().st_size, i + 1))
    writer.abort()  # close the file as a kill would leave it: no summary, no metadata.yaml
    return flushes


def test_recover_keeps_exactly_the_complete_chunks_wherever_the_file_is_cut(
        tmp_path: Path) -> None:
    payloads = [serialize_message(odometry(i)) for i in range(60)]
    flushes = _flushed_bag(tmp_path / "source", payloads, every=10)
    full = (tmp_path / "source" / "source.mcap").read_bytes()
    sizes = [size for size, _ in flushes]
    rng = random.Random(7)
    cuts = sorted({*sizes, *(s - 1 for s in sizes), *(s + 1 for s in sizes[:-1]),
                   *rng.sample(range(sizes[0], len(full)), 30)})
    for cut in cuts:
        bag = tmp_path / f"cut{cut}"
        bag.mkdir()
        (bag / "cut.mcap").write_bytes(full[:cut])
        recover_bag(bag)
        got = raw_messages(bag).get("/odom", [])
        at_most = next(n for size, n in flushes if size >= cut)
        at_least = max((n for size, n in flushes if size <= cut), default=0)
        assert got == payloads[:len(got)] and at_least <= len(got) <= at_most, cut
        if cut in sizes:
            assert len(got) == at_least


def test_recover_refuses_what_is_not_a_cut_mcap_bag(tmp_path: Path) -> None:
    for name, content in (("empty", b""), ("text", b"not an mcap file at all")):
        bag = tmp_path / name
        bag.mkdir()
        (bag / f"{name}.mcap").write_bytes(content)
        with pytest.raises(BagError, match="not an MCAP file"):
            recover_bag(bag)
    with pytest.raises(BagError, match="no such bag directory"):
        recover_bag(tmp_path / "missing")


def test_recover_resumes_after_being_interrupted_between_its_renames(tmp_path: Path) -> None:
    payloads = [serialize_message(odometry(i)) for i in range(20)]
    _flushed_bag(tmp_path / "bag", payloads, every=5)
    (tmp_path / "bag" / "bag.mcap").rename(tmp_path / "bag" / "bag.mcap.orig")
    recover_bag(tmp_path / "bag")
    assert raw_messages(tmp_path / "bag")["/odom"] == payloads
