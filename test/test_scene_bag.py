"""The 3-D scene in a flight bag (/tf, markers) and rosbag2's metadata, read back by an
independent reader (:mod:`mcap_reader`: the ``mcap`` library with ``mcap-ros2-support``'s
decoder), on a simulated case-3 flight. The live recorder's bags: test_fly.py."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_reader import decoded_messages

from adaptive_smc.bag import read_flight_bag, write_flight_bag
from adaptive_smc.bag.scene import ARROW_M_PER_MPS2, arrow_orientation_wxyz
from adaptive_smc.core.rotations import quat_to_matrix
from adaptive_smc.params.case_file import load_case
from adaptive_smc.sim.batch import simulate_batch
from adaptive_smc.sim.experiment import flight_specs

ROOT = Path(__file__).resolve().parents[1]
CASE3 = ROOT / "config" / "case3_wall_adaptive.yaml"


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    record = simulate_batch(flight_specs([load_case(CASE3)], 1, 0), 2.0).records[0]
    bag = write_flight_bag(tmp_path_factory.mktemp("scene") / "case3", record)
    return record, bag, decoded_messages(bag)


def _stamp(header) -> int:
    return header.stamp.sec * 10**9 + header.stamp.nanosec


def test_tf_carries_the_vehicle_and_the_reference_per_sample(flight):
    record, _, messages = flight
    by_child: dict[str, list] = {}
    for log_time, msg in messages["/tf"]:
        (transform,) = msg.transforms
        assert transform.header.frame_id == "world" and _stamp(transform.header) == log_time
        by_child.setdefault(transform.child_frame_id, []).append(transform)
    assert sorted(by_child) == ["base_link", "reference"]
    vehicle = by_child["base_link"]
    assert len(vehicle) == len(record)
    t = vehicle[37].transform
    np.testing.assert_array_equal([t.translation.x, t.translation.y, t.translation.z],
                                  record.series["position_m"][37])
    np.testing.assert_array_equal([t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z],
                                  record.series["orientation_wxyz"][37])
    reference = by_child["reference"]
    assert len(reference) == len(record)
    r = reference[37].transform.translation
    np.testing.assert_array_equal([r.x, r.y, r.z], record.series["reference_position_m"][37])


def test_markers_show_vehicle_and_disturbance_arrows_at_10_hz(flight):
    record, _, messages = flight
    moving = messages["/scene/markers"]
    assert len(moving) == 20  # 2 s at 10 Hz
    log_time, array = moving[5]
    row = int(np.searchsorted(record.stamp_ns, log_time))
    vehicle, estimate, truth = array.markers
    assert [m.ns for m in array.markers] == ["vehicle", "disturbance_estimate",
                                             "true_disturbance"]
    assert vehicle.type == 1 and _stamp(vehicle.header) == log_time
    p = vehicle.pose.position
    np.testing.assert_array_equal([p.x, p.y, p.z], record.series["position_m"][row])
    for marker, name in ((estimate, "disturbance_estimate"), (truth, "true_disturbance")):
        d = record.series[name][row, :3]
        assert marker.type == 0 and marker.header.frame_id == "world"
        assert marker.scale.x == pytest.approx(ARROW_M_PER_MPS2 * np.linalg.norm(d))
        q = marker.pose.orientation
        x_axis = quat_to_matrix(np.array([[q.w, q.x, q.y, q.z]]))[0][:, 0]
        np.testing.assert_allclose(x_axis, d / np.linalg.norm(d), atol=1e-9)


def test_static_scene_has_ground_wall_and_reference_path(flight):
    record, _, messages = flight
    ((log_time, array),) = messages["/scene/static"]
    assert log_time == record.stamp_ns[0]
    markers = {m.ns: m for m in array.markers}
    assert sorted(markers) == ["ground", "reference_path", "wall"]
    wall = load_case(CASE3).plant.wall
    centre = markers["wall"].pose.position
    # the wall plane x = 0.8 m (normal −x): the box's face on it, 2.5 cm thick half
    assert centre.x == pytest.approx(wall.point_m[0] + 0.025)
    path = markers["reference_path"].points
    assert len(path) == 20 and path[0].z == pytest.approx(record.series[
        "reference_position_m"][0, 2])


def test_metadata_is_rosbag2s_jazzy_with_offered_qos(flight):
    _, bag, _ = flight
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["ros_distro"] == "jazzy"
    qos = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
           for t in info["topics_with_message_count"]}
    assert qos["/odom"][0]["reliability"] == "best_effort"  # sensor data
    assert qos["/scene/static"][0]["durability"] == "transient_local"  # latched
    assert qos["/tf"][0]["depth"] == 100
    assert all(len(profiles) == 1 for profiles in qos.values())
    with (bag / "case3.mcap").open("rb") as stream:
        (record,) = [m for m in make_reader(stream).iter_metadata() if m.name == "rosbag2"]
    assert "ros_distro: jazzy" in record.metadata["serialized_metadata"]
    assert len(read_flight_bag(bag).stamp_ns) == 200  # the flight itself reads back


def test_arrow_orientation_edge_cases():
    q = arrow_orientation_wxyz(np.array([[0.0, 0, 0], [-2.0, 0, 0], [0, 0, 3.0]]))
    np.testing.assert_allclose(q[0], [1, 0, 0, 0])
    np.testing.assert_allclose(quat_to_matrix(q[1:2])[0][:, 0], [-1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(quat_to_matrix(q[2:3])[0][:, 0], [0, 0, 1], atol=1e-12)


def _panels(node) -> list[str]:
    return [node] if isinstance(node, str) else _panels(node["first"]) + _panels(node["second"])


def _resolve(message, path: str):
    for name in path.split("."):
        message = getattr(message, name)
    return message


def test_foxglove_layout_opens_our_bag(flight):
    """Every panel of the shipped layout has a config, and every topic and message path it
    shows exists in a bag (a real Foxglove is not available here: this is the check that the
    layout's references resolve, with the independent decoder)."""
    _, _, messages = flight
    layout = json.loads((ROOT / "config" / "foxglove" / "flight.json").read_text())
    panels = _panels(layout["layout"])
    assert sorted(panels) == sorted(layout["configById"])
    plotted = [path["value"] for panel in panels if panel.startswith("Plot!")
               for path in layout["configById"][panel]["paths"]]
    assert len(plotted) == 3 * 2 + 6 + 1
    for value in plotted:
        topic, _, field = value.partition(".")
        (_, message), *_ = messages[topic]
        assert isinstance(_resolve(message, field), float), value
    scene_topics = layout["configById"]["3D!scene"]["topics"]
    assert {"/scene/static", "/scene/markers"} <= set(scene_topics) <= set(messages)
    frames = {key.removeprefix("frame:") for key in layout["configById"]["3D!scene"]["transforms"]}
    children = {t.child_frame_id for _, m in messages["/tf"] for t in m.transforms}
    assert frames == children
    assert layout["configById"]["DiagnosticSummary!diagnostics"]["topicToRender"] == \
        "/diagnostics"  # recorded by the live recorder (test_fly.py), not in headless bags
