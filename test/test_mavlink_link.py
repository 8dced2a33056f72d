"""The MAVLink link on its own (TCP server clients coming and going) and the autopilot tables."""

from __future__ import annotations

import os
import socket
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

from adaptive_smc.live.fly import free_loopback_port
from adaptive_smc.mavlink.link import MavlinkLink

pytestmark = pytest.mark.mavlink


def _receive_for(link: MavlinkLink, seconds: float) -> list:
    out, deadline = [], time.monotonic() + seconds
    while time.monotonic() < deadline:
        out += link.receive(0.05)
    return out


def test_tcp_server_link_accepts_clients_one_after_another():
    """The first receive after a client connected used to raise "peer closed the connection"
    (the accept reads no data), and an orderly client close left the server deaf."""
    port = free_loopback_port(socket.SOCK_STREAM)
    server = MavlinkLink(f"tcpin:127.0.0.1:{port}", 1, 1)
    server.open()
    try:
        for client_id in (7, 8):
            client = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=client_id,
                                                source_component=191)
            time.sleep(0.1)
            client.mav.heartbeat_send(18, 8, 0, 0, 4)
            got = _receive_for(server, 0.5)
            assert [m.get_srcSystem() for m in got if m.get_type() == "HEARTBEAT"] == [client_id]
            client.close()
            assert _receive_for(server, 0.3) == []  # the EOF: back to listening, no exception
    finally:
        server.close()


def test_ardupilot_flies_attitude_targets_in_guided_and_guided_nogps_px4_only_in_offboard():
    from adaptive_smc.mavlink.autopilot import ARDUPILOT, PX4

    assert ARDUPILOT.in_offboard(4) and ARDUPILOT.in_offboard(20)  # GUIDED, GUIDED_NOGPS
    assert not ARDUPILOT.in_offboard(0) and ARDUPILOT.offboard_mode == "GUIDED_NOGPS"
    assert PX4.in_offboard(6 << 16) and not PX4.in_offboard(4 << 16 | 3 << 24)  # AUTO.LOITER
