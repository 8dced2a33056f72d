"""The MAVLink bridge core over real sockets, read by an independent pymavlink endpoint.

Every test runs the bridge (adaptive_smc.mavlink.bridge) on 127.0.0.1 against
:class:`mavlink_endpoint.ScriptedAutopilot` — plain pymavlink — and judges the bytes it sends.
"""

from __future__ import annotations

import dataclasses
import math
import random
import socket
import threading
import time

import numpy as np
import pytest
from mavlink_endpoint import (
    MAV_AUTOPILOT_ARDUPILOTMEGA,
    ScriptedAutopilot,
)

from adaptive_smc.live.fly import free_loopback_port
from adaptive_smc.mavlink.bridge import MavlinkBridge
from adaptive_smc.mavlink.bridge.config import (
    BridgeConfig,
    ConnectionParams,
    SetpointParams,
    SigningParams,
    TelemetryParams,
    ThrustParams,
)
from adaptive_smc.mavlink.bridge.mocap import MocapSample
from adaptive_smc.mavlink.link import signing_key

pytestmark = pytest.mark.mavlink

QUIET = TelemetryParams(attitude_rate_hz=0.0, local_position_rate_hz=0.0, sys_status_rate_hz=0.0,
                        extended_sys_state_rate_hz=0.0)
FIXED_THRUST = ThrustParams(hover_throttle=0.436, max_thrust_n=18.0)
"""The double's propulsion, configured (not read from the vehicle)."""


def _config(url: str, **changes) -> BridgeConfig:
    base = BridgeConfig(connection=ConnectionParams(url=url, heartbeat_timeout_s=1.0,
                                                    reconnect_min_s=0.1, reconnect_max_s=0.4),
                        telemetry=QUIET, ack_timeout_s=0.3, thrust=FIXED_THRUST)
    return dataclasses.replace(base, **changes)


@pytest.fixture
def pair(request):
    """(bridge, scripted autopilot) on a fresh UDP port; kwargs via indirect parametrize."""
    options = getattr(request, "param", {})
    port = free_loopback_port()
    bridge = MavlinkBridge(_config(f"udpin:127.0.0.1:{port}", **options.get("config", {})))
    bridge.start()
    vehicle = ScriptedAutopilot(f"udpout:127.0.0.1:{port}", **options.get("vehicle", {}))
    assert bridge.wait_for_vehicle(5.0), "the bridge never heard the vehicle's HEARTBEAT"
    yield bridge, vehicle
    bridge.stop()
    vehicle.close()


def _command(bridge: MavlinkBridge, stamp_ns: int, yaw_enu_rad: float, thrust_n: float) -> None:
    bridge.submit_attitude(stamp_ns, (math.cos(yaw_enu_rad / 2), 0.0, 0.0,
                                      math.sin(yaw_enu_rad / 2)))
    bridge.submit_thrust(stamp_ns, thrust_n)


def _last_setpoint_after(vehicle: ScriptedAutopilot, t_s: float, timeout_s: float = 2.0,
                         where=lambda msg: True):
    """The newest SET_ATTITUDE_TARGET received after ``t_s`` (and, if given, ``where`` it holds)
    — take ``t_s`` *after* submitting a command: the stream then only re-sends that command (an
    idle setpoint could slip in between a time taken before the command and its submission).
    Times are the vehicle thread's receipt times: under load an idle setpoint sent before the
    command can still be read after ``t_s``; ``where`` picks the command's own setpoints."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        late = [m for t, m in vehicle.received["SET_ATTITUDE_TARGET"] if t > t_s and where(m)]
        if late:
            return late[-1]
        time.sleep(0.01)
    raise AssertionError("no SET_ATTITUDE_TARGET after the command")


@pytest.mark.parametrize("pair", [{"vehicle": {"system": 42, "component": 7}}], indirect=True)
def test_heartbeat_identity_and_target_from_the_vehicles_heartbeat(pair):
    bridge, vehicle = pair
    beats = vehicle.wait_for("HEARTBEAT", 2, timeout_s=3.0)
    assert all(b.type == 18 and b.autopilot == 8 for b in beats)  # onboard controller
    times = [t for t, _ in vehicle.received["HEARTBEAT"]]
    assert 0.8 < times[1] - times[0] < 1.2
    sp = vehicle.wait_for("SET_ATTITUDE_TARGET")[-1]
    assert (sp.target_system, sp.target_component) == (42, 7)  # component from the heartbeat
    assert bridge.status().autopilot == "px4"


def test_setpoint_frames_thrust_and_type_mask(pair):
    bridge, vehicle = pair
    _command(bridge, 1_000, math.pi / 2, 7.848)  # facing north in ENU = yaw 0 in NED
    sp = _last_setpoint_after(vehicle, time.monotonic())
    assert sp.type_mask == 7  # the three rate bits together; never THROTTLE_IGNORE (64)
    assert np.allclose(sp.q, [1.0, 0.0, 0.0, 0.0], atol=1e-6)
    assert abs(np.linalg.norm(sp.q) - 1.0) < 1e-6
    assert sp.thrust == pytest.approx(7.848 / 18.0, abs=1e-6)  # default linear model, 18 N
    _command(bridge, 2_000, 0.0, 18.0 * 1.5)  # facing east (ENU 0) = NED yaw +90°; too much
    sp = _last_setpoint_after(vehicle, time.monotonic())
    yaw_ned = math.atan2(2 * (sp.q[0] * sp.q[3] + sp.q[1] * sp.q[2]),
                         1 - 2 * (sp.q[2] ** 2 + sp.q[3] ** 2))
    assert yaw_ned == pytest.approx(math.pi / 2, abs=1e-6)
    assert sp.thrust == 1.0
    assert bridge.status().throttle_clipped_high == 1  # clipped, and counted


def test_stream_keeps_the_rate_and_stops_when_commands_go_stale(pair):
    bridge, vehicle = pair
    vehicle.base_mode = 129  # armed (a disarmed vehicle gets the idle stream instead)
    start = time.monotonic()
    for k in range(20):  # 20 Hz controller, for 1 s
        _command(bridge, 10_000 + k, 0.3, 8.0)
        time.sleep(0.05)
    end = time.monotonic()
    during = [t for t, _ in vehicle.received["SET_ATTITUDE_TARGET"] if start < t < end]
    assert len(during) / (end - start) > 90.0  # ≥ the 100 Hz stream, not the 20 Hz input
    time.sleep(0.5)  # > command_timeout_s (0.2 s)
    assert bridge.status().stream == "stale (stopped)"
    n = len(vehicle.received["SET_ATTITUDE_TARGET"])
    time.sleep(0.3)
    assert len(vehicle.received["SET_ATTITUDE_TARGET"]) == n  # the stream stopped
    assert bridge.status().counters.stale_events == 1


@pytest.mark.parametrize("pair", [{"config": {"setpoint": SetpointParams(stale_action="hold")}}],
                         indirect=True)
def test_stale_hold_streams_level_at_hover_throttle(pair):
    bridge, vehicle = pair
    vehicle.base_mode = 129
    time.sleep(0.3)
    _command(bridge, 5, 0.0, 12.0)
    time.sleep(0.5)
    t = time.monotonic()
    sp = _last_setpoint_after(vehicle, t)
    assert sp.thrust == pytest.approx(0.436, abs=1e-6)
    roll = math.atan2(2 * (sp.q[0] * sp.q[1] + sp.q[2] * sp.q[3]),
                      1 - 2 * (sp.q[1] ** 2 + sp.q[2] ** 2))
    assert roll == pytest.approx(0.0, abs=1e-6)
    assert bridge.status().stream == "stale (hold)"


def test_idle_stream_before_any_command_and_again_once_disarmed(pair):
    bridge, vehicle = pair
    sps = vehicle.wait_for("SET_ATTITUDE_TARGET", 20)
    assert all(sp.thrust == 0.0 and sp.type_mask == 7 for sp in sps)
    vehicle.base_mode = 129
    time.sleep(0.3)
    _command(bridge, 9, 0.0, 9.0)
    time.sleep(0.5)
    assert bridge.status().stream == "stale (stopped)"
    vehicle.base_mode = 1  # the flight ended: disarmed
    time.sleep(0.5)
    t = time.monotonic()
    assert bridge.status().stream == "idle"
    assert _last_setpoint_after(vehicle, t).thrust == 0.0


def test_unpaired_and_non_finite_commands_are_counted_not_sent(pair):
    bridge, vehicle = pair
    bridge.submit_attitude(100, (1.0, 0.0, 0.0, 0.0))
    bridge.submit_thrust(200, 8.0)  # another stamp: no pair
    _command(bridge, 300, math.nan, 8.0)
    status = bridge.status()
    assert status.unpaired >= 1 and status.counters.commands_rejected == 1
    assert all(sp.thrust == 0.0 for sp in vehicle.messages("SET_ATTITUDE_TARGET"))


def test_arm_disarm_surface_the_command_ack(pair):
    bridge, vehicle = pair
    vehicle.command_results[400] = 4  # MAV_RESULT_FAILED, as ArduPilot before its EKF is ready
    vehicle.send("statustext", 3, b"PreArm: Need Alt Estimate")
    time.sleep(0.1)
    ok, message = bridge.commands.arm()
    assert not ok and "FAILED (result 4)" in message and "Need Alt Estimate" in message
    vehicle.command_results[400] = 0
    assert bridge.commands.arm() == (True, "arm: ACCEPTED")
    arm = vehicle.messages("COMMAND_LONG")[-1]
    assert (arm.command, arm.param1, arm.target_system, arm.target_component) == (400, 1, 1, 1)
    assert bridge.commands.disarm()[0]
    assert vehicle.messages("COMMAND_LONG")[-1].param1 == 0


def test_px4_offboard_only_after_one_second_of_stream(pair):
    bridge, vehicle = pair
    ok, message = bridge.commands.start_offboard()
    if not ok:  # the idle stream began < 1 s ago
        assert "stream" in message
        time.sleep(1.05)
        ok, message = bridge.commands.start_offboard()
    assert ok, message
    mode = [m for m in vehicle.messages("COMMAND_LONG") if m.command == 176][-1]
    assert (mode.param1, mode.param2, mode.param3) == (1, 6, 0)  # custom, OFFBOARD main mode


@pytest.mark.parametrize("pair", [{"vehicle": {"autopilot": MAV_AUTOPILOT_ARDUPILOTMEGA}}],
                         indirect=True)
def test_ardupilot_offboard_refused_while_guid_options_reads_thrust_as_climb_rate(pair):
    bridge, vehicle = pair
    vehicle.params["GUID_OPTIONS"] = 0.0
    ok, message = bridge.commands.start_offboard()
    assert not ok and "GUID_OPTIONS" in message and "climb rate" in message
    assert not [m for m in vehicle.messages("COMMAND_LONG") if m.command == 176]
    vehicle.params["GUID_OPTIONS"] = 8.0
    ok, message = bridge.commands.start_offboard()
    assert ok, message
    mode = [m for m in vehicle.messages("COMMAND_LONG") if m.command == 176][-1]
    assert (mode.param1, mode.param2) == (1, 20)  # GUIDED_NOGPS


@pytest.mark.parametrize("pair", [{"vehicle": {"autopilot": MAV_AUTOPILOT_ARDUPILOTMEGA},
                                   "config": {"ardupilot_set_guid_options": True}}],
                         indirect=True)
def test_ardupilot_guid_options_set_when_allowed(pair):
    bridge, vehicle = pair
    vehicle.params["GUID_OPTIONS"] = 1.0
    ok, message = bridge.commands.start_offboard()
    assert ok, message
    sets = vehicle.messages("PARAM_SET")
    assert sets and sets[-1].param_id == "GUID_OPTIONS" and sets[-1].param_value == 9.0


def test_mocap_forwarded_as_odometry_in_ned_frd(pair):
    bridge, vehicle = pair
    q_yaw90 = (math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4))
    bridge.submit_mocap(MocapSample(123_456_789, (1.0, 2.0, 3.0), q_yaw90, (0.5, 0.0, 0.1),
                                    (0.0, 0.0, 0.2)))
    odo = vehicle.wait_for("ODOMETRY")[-1]
    assert (odo.frame_id, odo.child_frame_id, odo.estimator_type) == (20, 12, 2)
    assert (odo.x, odo.y, odo.z) == pytest.approx((2.0, 1.0, -3.0))
    assert np.allclose(odo.q, [1.0, 0.0, 0.0, 0.0], atol=1e-6)  # facing north
    assert (odo.vx, odo.vy, odo.vz) == pytest.approx((0.5, 0.0, -0.1))
    assert odo.yawspeed == pytest.approx(-0.2)
    assert math.isnan(odo.pose_covariance[0]) and odo.time_usec == 123_456
    for k in range(10):  # far above mocap.rate_hz: decimated
        bridge.submit_mocap(MocapSample(200_000_000 + k, (0.0, 0.0, 1.0), q_yaw90,
                                        (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
    assert bridge.status().counters.mocap_decimated >= 9


def test_telemetry_becomes_enu_flu_odometry():
    port = free_loopback_port()
    received = []
    bridge = MavlinkBridge(_config(f"udpin:127.0.0.1:{port}"), on_odometry=received.append)
    bridge.start()
    vehicle = ScriptedAutopilot(f"udpout:127.0.0.1:{port}")
    try:
        assert bridge.wait_for_vehicle(5.0)
        vehicle.send("attitude", 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5)  # facing north, yawing right
        time.sleep(0.1)
        vehicle.send("local_position_ned", 0, 1.0, 2.0, -3.0, 1.0, 0.0, 0.0)  # moving north
        deadline = time.monotonic() + 2.0
        while not received and time.monotonic() < deadline:
            time.sleep(0.01)
        odom = received[-1]
        assert odom.position_m == pytest.approx((2.0, 1.0, 3.0))
        assert odom.orientation_wxyz == pytest.approx((math.cos(math.pi / 4), 0, 0,
                                                       math.sin(math.pi / 4)))
        assert odom.velocity_body_mps == pytest.approx((1.0, 0.0, 0.0), abs=1e-9)  # forward
        assert odom.angular_velocity_body_radps == pytest.approx((0.0, 0.0, -0.5))
    finally:
        bridge.stop()
        vehicle.close()


def test_message_intervals_requested_and_refusals_reported():
    port = free_loopback_port()
    config = dataclasses.replace(_config(f"udpin:127.0.0.1:{port}"),
                                 telemetry=TelemetryParams(attitude_rate_hz=50.0,
                                                           local_position_rate_hz=25.0,
                                                           sys_status_rate_hz=0.0))
    bridge = MavlinkBridge(config)
    bridge.start()
    vehicle = ScriptedAutopilot(f"udpout:127.0.0.1:{port}")
    vehicle.command_results[511] = 2  # refuses, as ArduPilot does for some messages
    try:
        commands = vehicle.wait_for("COMMAND_LONG", 2)
        asked = {(c.param1, c.param2) for c in commands if c.command == 511}
        assert {(30.0, 20000.0), (32.0, 40000.0)} <= asked
        time.sleep(1.5)  # retries of the refused ones are not needed: DENIED is an answer
        refused = bridge.status().refused_intervals
        assert refused.get("ATTITUDE", "").startswith("DENIED (result 2)")
    finally:
        bridge.stop()
        vehicle.close()


def test_heartbeat_loss_reported_and_link_reopened_then_recovered(pair):
    bridge, vehicle = pair
    vehicle.heartbeats = False
    time.sleep(1.5)  # heartbeat_timeout_s = 1 s
    status = bridge.status()
    assert status.link == "lost" and status.counters.heartbeats_lost == 1
    time.sleep(0.6)
    assert bridge.link.counters.reopened >= 2  # back-off 0.1, 0.2, 0.4 s
    vehicle.heartbeats = True
    deadline = time.monotonic() + 3.0
    while bridge.status().link != "up" and time.monotonic() < deadline:
        time.sleep(0.05)
    assert bridge.status().link == "up"


def test_tcp_link_reconnects_after_the_server_restarts():
    port = free_loopback_port(socket.SOCK_STREAM)
    server = ScriptedAutopilot(f"tcpin:127.0.0.1:{port}")
    bridge = MavlinkBridge(_config(f"tcp:127.0.0.1:{port}"))
    bridge.start()
    try:
        assert bridge.wait_for_vehicle(5.0)
        server.wait_for("HEARTBEAT")
        server.close()
        time.sleep(1.5)
        assert bridge.status().link == "lost"
        server = ScriptedAutopilot(f"tcpin:127.0.0.1:{port}")
        server.wait_for("HEARTBEAT", timeout_s=6.0)  # the bridge came back by itself
        deadline = time.monotonic() + 3.0
        while bridge.status().link != "up" and time.monotonic() < deadline:
            time.sleep(0.05)
        assert bridge.status().link == "up"
    finally:
        bridge.stop()
        server.close()


def test_other_systems_ignored_and_counted(pair):
    bridge, _ = pair
    port = bridge.config.connection.url.rsplit(":", 1)[1]
    stranger = ScriptedAutopilot(f"udpout:127.0.0.1:{port}", system=99)
    try:
        stranger.send("command_ack", 400, 0)
        time.sleep(0.5)
        assert bridge.status().link_counters.other_system >= 1
        assert bridge.status().target == (1, 1)
    finally:
        stranger.close()


KEY = signing_key("correct horse battery staple")


@pytest.mark.parametrize("vehicle_key,accepted", [(KEY, True), (None, False),
                                                  (signing_key("wrong"), False)])
def test_signing_accepts_only_correctly_signed_messages(vehicle_key, accepted):
    port = free_loopback_port()
    config = _config(f"udpin:127.0.0.1:{port}",
                     signing=SigningParams(key="correct horse battery staple"))
    bridge = MavlinkBridge(config)
    bridge.start()
    vehicle = ScriptedAutopilot(f"udpout:127.0.0.1:{port}", key=vehicle_key)
    try:
        assert bridge.wait_for_vehicle(2.0) is accepted
        if accepted:  # and what the bridge sends is signed with the key
            vehicle.wait_for("SET_ATTITUDE_TARGET")
            assert vehicle.conn.mav.signing.goodsig_count > 0
        else:
            assert bridge.status().link_counters.signature_rejected >= 5
        assert "correct horse" not in repr(bridge.config.signing_config())
    finally:
        bridge.stop()
        vehicle.close()


def test_fuzzed_bytes_are_counted_and_the_link_survives(pair):
    bridge, vehicle = pair
    port = int(bridge.config.connection.url.rsplit(":", 1)[1])
    rng = random.Random(4)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for _ in range(300):
            junk = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300)))
            if rng.random() < 0.3:  # a valid-looking MAVLink 2 header in front
                junk = b"\xfd" + bytes([rng.randrange(256)]) + b"\x00\x00" + junk
            s.sendto(junk, ("127.0.0.1", port))
    time.sleep(0.5)
    status = bridge.status()
    assert status.link_counters.bad_data > 100
    assert status.link == "up" and status.target == (1, 1)
    _command(bridge, 77, 0.0, 8.0)
    assert _last_setpoint_after(vehicle, time.monotonic()).thrust > 0.0


@pytest.mark.parametrize("pair", [{"config": {"setpoint": SetpointParams(mode="body_rate")}}],
                         indirect=True)
def test_body_rate_mode_sends_all_three_rates_from_the_attitude_error(pair):
    bridge, vehicle = pair
    _command(bridge, 1, math.pi / 2, 8.0)  # no ATTITUDE yet: refused and counted
    assert bridge.status().counters.commands_rejected == 1
    vehicle.send("attitude", 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # level, facing north (NED 0)
    # until the bridge has it (a fixed 0.2 s was too short under load in a clean-clone CI run:
    # the command was refused for want of an ATTITUDE and the idle setpoint came back)
    deadline = time.monotonic() + 5.0
    while bridge.telemetry.attitude_enu_flu_wxyz is None and time.monotonic() < deadline:
        time.sleep(0.01)
    roll = 0.1  # the reference: roll right-wing-down 0.1 rad (FLU), facing north
    q = (math.cos(math.pi / 4) * math.cos(roll / 2), math.cos(math.pi / 4) * math.sin(roll / 2),
         math.sin(math.pi / 4) * math.sin(roll / 2), math.sin(math.pi / 4) * math.cos(roll / 2))
    bridge.submit_attitude(2, q)
    bridge.submit_thrust(2, 8.0)
    assert bridge.status().counters.commands_rejected == 1, bridge.status()  # this one taken
    sp = _last_setpoint_after(vehicle, time.monotonic(), where=lambda m: m.thrust > 0.0)
    assert sp.type_mask == 128  # ATTITUDE_IGNORE only: the three rates are used together
    assert sp.body_roll_rate == pytest.approx(6.5 * roll, rel=0.05)  # FLU x = FRD x
    assert abs(sp.body_pitch_rate) < 1e-3 and abs(sp.body_yaw_rate) < 1e-3
    assert sp.q == pytest.approx([1.0, 0.0, 0.0, 0.0])  # a unit quaternion even when ignored


def test_component_heartbeats_never_become_the_target():
    """A camera of the vehicle (MAV_TYPE_CAMERA, the autopilot's MAV_AUTOPILOT, component 100)
    heard first must not be taken for the autopilot."""
    from pymavlink import mavutil

    port = free_loopback_port()
    bridge = MavlinkBridge(_config(f"udpin:127.0.0.1:{port}"))
    bridge.start()
    camera = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=1,
                                        source_component=100)
    try:
        for _ in range(5):
            camera.mav.heartbeat_send(30, 12, 0, 0, 4)
            time.sleep(0.05)
        assert not bridge.wait_for_vehicle(0.3)
        vehicle = ScriptedAutopilot(f"udpout:127.0.0.1:{port}")
        try:
            assert bridge.wait_for_vehicle(3.0) and bridge.status().target == (1, 1)
        finally:
            vehicle.close()
    finally:
        camera.close()
        bridge.stop()


# --- robustness, hover throttle and the engagement sequence (issue: real SITL) ----------------

ARDUCOPTER_STABILIZE, ARDUCOPTER_GUIDED_NOGPS = 0, 20


def _reactive(vehicle: ScriptedAutopilot) -> list[tuple[int, int]]:
    """Make the scripted vehicle obey DO_SET_MODE and ARM/DISARM; returns the (custom_mode,
    armed) it was in whenever ARM was accepted."""
    armed_in: list[tuple[int, int]] = []

    def on_command(msg) -> None:
        if msg.command == 176:
            px4 = vehicle.autopilot != MAV_AUTOPILOT_ARDUPILOTMEGA
            vehicle.custom_mode = (int(msg.param2) << 16 | int(msg.param3) << 24 if px4
                                   else int(msg.param2))
        elif msg.command == 400:
            if msg.param1 == 1.0:
                armed_in.append((vehicle.custom_mode, 1))
            vehicle.base_mode = 129 if msg.param1 == 1.0 else 1
    vehicle.on_command = on_command
    return armed_in


def _wait_state(bridge: MavlinkBridge, state: str, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if bridge.status().engagement == state:
            return
        time.sleep(0.02)
    raise AssertionError(f"engagement {bridge.status().engagement!r} "
                         f"({bridge.status().engagement_reason}), not {state!r}")


def test_an_exception_in_a_message_handler_does_not_stop_the_receiving_thread():
    """On SITL the node's STATUSTEXT logger raised on the second text and the receive thread
    died: the bridge heard nothing more while the node stayed up."""
    port = free_loopback_port()
    odometry, errors = [], []

    def failing_statustext(_severity: int, _text: str) -> None:
        raise ValueError("Logger severity cannot be changed between calls.")
    bridge = MavlinkBridge(_config(f"udpin:127.0.0.1:{port}"), on_odometry=odometry.append,
                           on_statustext=failing_statustext, on_error=errors.append)
    bridge.start()
    vehicle = ScriptedAutopilot(f"udpout:127.0.0.1:{port}")
    try:
        assert bridge.wait_for_vehicle(5.0)
        for severity in (6, 4, 3, 6, 2):
            vehicle.send("statustext", severity, b"PreArm: something")
        time.sleep(0.3)
        vehicle.send("attitude", 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        vehicle.send("local_position_ned", 0, 1.0, 2.0, -0.5, 0.0, 0.0, 0.0)
        deadline = time.monotonic() + 3.0
        while not odometry and time.monotonic() < deadline:
            time.sleep(0.02)
        assert odometry, "the receiving thread stopped after a handler's exception"
        status = bridge.status()
        assert bridge.counters.handler_errors == 5
        assert any("STATUSTEXT" in p for p in status.problems)
        assert len(errors) == 1 and "ValueError" in errors[0]  # rate-limited report
    finally:
        bridge.stop()
        vehicle.close()


def test_hover_throttle_read_from_the_vehicle_and_a_configured_one_far_off_reported():
    port = free_loopback_port()
    reports: list[str] = []
    config = _config(f"udpin:127.0.0.1:{port}", thrust=ThrustParams())  # 0 = read it
    bridge = MavlinkBridge(config, on_error=reports.append)
    vehicle = ScriptedAutopilot(f"udpout:127.0.0.1:{port}")
    vehicle.params["MPC_THR_HOVER"] = 0.49
    bridge.start()
    try:
        assert bridge.wait_for_vehicle(5.0)
        deadline = time.monotonic() + 5.0
        while bridge.status().hover_throttle is None and time.monotonic() < deadline:
            time.sleep(0.02)
        assert bridge.status().hover_throttle == pytest.approx(0.49, abs=1e-6)
        _command(bridge, 1_000, 0.0, 7.848)  # the model weight hovers at the vehicle's 0.49
        assert _last_setpoint_after(vehicle, time.monotonic()).thrust == pytest.approx(0.49,
                                                                                      abs=1e-6)
    finally:
        bridge.stop()
    port = free_loopback_port()
    vehicle.close()
    vehicle = ScriptedAutopilot(f"udpout:127.0.0.1:{port}")
    vehicle.params["MPC_THR_HOVER"] = 0.49
    bridge = MavlinkBridge(_config(f"udpin:127.0.0.1:{port}",
                                   thrust=ThrustParams(hover_throttle=0.6)),
                           on_error=reports.append)
    bridge.start()
    try:
        assert bridge.wait_for_vehicle(5.0)
        deadline = time.monotonic() + 5.0
        while not any("off the vehicle" in r for r in reports) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert any("thrust.hover_throttle 0.600 is 22 % off the vehicle's MPC_THR_HOVER 0.490"
                   in r for r in reports), reports
        assert bridge.status().hover_throttle == pytest.approx(0.6)  # the YAML's value wins
    finally:
        bridge.stop()
        vehicle.close()


@pytest.mark.parametrize("pair", [{
    "config": {"autopilot": "ardupilot", "auto_engage": True, "ardupilot_set_guid_options": True,
               "auto_retry_s": 0.1, "controller_state_topic": ""},
    "vehicle": {"autopilot": MAV_AUTOPILOT_ARDUPILOTMEGA}}], indirect=True)
def test_auto_engage_never_arms_after_the_autopilot_fell_back_to_stabilize(pair):
    """ArduCopter SITL: ~1 s after GUIDED_NOGPS was accepted it went back to STABILIZE; the
    old sequence kept retrying ARM and armed the vehicle in STABILIZE."""
    bridge, vehicle = pair
    vehicle.params["GUID_OPTIONS"] = 0
    armed_in = _reactive(vehicle)
    reset_done = []

    def fall_back_once() -> None:  # the mode switch read at "ArduPilot Ready"
        while not reset_done:
            if vehicle.custom_mode == ARDUCOPTER_GUIDED_NOGPS:
                time.sleep(0.25)
                vehicle.custom_mode = ARDUCOPTER_STABILIZE
                reset_done.append(True)
            time.sleep(0.01)
    threading.Thread(target=fall_back_once, daemon=True).start()
    _wait_state(bridge, "engaged", 15.0)
    assert armed_in == [(ARDUCOPTER_GUIDED_NOGPS, 1)]
    sets = [m for m in vehicle.messages("COMMAND_LONG") if m.command == 176]
    assert len(sets) >= 2  # requested again after the fall-back
    assert bridge.status().engaged


@pytest.mark.parametrize("pair", [{"config": {"auto_engage": True, "auto_retry_s": 0.1}}],
                         indirect=True)
def test_auto_engage_waits_for_the_controllers_fresh_odometry_before_arming(pair):
    """SITL: the bridge armed as soon as the autopilot accepted — before vehicle/odom flowed —
    and ArduCopter disarmed the idle vehicle 10 s later."""
    bridge, vehicle = pair
    armed_in = _reactive(vehicle)
    time.sleep(2.0)
    assert armed_in == [] and bridge.status().engagement == "waiting_controller"
    assert "no fresh odometry" in bridge.status().engagement_reason
    for _ in range(30):
        bridge.set_controller_ready(True)
        time.sleep(0.1)
        if bridge.status().engaged:
            break
    _wait_state(bridge, "engaged", 10.0)
    assert armed_in == [(6 << 16, 1)]  # PX4 OFFBOARD


@pytest.mark.parametrize("pair", [{"config": {"auto_engage": True, "auto_retry_s": 0.1,
                                              "controller_state_topic": ""}}], indirect=True)
def test_pilot_override_after_the_hand_over_stops_control_for_good(pair):
    bridge, vehicle = pair
    _reactive(vehicle)
    _wait_state(bridge, "engaged", 10.0)
    _command(bridge, 5_000, 0.0, 8.0)
    vehicle.custom_mode = 3 << 16  # the pilot takes POSCTL
    _wait_state(bridge, "overridden", 5.0)
    time.sleep(0.2)
    n = len(vehicle.received["SET_ATTITUDE_TARGET"])
    vehicle.custom_mode = 6 << 16  # back in OFFBOARD: still nothing streamed or requested
    for k in range(10):
        _command(bridge, 6_000 + k, 0.0, 8.0)
        time.sleep(0.1)
    assert len(vehicle.received["SET_ATTITUDE_TARGET"]) == n
    assert bridge.status().engagement == "overridden" and not bridge.status().engaged
    arms = [m for m in vehicle.messages("COMMAND_LONG") if m.command == 400]
    assert len(arms) == 1
    ok, message = bridge.restart_engagement()  # the operator's explicit ~/engage
    assert ok, message


@pytest.mark.parametrize("name", ["EKF2_EV_CTRL", "GPS_TYPE", "A", "SIXTEEN_CHARS_AB"])
def test_param_name_of_a_param_value_parsed_from_real_bytes(name):
    """PARAM_VALUE's 16-byte param_id is NUL-padded on the wire; the name read back is the name
    sent, whichever type (str or bytes) the pymavlink in use gives."""
    from pymavlink.dialects.v20 import common

    from adaptive_smc.mavlink.bridge.commands import param_name

    encoder = common.MAVLink(None, srcSystem=1, srcComponent=1)
    wire = encoder.param_value_encode(name.encode(), 1.0, 9, 120, 3).pack(encoder)
    parsed = common.MAVLink(None).parse_buffer(wire)[0]
    assert param_name(parsed) == name
    parsed.param_id = parsed.param_id.encode() if isinstance(parsed.param_id, str) else \
        parsed.param_id.decode()
    assert param_name(parsed) == name


ARDUCOPTER_GUIDED = 4


@pytest.mark.parametrize("pair", [{"config": {
    "auto_engage": True, "auto_retry_s": 0.1, "controller_state_topic": "",
    "setpoint": SetpointParams(mode="position", takeoff_height_m=1.0)},
    "vehicle": {"autopilot": MAV_AUTOPILOT_ARDUPILOTMEGA}}], indirect=True)
def test_ardupilot_position_mode_takes_off_with_nav_takeoff_before_any_target(pair):
    """ArduCopter 4.7-dev SITL, ``--controller autopilot``: armed in GUIDED, position targets
    sent, the vehicle stayed on the ground and disarmed 9 s later — GUIDED leaves the ground
    only on MAV_CMD_NAV_TAKEOFF, and a position target during that take-off puts it back down.
    The bridge now sends NAV_TAKEOFF after the hand-over (again after a refusal) and no target
    until the vehicle is 90 % of the way up."""
    bridge, vehicle = pair
    vehicle.params["GUID_OPTIONS"] = 8.0
    armed_in = _reactive(vehicle)
    vehicle.command_results[22] = 1  # the first NAV_TAKEOFF TEMPORARILY_REJECTED
    height = [0.0]
    reached_at = [math.inf]

    def fly() -> None:  # the vehicle's estimate: standing, then climbing once the take-off runs
        while not stop.is_set():
            vehicle.send("attitude", 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            vehicle.send("local_position_ned", 0, 0.0, 0.0, -height[0], 0.0, 0.0, 0.0)
            takeoffs = [m for m in vehicle.messages("COMMAND_LONG") if m.command == 22]
            if takeoffs:
                vehicle.command_results[22] = 0
            if len(takeoffs) >= 2:
                height[0] = min(1.0, height[0] + 0.02)
                if height[0] >= 0.85 and reached_at[0] == math.inf:
                    reached_at[0] = time.monotonic()
            time.sleep(0.02)

    stop = threading.Event()
    flier = threading.Thread(target=fly, daemon=True)
    flier.start()
    try:
        _wait_state(bridge, "engaged", 15.0)
        assert armed_in == [(ARDUCOPTER_GUIDED, 1)]
        engaged_at = time.monotonic()
        bridge.submit_position(1_000, (0.0, 0.0, 0.3), 0.0)  # the climb's reference
        deadline = time.monotonic() + 10.0
        while not (bridge.takeoff and bridge.takeoff.done) and time.monotonic() < deadline:
            bridge.submit_position(2_000, (0.0, 0.0, 0.3), 0.0)
            time.sleep(0.05)
        assert bridge.takeoff is not None and bridge.takeoff.done, bridge.takeoff
        assert bridge.takeoff.reason.startswith("take-off reached"), bridge.takeoff.reason
        takeoffs = [m for m in vehicle.messages("COMMAND_LONG") if m.command == 22]
        assert len(takeoffs) >= 2 and takeoffs[-1].param7 == pytest.approx(1.0)
        during = [t for t, _ in vehicle.received["SET_POSITION_TARGET_LOCAL_NED"]
                  if engaged_at + 0.1 < t < reached_at[0]]
        assert during == [], "position targets during the GUIDED take-off"
        n = len(vehicle.received["SET_POSITION_TARGET_LOCAL_NED"])
        time.sleep(0.3)
        assert len(vehicle.received["SET_POSITION_TARGET_LOCAL_NED"]) > n  # targets resume
    finally:
        stop.set()
        flier.join(timeout=1.0)
