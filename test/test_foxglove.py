"""``adaptive-smc fly --foxglove``: a real WebSocket client (the ``websockets`` library, speaking
Foxglove's WebSocket protocol as written in its spec, none of foxglove-sdk's or our code)
connects to the live flight, subscribes to the odometry and /tf, and decodes them with
``mcap-ros2-support``'s decoder from the schema text the server advertised."""

from __future__ import annotations

import json
import os
import re
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap_ros2._dynamic import generate_dynamic
from ros_harness import private_domain_id
from websockets.sync.client import connect

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "config" / "case3_wall_adaptive.yaml"
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
MESSAGE_DATA = 0x01  # binary opcode: u8 op, u32 subscription id, u64 log time [ns], payload


def _decoder(channel: dict):
    name = channel["schemaName"]
    return generate_dynamic(name, channel["schema"])[name]


def test_fly_foxglove_streams_odometry_and_tf_to_a_websocket_client(tmp_path: Path):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=str(private_domain_id(3)))
    proc = subprocess.Popen([sys.executable, "-m", "adaptive_smc.cli", "fly", "--case", str(CASE),
                             "--duration", "4", "--out", str(tmp_path / "out"), "--foxglove", "0"],
                            cwd=ROOT, env=env, stderr=subprocess.PIPE, text=True)
    try:
        port = None
        deadline = time.monotonic() + 120
        assert proc.stderr is not None
        while port is None and time.monotonic() < deadline:
            line = proc.stderr.readline()
            assert line, f"fly ended before serving Foxglove (exit {proc.poll()})"
            if found := re.search(r"ws://127\.0\.0\.1:(\d+)", line):
                port = int(found.group(1))
        assert port, "no Foxglove URL printed"
        with connect(f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS,
                     max_size=None, open_timeout=30) as ws:
            channels: dict[str, dict] = {}
            while not {"/odom", "/tf"} <= set(channels):
                message = ws.recv(timeout=30)
                if isinstance(message, str):
                    op = json.loads(message)
                    if op.get("op") == "advertise":
                        channels.update({c["topic"]: c for c in op["channels"]})
            odom, tf = channels["/odom"], channels["/tf"]
            assert (odom["encoding"], odom["schemaEncoding"]) == ("cdr", "ros2msg")
            assert odom["schemaName"] == "nav_msgs/msg/Odometry"
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": 1, "channelId": odom["id"]}, {"id": 2, "channelId": tf["id"]}]}))
            decode = {1: _decoder(odom), 2: _decoder(tf)}
            received: dict[int, list] = {1: [], 2: []}
            while min(len(v) for v in received.values()) < 50:
                message = ws.recv(timeout=30)
                if isinstance(message, bytes) and message[0] == MESSAGE_DATA:
                    subscription, _ = struct.unpack_from("<IQ", message, 1)
                    received[subscription].append(decode[subscription](message[13:]))
        odometry = received[1]
        assert all(m.header.frame_id == "world" and m.child_frame_id == "base_link"
                   for m in odometry)
        z = [m.pose.pose.position.z for m in odometry]
        assert all(0.1 < value < 1.5 for value in z) and max(z) > min(z)  # case 3 flies
        children = {t.child_frame_id for m in received[2] for t in m.transforms}
        assert children <= {"base_link", "reference"} and "base_link" in children
        assert proc.wait(timeout=120) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
