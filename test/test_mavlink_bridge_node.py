"""The ``mavlink_bridge`` node as a real ROS 2 process: topics in, MAVLink bytes out (read by an
independent pymavlink endpoint), telemetry back as ``vehicle/odom``, services with the ACK."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import QuaternionStamped, WrenchStamped
from mavlink_endpoint import ScriptedAutopilot
from nav_msgs.msg import Odometry
from ros_harness import (
    NodeLauncher,
    RosClient,
    diagnostic_status,
    diagnostic_values,
    sensor_qos,
    wait_until,
)

from adaptive_smc.live.fly import free_loopback_port

pytestmark = [pytest.mark.ros, pytest.mark.mavlink]


@pytest.fixture
def bridge_and_vehicle(node_launcher: NodeLauncher):
    port = free_loopback_port()
    node = node_launcher.start("mavlink_bridge", "-p", f"connection.url:=udpin:127.0.0.1:{port}",
                               "-p", "connection.heartbeat_timeout_s:=1.0",
                               "-p", "ack_timeout_s:=0.3", params_file=None)
    node.wait_for_output("mavlink_bridge: udpin")
    vehicle = ScriptedAutopilot(f"udpout:127.0.0.1:{port}", system=3, component=1)
    vehicle.params["MPC_THR_HOVER"] = 0.5  # read at connect: 7.848 N at 0.5 → 15.696 N max
    vehicle.wait_for("HEARTBEAT", timeout_s=10.0)
    yield node, vehicle
    vehicle.close()


def _publish_command(client: RosClient, attitude_pub, wrench_pub, stamp_ns: int,
                     yaw_enu_rad: float, thrust_n: float) -> None:
    stamp = client.node.get_clock().now().to_msg()
    stamp.sec, stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    att = QuaternionStamped()
    att.header.stamp = stamp
    att.quaternion.w, att.quaternion.z = math.cos(yaw_enu_rad / 2), math.sin(yaw_enu_rad / 2)
    wrench = WrenchStamped()
    wrench.header.stamp = stamp
    wrench.wrench.force.z = thrust_n
    wrench_pub.publish(wrench)  # either order pairs
    attitude_pub.publish(att)


def test_commands_become_attitude_targets_and_telemetry_comes_back(bridge_and_vehicle,
                                                                   ros_client: RosClient):
    node, vehicle = bridge_and_vehicle
    odom_log = ros_client.subscribe(Odometry, "vehicle/odom", sensor_qos())
    state_log = ros_client.subscribe(DiagnosticStatus, "vehicle/state")
    attitude_pub = ros_client.publisher(QuaternionStamped, "cmd/attitude")
    wrench_pub = ros_client.publisher(WrenchStamped, "cmd/wrench")
    wait_until(lambda: node.alive() and ros_client.node.count_subscribers("cmd/wrench") > 0
               and ros_client.node.count_subscribers("cmd/attitude") > 0, 10.0,
               "the bridge's subscriptions")

    def targets_with_thrust(throttle: float) -> list:
        return [m for m in vehicle.messages("SET_ATTITUDE_TARGET")
                if abs(m.thrust - throttle) < 1e-6]

    for k in range(30):  # DDS matching may lose the first few
        _publish_command(ros_client, attitude_pub, wrench_pub, 1_000_000 + k, math.pi / 2, 9.0)
        time.sleep(0.02)
        if targets_with_thrust(9.0 / 15.696):
            break
    sp = wait_until(lambda: targets_with_thrust(9.0 / 15.696), 5.0, "the paired command")[-1]
    assert (sp.target_system, sp.target_component, sp.type_mask) == (3, 1, 7)
    assert sp.q == pytest.approx([1.0, 0.0, 0.0, 0.0], abs=1e-6)  # ENU north = NED yaw 0

    vehicle.send("attitude", 0, 0.0, 0.0, math.pi / 2, 0.0, 0.0, 0.0)  # facing east
    vehicle.send("local_position_ned", 0, 1.0, 2.0, -0.5, 0.0, 0.0, 0.0)
    odom = odom_log.wait_for(1, timeout_s=5.0)[-1]
    assert (odom.header.frame_id, odom.child_frame_id) == ("world", "base_link")
    p = odom.pose.pose.position
    assert (p.x, p.y, p.z) == pytest.approx((2.0, 1.0, 0.5))
    assert odom.pose.pose.orientation.w == pytest.approx(1.0, abs=1e-6)  # ENU yaw 0 = east
    state = wait_until(lambda: state_log.messages()[-1] if len(state_log) else None, 5.0,
                       "vehicle/state")
    assert {kv.key: kv.value for kv in state.values}["autopilot"] == "px4"


def test_services_answer_with_the_command_ack(bridge_and_vehicle, ros_client: RosClient):
    _, vehicle = bridge_and_vehicle
    vehicle.command_results[400] = 4
    answer = ros_client.trigger("/mavlink_bridge/arm", timeout_s=10.0)
    assert not answer.success and "FAILED (result 4)" in answer.message
    vehicle.command_results[400] = 0
    assert ros_client.trigger("/mavlink_bridge/arm").success
    assert ros_client.trigger("/mavlink_bridge/disarm").success
    time.sleep(1.0)  # the idle stream has run ≥ 1 s: PX4 OFFBOARD allowed
    answer = ros_client.trigger("/mavlink_bridge/start_offboard")
    assert answer.success, answer.message
    assert [m for m in vehicle.messages("COMMAND_LONG") if m.command == 176]


def test_commands_keep_flowing_while_a_service_waits_for_its_ack(bridge_and_vehicle,
                                                                ros_client: RosClient):
    _, vehicle = bridge_and_vehicle
    vehicle.command_results[400] = None  # the ARM command is never acknowledged
    attitude_pub = ros_client.publisher(QuaternionStamped, "cmd/attitude")
    wrench_pub = ros_client.publisher(WrenchStamped, "cmd/wrench")
    wait_until(lambda: ros_client.node.count_subscribers("cmd/wrench") > 0, 10.0,
               "the bridge's subscription")
    answers = []
    caller = threading.Thread(target=lambda: answers.append(
        ros_client.trigger("/mavlink_bridge/arm", timeout_s=10.0)))
    caller.start()
    start, k = time.monotonic(), 0
    while caller.is_alive() and time.monotonic() - start < 8.0:
        _publish_command(ros_client, attitude_pub, wrench_pub, 5_000_000 + k, 0.0,
                         4.0 + 0.01 * (k % 500))
        k += 1
        time.sleep(0.02)
    caller.join()
    assert answers and not answers[0].success and "no COMMAND_ACK" in answers[0].message
    forwarded = [t for t, m in vehicle.received["SET_ATTITUDE_TARGET"]
                 if start < t and m.thrust > 0.2]
    gaps = np.diff(forwarded)
    assert len(forwarded) > 30 and gaps.max() < 0.15, f"longest gap {gaps.max():.3f} s"


def test_heartbeat_loss_is_a_diagnostics_error_and_the_node_keeps_running(
        bridge_and_vehicle, ros_client: RosClient):
    node, vehicle = bridge_and_vehicle
    diag = ros_client.subscribe(DiagnosticArray, "/diagnostics")

    def bridge_level() -> int | None:
        for msg in reversed(diag.messages()):
            status = diagnostic_status(msg, "mavlink_bridge")
            if status is not None:
                return int.from_bytes(status.level, "little") if isinstance(
                    status.level, bytes) else int(status.level)
        return None

    wait_until(lambda: bridge_level() == 0, 10.0, "an OK diagnostics status")
    vehicle.heartbeats = False
    wait_until(lambda: bridge_level() == 2, 10.0, "ERROR after the heartbeat stopped")
    status = next(diagnostic_status(m, "mavlink_bridge") for m in reversed(diag.messages())
                  if diagnostic_status(m, "mavlink_bridge") is not None)
    assert "link lost" in status.message
    assert int(diagnostic_values(status)["heartbeats_lost"]) == 1
    vehicle.heartbeats = True
    wait_until(lambda: bridge_level() == 0, 15.0, "OK again once the heartbeat is back")
    assert node.alive()


def _hover_odometry(client: RosClient) -> Odometry:
    msg = Odometry()
    msg.header.stamp = client.node.get_clock().now().to_msg()
    msg.header.frame_id, msg.child_frame_id = "world", "base_link"
    msg.pose.pose.position.z = 0.25
    msg.pose.pose.orientation.w = 1.0
    return msg


def test_controller_engaged_by_the_bridges_vehicle_state(bridge_and_vehicle, node_launcher,
                                                         ros_client: RosClient):
    """Controller + bridge + (scripted) autopilot: no commands while the vehicle is disarmed;
    once it reports armed in OFFBOARD the controller starts — at reference time 0."""
    from geometry_msgs.msg import PoseStamped

    _, vehicle = bridge_and_vehicle
    controller = node_launcher.start_controller(
        "-p", "engage.vehicle_state_topic:=vehicle/state", "-p", "odom_timeout_s:=0.5",
        sim=False)
    controller.wait_for_output("controller: formulation")
    odom_pub = ros_client.publisher(Odometry, "odom", sensor_qos(10))
    commands = ros_client.subscribe(WrenchStamped, "cmd/wrench", 1000)
    references = ros_client.subscribe(PoseStamped, "controller/reference", 1000)
    running = threading.Event()
    running.set()

    def feed() -> None:
        while running.is_set():
            odom_pub.publish(_hover_odometry(ros_client))
            time.sleep(0.02)
    feeder = threading.Thread(target=feed, daemon=True)
    feeder.start()
    try:
        time.sleep(3.0)  # odometry flows, the vehicle is disarmed
        assert len(commands) == 0, "commands while the vehicle is not engaged"
        assert all(m.thrust == 0.0 for m in vehicle.messages("SET_ATTITUDE_TARGET"))  # idle
        vehicle.custom_mode, vehicle.base_mode = 6 << 16, 129  # OFFBOARD, armed
        first = commands.wait_for(1, timeout_s=10.0)[0]
        assert first.wrench.force.z > 0.0
        ref = references.wait_for(1, timeout_s=5.0)[0]
        assert ref.pose.position.z == pytest.approx(0.25, abs=1e-6)  # periodic dip at t = 0
        wait_until(lambda: any(m.thrust > 0.2 for m in vehicle.messages("SET_ATTITUDE_TARGET")),
                   5.0, "the controller's commands reaching the autopilot")
        vehicle.base_mode = 1  # disarmed: commands stop
        time.sleep(1.5)
        n = len(commands)
        time.sleep(0.5)
        assert len(commands) == n
    finally:
        running.clear()
        feeder.join(timeout=2.0)


def test_mixed_severity_statustext_does_not_deafen_the_node(bridge_and_vehicle,
                                                            ros_client: RosClient):
    """Real ArduCopter boots with texts of changing severity; rclpy raised "Logger severity
    cannot be changed between calls" on the second one and the bridge heard nothing more."""
    node, vehicle = bridge_and_vehicle
    odom_log = ros_client.subscribe(Odometry, "vehicle/odom", sensor_qos())
    for severity in (6, 6, 4, 3, 6, 2, 7, 5):
        vehicle.send("statustext", severity, f"boot text at severity {severity}".encode())
        time.sleep(0.05)
    node.wait_for_output("boot text at severity 2")  # logged: the handler did not raise
    deadline = time.monotonic() + 20.0  # telemetry until it arrives (DDS matching under load)
    while not len(odom_log) and time.monotonic() < deadline:
        vehicle.send("attitude", 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        vehicle.send("local_position_ned", 0, 1.0, 2.0, -0.5, 0.0, 0.0, 0.0)
        time.sleep(0.05)
    assert len(odom_log), "the bridge no longer hears the vehicle after the boot texts"
    assert node.alive()


def test_timesync_in_diagnostics_and_vehicle_odom_stamped_from_the_autopilots_time(
        node_launcher: NodeLauncher, ros_client: RosClient):
    """The node answers in its ROS clock and, once converged, stamps ``vehicle/odom`` with the
    vehicle's sample time mapped into ROS time (docs/timesync.md)."""
    port = free_loopback_port()
    max_rtt_s = 0.02
    # An exchange cannot tell its two legs apart, so each accepted offset sample is right to
    # within half its round trip, at most max_rtt_s / 2; so is the filtered offset. Our fake
    # vehicle answers from a thread of this (busy) process, so its forward leg can be
    # milliseconds longer than the return: 3.16 and 3.47 ms off in two loaded runs, with mean
    # round trips of 0.45 ms (the filter remembers older, slower exchanges).
    offset_bound_s = max_rtt_s / 2
    node = node_launcher.start("mavlink_bridge", "-p", f"connection.url:=udpin:127.0.0.1:{port}",
                               "-p", "timesync.rate_hz:=50.0",
                               "-p", "timesync.convergence_samples:=30",
                               "-p", f"timesync.max_rtt_s:={max_rtt_s}", params_file=None)
    node.wait_for_output("mavlink_bridge: udpin")
    boot_offset_ns = 1000 * 10**9 - time.time_ns()  # the vehicle's boot clock reads 1000 s
    vehicle = ScriptedAutopilot(f"udpout:127.0.0.1:{port}", system=3, component=1)
    vehicle.timesync_clock_ns = lambda: time.time_ns() + boot_offset_ns
    diag = ros_client.subscribe(DiagnosticArray, "/diagnostics")
    odom_log = ros_client.subscribe(Odometry, "vehicle/odom", sensor_qos())
    try:
        def values() -> dict[str, str]:
            for msg in reversed(diag.messages()):
                status = diagnostic_status(msg, "mavlink_bridge")
                if status is not None:
                    return diagnostic_values(status)
            return {}

        wait_until(lambda: values().get("timesync.converged") == "True", 15.0,
                   "TIMESYNC converged in /diagnostics")
        v = values()
        rtt_s = float(v["timesync.rtt_mean_ms"]) / 1e3
        assert abs(float(v["timesync.offset_s"]) + boot_offset_ns / 1e9) < offset_bound_s, v
        assert v["vehicle_odom.stamp"] == "autopilot time"
        assert rtt_s < max_rtt_s and int(v["timesync.accepted"]) >= 30
        vehicle.send("attitude", 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        time.sleep(0.05)
        sample_ns = time.time_ns() - 40_000_000  # 40 ms before it is sent
        vehicle.send("local_position_ned", (sample_ns + boot_offset_ns) // 1_000_000,
                     0.0, 0.0, -1.0, 0.0, 0.0, 0.0)
        odom = odom_log.wait_for(1, timeout_s=5.0)[-1]
        stamp_ns = odom.header.stamp.sec * 10**9 + odom.header.stamp.nanosec
        # mapped by the offset (to within its bound, plus time_boot_ms's 1 ms): not the receipt
        # time, 40 ms later
        assert abs(stamp_ns - sample_ns) < (offset_bound_s + 0.001) * 1e9
    finally:
        vehicle.close()
