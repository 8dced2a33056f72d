"""The ``plant`` and ``controller`` nodes as separate processes over real DDS (brief §2).

Topics, frames and stamps of a lockstep flight; the parameter services (refusal naming the
parameter and its range, read-only, descriptors); start-up validation; every case file; the
failsafe when odometry stops and the recovery when it returns; clean exit on SIGINT/SIGTERM;
the Trigger services (reset, save/load weights, warm start).

Every process runs on this session's own ``ROS_DOMAIN_ID`` with localhost discovery (see
``ros_harness``); all waits poll with a timeout.
"""

from __future__ import annotations

import dataclasses
import math
import re
import signal
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import (
    AccelStamped,
    PoseStamped,
    QuaternionStamped,
    TwistStamped,
    WrenchStamped,
)
from nav_msgs.msg import Odometry
from ros_harness import (
    CASE3,
    CONFIG_DIR,
    START_TIMEOUT_S,
    NodeLauncher,
    NodeProcess,
    RosClient,
    RosSession,
    TopicLog,
    diagnostic_status,
    diagnostic_values,
    non_finite,
    sensor_qos,
    stamp_ns,
    unanswered,
    wait_until,
)

from adaptive_smc.core.controllers.weights_file import save_weights
from adaptive_smc.core.plant.sensors import DropoutSchedule, SensorParams
from adaptive_smc.core.vehicle import GRAVITY_MPS2
from adaptive_smc.params.case_file import load_case

pytestmark = pytest.mark.ros

BAD_PARAMETER_EXIT = 2
FLIGHT_TOPICS: dict[str, type] = {
    "odom": Odometry,
    "cmd/wrench": WrenchStamped,
    "cmd/attitude": QuaternionStamped,
    "controller/reference": PoseStamped,
    "controller/disturbance_estimate": AccelStamped,
    "controller/sliding_surface": TwistStamped,
    "plant/true_disturbance": AccelStamped,
    "/diagnostics": DiagnosticArray,
}
CONTROLLER_DIAG = "adaptive_smc: controller"
PLANT_DIAG = "adaptive_smc: plant"
CASE_FILES = sorted(CONFIG_DIR.glob("*.yaml"))


# ------------------------------------------------------------------------------ helpers


def subscribe_flight(client: RosClient) -> dict[str, TopicLog]:
    """Log every flight topic (odometry with sensor-data QoS)."""
    return {topic: client.subscribe(msg_type, topic,
                                    sensor_qos() if topic == "odom" else 100)
            for topic, msg_type in FLIGHT_TOPICS.items()}


def start_flight(launcher: NodeLauncher, params_file: Path = CASE3, sim: bool = True,
                 plant_args: tuple[str, ...] = (),
                 controller_args: tuple[str, ...] = ()) -> tuple[NodeProcess, NodeProcess]:
    """Controller first (so it answers the first samples), then the plant."""
    controller = launcher.start_controller(*controller_args, params_file=params_file, sim=sim)
    plant = launcher.start_plant(*plant_args, params_file=params_file, sim=sim)
    return plant, controller


def wait_answered(logs: dict[str, TopicLog], count: int, start: int = 0,
                  odom_start: int = 0, timeout_s: float = START_TIMEOUT_S,
                  nodes: tuple[NodeProcess, ...] = ()) -> list[int]:
    """Wait until ``count`` cmd/wrench (from index ``start``) carry a received odometry stamp.

    Returns the matched stamps. On timeout the nodes' output is part of the failure.
    """
    def answered() -> list[int] | None:
        odom = set(logs["odom"].stamps(odom_start))
        matched = [s for s in logs["cmd/wrench"].stamps(start) if s in odom]
        return matched if len(matched) >= count else None
    try:
        return wait_until(answered, timeout_s, f"{count} commands answering odometry")
    except AssertionError as exc:
        raise AssertionError("\n".join([str(exc), *(n.describe() for n in nodes)])) from None


def wait_diagnostics(log: TopicLog, name_part: str, level: bytes, start: int = 0,
                     timeout_s: float = START_TIMEOUT_S) -> DiagnosticStatus:
    """Wait for a status named ``name_part`` at ``level`` (from index ``start``); return it."""
    def found() -> DiagnosticStatus | None:
        for msg in log.messages(start):
            status = diagnostic_status(msg, name_part)
            if status is not None and status.level == level:
                return status
        return None
    return wait_until(found, timeout_s, f"{name_part!r} diagnostics at level {level!r}")


def has_status(name_part: str) -> Callable[[DiagnosticArray], bool]:
    """Predicate: the DiagnosticArray holds a status named ``name_part``."""
    return lambda msg: diagnostic_status(msg, name_part) is not None


def assert_clean_exit(node: NodeProcess, code: int) -> None:
    """Exit code 0 and no Python traceback in its output."""
    assert code == 0, node.describe()
    assert "Traceback" not in node.output(), node.describe()


def error_lines(node: NodeProcess) -> list[str]:
    """Non-empty stderr lines."""
    return [line for line in node.stderr().splitlines() if line.strip()]


def numbers_in(text: str) -> set[float]:
    """Every number written in ``text``."""
    return {float(m) for m in re.findall(r"[-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?", text)}


def hover_thrust_n(client: RosClient, node: str = "/controller") -> float:
    """m g of the vehicle the controller is configured for."""
    mass = client.get_parameters(node, ["vehicle.mass_kg"])["vehicle.mass_kg"]
    return mass * GRAVITY_MPS2


def is_level(msg: QuaternionStamped) -> bool:
    """Attitude reference with zero roll and pitch (a pure yaw quaternion)."""
    q = msg.quaternion
    return abs(q.x) < 1e-9 and abs(q.y) < 1e-9 and abs(math.hypot(q.w, q.z) - 1.0) < 1e-6


# ----------------------------------------------------------------- a. topics and stamps


def test_lockstep_flight_topics_frames_stamps(node_launcher: NodeLauncher,
                                              ros_client: RosClient) -> None:
    """Every topic of brief §2 arrives; commands carry the stamp of the sample they answer;
    frames are world / base_link; every number is finite."""
    logs = subscribe_flight(ros_client)
    nodes = start_flight(node_launcher)
    wait_answered(logs, 50, nodes=nodes)
    for topic, log in logs.items():
        if topic != "/diagnostics":
            log.wait_for(10)
    for name in (CONTROLLER_DIAG, PLANT_DIAG):
        logs["/diagnostics"].wait_for(1, where=has_status(name))

    odom = logs["odom"].messages()
    assert {m.header.frame_id for m in odom} == {"world"}
    assert {m.child_frame_id for m in odom} == {"base_link"}
    assert {m.header.frame_id for m in logs["cmd/wrench"].messages()} == {"base_link"}
    missing, inside = unanswered(logs["cmd/wrench"].stamps(), logs["odom"].stamps())
    assert inside >= 50 and not missing, f"{len(missing)} of {inside} commands: {missing[:5]}"
    wrench_stamps = set(logs["cmd/wrench"].stamps())
    for topic in ("cmd/attitude", "controller/reference", "controller/disturbance_estimate",
                  "controller/sliding_surface"):
        stray, inside = unanswered(logs[topic].stamps(), wrench_stamps)
        assert inside > 0 and not stray, f"{topic} stamps without a cmd/wrench: {stray[:5]}"
    odom_stamps = set(logs["odom"].stamps())
    truth, inside = unanswered(logs["plant/true_disturbance"].stamps(), odom_stamps)
    assert inside > 0 and not truth, "plant/true_disturbance stamps are no odometry stamps"
    for topic, log in logs.items():
        bad = [(i, path) for i, msg in enumerate(log.messages()) for path in non_finite(msg)]
        assert not bad, f"{topic}: non-finite fields {bad[:5]}"


# --------------------------------------------------------------- b. parameter services

PARAM_NS = "/param_test"
PARAM_NODE = f"{PARAM_NS}/controller"


@pytest.fixture(scope="module")
def param_controller(ros_session: RosSession,
                     tmp_path_factory: pytest.TempPathFactory) -> Iterator[NodeProcess]:
    """One controller for the parameter tests, in its own namespace (no plant talks to it)."""
    launcher = NodeLauncher(ros_session.env, tmp_path_factory.mktemp("param_nodes"))
    try:
        yield launcher.start_controller("-r", f"__ns:={PARAM_NS}", sim=False)
    finally:
        launcher.close()


BAD_VALUES = [
    # name, refused value, bounds the reason must name
    ("surface_slope", [2.0, 2.0, -1.0, 2.0, 2.0, 2.0], (0.0, 100.0)),
    ("adaptation.sigma_modification", -1.0, (0.0, 100.0)),
    ("boundary_layer", [0.1, 0.1, 0.0, 0.1, 0.1, 0.1], (0.0, 100.0)),
    ("max_dt_s", 5.0, (0.0, 1.0)),
]


@pytest.mark.parametrize("name,value,bounds", BAD_VALUES, ids=[b[0] for b in BAD_VALUES])
def test_bad_value_refused_naming_parameter_and_range(
        param_controller: NodeProcess, ros_client: RosClient, name: str, value,
        bounds: tuple[float, float]) -> None:
    """Refused with a reason naming the parameter and its range; the old value stays."""
    before = ros_client.get_parameters(PARAM_NODE, [name])[name]
    (result,) = ros_client.set_parameters(PARAM_NODE, {name: value})
    assert not result.successful
    assert name in result.reason and set(bounds) <= numbers_in(result.reason), result.reason
    assert ros_client.get_parameters(PARAM_NODE, [name])[name] == before
    assert param_controller.alive(), param_controller.describe()


def test_good_values_accepted_and_read_back(param_controller: NodeProcess,
                                            ros_client: RosClient) -> None:
    """Valid live changes are taken and read back (one at a time and several at once)."""
    values = {"surface_slope": [3.0, 3.0, 4.0, 8.0, 8.0, 5.0],
              "adaptation.sigma_modification": 0.1, "adaptive": False}
    for name, value in values.items():
        (result,) = ros_client.set_parameters(PARAM_NODE, {name: value})
        assert result.successful, (name, result.reason)
    assert ros_client.get_parameters(PARAM_NODE, list(values)) == values
    again = {"adaptive": True, "adaptation.sigma_modification": 0.05}
    assert all(r.successful for r in ros_client.set_parameters(PARAM_NODE, again))
    assert ros_client.get_parameters(PARAM_NODE, list(again)) == again


@pytest.mark.parametrize("name,value", [("formulation", "cascaded"), ("rbf.n_neurons", 10),
                                        ("vehicle.mass_kg", 2.0), ("odom_timeout_s", 1.0)])
def test_read_only_parameter_cannot_be_set(param_controller: NodeProcess,
                                           ros_client: RosClient, name: str, value) -> None:
    """Parameters unsafe to change in flight are read-only: refused, value unchanged."""
    before = ros_client.get_parameters(PARAM_NODE, [name])[name]
    (result,) = ros_client.set_parameters(PARAM_NODE, {name: value})
    assert not result.successful and "read-only" in result.reason, result.reason
    assert ros_client.get_parameters(PARAM_NODE, [name])[name] == before
    assert ros_client.describe_parameters(PARAM_NODE, [name])[name].read_only


def test_descriptors_give_unit_and_allowed_range(param_controller: NodeProcess,
                                                 ros_client: RosClient) -> None:
    """Every declared parameter's description says what is allowed; scalars with a closed
    range carry it as a ROS range; units appear in the descriptions."""
    own = {"use_sim_time", "start_type_description_service"}
    names = [n for n in ros_client.list_parameters(PARAM_NODE) if n not in own
             and not n.startswith("qos_overrides.")]
    assert len(names) > 30, names
    descriptors = ros_client.describe_parameters(PARAM_NODE, names)
    vague = [n for n in names if "allowed" not in descriptors[n].description]
    assert not vague, f"descriptions without the allowed values: {vague}"
    assert "[1/s]" in descriptors["surface_slope"].description
    assert "(0, 100]" in descriptors["surface_slope"].description
    assert "[s]" in descriptors["odom_timeout_s"].description
    assert "paper" in descriptors["formulation"].description
    (fp_range,) = descriptors["adaptation.sigma_modification"].floating_point_range
    assert (fp_range.from_value, fp_range.to_value) == (0.0, 100.0)
    (int_range,) = descriptors["rbf.n_neurons"].integer_range
    assert (int_range.from_value, int_range.to_value) == (1, 1000)


# -------------------------------------------------------------- c. start-up validation

STARTUP_REFUSALS = [
    # node, override, parameter named, what the line must say about the allowed values
    ("controller", "adaptation.sigma_modification:=-1.0", "adaptation.sigma_modification",
     "allowed: [0, 100]"),
    ("controller", "surface_slope:=[1.0,1.0,1.0,1.0,1.0,-1.0]", "surface_slope",
     "allowed: (0, 100]"),
    ("controller", "reference.kind:=circle", "reference.kind", "allowed: one of"),
    ("plant", "sensor.rate_hz:=333.0", "sensor.rate_hz", "must divide physics_rate_hz"),
]


@pytest.mark.parametrize("module,override,name,allowed", STARTUP_REFUSALS,
                         ids=[f"{m}-{n}" for m, _, n, _ in STARTUP_REFUSALS])
def test_bad_startup_parameter_exits_2_with_one_line(node_launcher: NodeLauncher, module: str,
                                                     override: str, name: str,
                                                     allowed: str) -> None:
    """A refused start-up value ends the node with exit code 2 and one stderr line naming it
    and the allowed values."""
    node = node_launcher.start(module, "-p", override)
    assert node.wait() == BAD_PARAMETER_EXIT, node.describe()
    lines = error_lines(node)
    assert len(lines) == 1 and name in lines[0] and allowed in lines[0], node.describe()
    assert "Traceback" not in node.output()


@pytest.mark.parametrize("module", ["plant", "controller"])
def test_unknown_key_in_params_file_warns_and_keeps_running(
        node_launcher: NodeLauncher, ros_client: RosClient, tmp_path: Path, module: str) -> None:
    """Unknown keys of the node's section are listed in one warning; the node runs on."""
    case = yaml.safe_load(CASE3.read_text(encoding="utf-8"))
    section = case[module]["ros__parameters"]
    section["not_a_parameter"] = 1.5
    section.setdefault("sensor", {})["bogus_rate"] = 3
    params_file = tmp_path / "unknown_keys.yaml"
    params_file.write_text(yaml.safe_dump(case), encoding="utf-8")
    diagnostics = ros_client.subscribe(DiagnosticArray, "/diagnostics")
    node = node_launcher.start(module, params_file=params_file)
    line = node.wait_for_output("unknown parameters")
    assert "not_a_parameter" in line and "sensor.bogus_rate" in line, line
    assert "WARN" in line, line
    diag_name = PLANT_DIAG if module == "plant" else CONTROLLER_DIAG
    diagnostics.wait_for(1, where=has_status(diag_name))
    assert node.alive(), node.describe()


def test_params_file_for_another_node_warns(node_launcher: NodeLauncher, tmp_path: Path) -> None:
    """A params file with only the controller's section, given to the plant: one warning that
    the file has nothing for this node; the plant runs on its defaults."""
    case = yaml.safe_load(CASE3.read_text(encoding="utf-8"))
    params_file = tmp_path / "controller_only.yaml"
    params_file.write_text(yaml.safe_dump({"controller": case["controller"]}), encoding="utf-8")
    node = node_launcher.start("plant", params_file=params_file)
    line = node.wait_for_output("no section for node 'plant'")
    assert "WARN" in line, line
    assert node.alive(), node.describe()


# ------------------------------------------------------------------- d. every case file


@pytest.mark.parametrize("params_file", CASE_FILES, ids=[p.stem for p in CASE_FILES])
def test_every_case_file_flies(node_launcher: NodeLauncher, ros_client: RosClient,
                               params_file: Path) -> None:
    """Plant and controller start with each config/*.yaml; odometry and commands flow."""
    doc = yaml.safe_load(params_file.read_text(encoding="utf-8")) or {}
    if not {"plant", "controller"} & set(doc):
        pytest.skip(f"{params_file.name} configures neither the plant nor the controller")
    logs = subscribe_flight(ros_client)
    nodes = start_flight(node_launcher, params_file)
    wait_answered(logs, 50, nodes=nodes)
    assert all(n.alive() for n in nodes), "\n".join(n.describe() for n in nodes)


# ------------------------------------------------------------------------- e. failsafe


def test_failsafe_when_odometry_stops_and_recovery(node_launcher: NodeLauncher,
                                                   ros_client: RosClient) -> None:
    """Plant killed → level attitude, thrust ≤ m g, diagnostics ERROR; new plant → tracking
    again with commands stamped by the new odometry."""
    logs = subscribe_flight(ros_client)
    plant, controller = start_flight(node_launcher, sim=False)
    wait_answered(logs, 20, nodes=(plant, controller))
    hover = hover_thrust_n(ros_client)

    plant.popen.kill()
    plant.popen.wait()
    cut = {topic: len(log) for topic, log in logs.items()}
    status = wait_diagnostics(logs["/diagnostics"], CONTROLLER_DIAG, DiagnosticStatus.ERROR,
                              start=cut["/diagnostics"])
    assert diagnostic_values(status)["failsafe"] == "True", status
    assert "failsafe" in status.message
    # Failsafe commands are stamped by the controller's clock, control commands by the odometry
    # they answer — also odometry from before the cut whose answer arrived after it (seen in CI
    # on a slow machine: a control command with 0.32 N·m counted as a failsafe one).
    odom_seen = set(logs["odom"].stamps())
    failsafe = logs["cmd/wrench"].wait_for(
        10, start=cut["cmd/wrench"], where=lambda m: stamp_ns(m.header.stamp) not in odom_seen)
    for msg in failsafe:
        assert 0.0 < msg.wrench.force.z <= hover + 1e-9, (msg.wrench.force.z, hover)
        assert (msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z) == (0, 0, 0)
    failsafe_stamps = {stamp_ns(m.header.stamp) for m in failsafe}
    attitude = logs["cmd/attitude"].wait_for(
        5, start=cut["cmd/attitude"],
        where=lambda m: stamp_ns(m.header.stamp) in failsafe_stamps)
    assert all(is_level(m) for m in attitude), attitude
    assert controller.alive(), controller.describe()

    resumed = {topic: len(log) for topic, log in logs.items()}
    new_plant = node_launcher.start_plant(sim=False)
    wait_answered(logs, 20, start=resumed["cmd/wrench"], odom_start=resumed["odom"],
                  nodes=(new_plant, controller))
    status = wait_diagnostics(logs["/diagnostics"], CONTROLLER_DIAG, DiagnosticStatus.OK,
                              start=resumed["/diagnostics"])
    assert status.message == "tracking" and diagnostic_values(status)["failsafe"] == "False"
    controller.wait_for_output("leaving failsafe", timeout_s=5.0)


# ---------------------------------------------------------------------- f. clean exit


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_ends_nodes_cleanly(node_launcher: NodeLauncher, ros_client: RosClient,
                                   sig: signal.Signals) -> None:
    """SIGINT and SIGTERM end a flying plant and controller with exit code 0, no traceback."""
    logs = subscribe_flight(ros_client)
    plant, controller = start_flight(node_launcher)
    wait_answered(logs, 20, nodes=(plant, controller))
    for node in (plant, controller):
        assert_clean_exit(node, node.stop(sig))


def test_a_plant_waiting_in_lockstep_stops_at_once(node_launcher: NodeLauncher,
                                                    ros_client: RosClient) -> None:
    """SIGINT ends a lockstep plant that waits for a command nobody sends: the stop ends the
    wait (it waited out ``lockstep_timeout_s``, 1 s at every test's teardown, and a long
    one outlived the 2-s join of the physics thread, which the plant now reports)."""
    odom = ros_client.subscribe(Odometry, "odom", sensor_qos())
    ros_client.publisher(WrenchStamped, "cmd/wrench")  # a controller that never answers
    plant = node_launcher.start_plant("-p", "lockstep_timeout_s:=30.0")
    wait_until(lambda: len(odom) > 0, 30, "the plant's first sample")
    assert_clean_exit(plant, plant.stop(signal.SIGINT))
    assert "did not stop" not in plant.output(), plant.describe()


# ------------------------------------------------------------------------- g. services


def test_trigger_services_and_warm_start(node_launcher: NodeLauncher, ros_client: RosClient,
                                         tmp_path: Path) -> None:
    """reset_adaptation and plant reset succeed; save_weights writes the file; a controller
    started on that file warm-starts from it; load_weights reads it back."""
    weights = tmp_path / "w.npz"
    logs = subscribe_flight(ros_client)
    plant, controller = start_flight(node_launcher,
                                     controller_args=("-p", f"weights_file:={weights}"))
    wait_answered(logs, 20, nodes=(plant, controller))

    saved = ros_client.trigger("/controller/save_weights")
    assert saved.success and weights.is_file(), saved.message
    loaded = ros_client.trigger("/controller/load_weights")
    assert loaded.success, loaded.message
    reset = ros_client.trigger("/controller/reset_adaptation")
    assert reset.success, reset.message
    plant_reset = ros_client.trigger("/plant/reset")
    assert plant_reset.success, plant_reset.message
    count = len(logs["cmd/wrench"])
    wait_answered(logs, 10, start=count, nodes=(plant, controller))
    assert "warm start" not in controller.output()
    assert_clean_exit(controller, controller.stop())

    warm = node_launcher.start_controller("-p", f"weights_file:={weights}")
    line = warm.wait_for_output("warm start")
    assert str(weights) in line, line


def test_save_weights_without_file_fails_cleanly(node_launcher: NodeLauncher,
                                                 ros_client: RosClient) -> None:
    """save_weights with an empty ``weights_file`` answers failure, naming the parameter."""
    controller = node_launcher.start_controller()
    response = ros_client.trigger("/controller/save_weights")
    assert not response.success and "weights_file" in response.message
    assert controller.alive(), controller.describe()


# ------------------------------------------------------------------------- regressions


@pytest.mark.parametrize("module,key,value", [("plant", "physics_rate_hz", 500),
                                              ("controller", "surface_slope", [2, 2, 4, 8, 8, 5])])
def test_case_file_with_integer_written_floats_starts(node_launcher: NodeLauncher,
                                                      tmp_path: Path, module: str, key: str,
                                                      value) -> None:
    """A case file the headless loader accepts (a float written as an integer) starts the
    nodes too: both validate with the same code (docstring of nodes/ros_params.py)."""
    case = yaml.safe_load(CASE3.read_text(encoding="utf-8"))
    case[module]["ros__parameters"][key] = value
    params_file = tmp_path / "integers.yaml"
    params_file.write_text(yaml.safe_dump(case), encoding="utf-8")
    load_case(params_file)  # headless: accepted
    node = node_launcher.start(module, params_file=params_file)
    node.wait_for_output(f"[{module}]: {module}:")
    assert node.alive(), node.describe()


def test_weights_file_of_another_network_does_not_crash(node_launcher: NodeLauncher,
                                                        tmp_path: Path) -> None:
    """A weights file saved for another network is refused cleanly at start: either exit 2
    with one line naming it, or a cold start with a warning naming it — never a traceback."""
    weights = tmp_path / "other_network.npz"
    other = load_case(CASE3).controller
    other = dataclasses.replace(other, rbf=dataclasses.replace(other.rbf, n_neurons=10))
    save_weights(weights, np.zeros((10, 6)), other)
    node = node_launcher.start_controller("-p", f"weights_file:={weights}")

    def warned() -> bool:
        return any(str(weights) in line and "WARN" in line
                   for line in node.output().splitlines())
    wait_until(lambda: not node.alive() or warned(), START_TIMEOUT_S,
               "the controller to exit or warn about the weights file")
    assert "Traceback" not in node.output(), node.describe()
    if not warned():
        lines = error_lines(node)
        assert node.returncode == BAD_PARAMETER_EXIT and len(lines) == 1, node.describe()
        assert "weights_file" in lines[0] and str(weights) in lines[0], lines[0]


# ------------------------------------------------------------- h. odometry dropouts


def test_plant_does_not_publish_the_samples_its_dropout_schedule_loses(
        node_launcher: NodeLauncher, ros_client: RosClient) -> None:
    """The live plant loses the samples the headless loop loses (same schedule): none of the
    received odometry stamps is a lost sample, and the controller still answers every one."""
    rate_hz, mean_s, seed = 3.0, 0.05, 7
    logs = subscribe_flight(ros_client)
    nodes = start_flight(node_launcher, plant_args=(
        "-p", f"sensor.dropout_rate_hz:={rate_hz}", "-p", f"sensor.dropout_mean_s:={mean_s}",
        "-p", f"sensor.dropout_seed:={seed}"))
    wait_answered(logs, 150, nodes=nodes)
    period_ns = round(1e9 / SensorParams().rate_hz)
    received = sorted({s // period_ns for s in logs["odom"].stamps()})
    schedule = DropoutSchedule(SensorParams(dropout_rate_hz=rate_hz, dropout_mean_s=mean_s,
                                            dropout_seed=seed))
    lost = [schedule.lost() for _ in range(received[-1] + 1)]
    assert sum(lost) > 5
    assert not [k for k in received if lost[k]]
    delivered = [k for k in range(received[0], received[-1] + 1) if not lost[k]]
    assert len(received) >= 0.95 * len(delivered)
    missing, inside = unanswered(logs["cmd/wrench"].stamps(), logs["odom"].stamps())
    assert inside > 100 and not missing


def test_plant_holds_t0_until_the_recorder_has_matched_every_publisher_it_sees(
        node_launcher: NodeLauncher, ros_client: RosClient) -> None:
    """``start.recorder_status``: a report that a topic with a publisher in the graph has no
    matched publisher yet keeps the plant at t = 0 (no odometry); the report of the match
    releases it. (The first clean-clone CI run with two test workers lost 1.55 s of the
    controller's topics from a fly bag: the recorder's subscriptions matched late.)"""
    from diagnostic_msgs.msg import KeyValue
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_msgs.msg import String

    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    status = ros_client.publisher(DiagnosticStatus, "test_recorder/matched", latched)
    ros_client.publisher(String, "test_recorded_topic")  # a publisher the plant sees

    def report(count: int) -> None:
        status.publish(DiagnosticStatus(name="recorder", values=[
            KeyValue(key="/test_recorded_topic", value=str(count))]))

    report(0)
    odom = ros_client.subscribe(Odometry, "odom", sensor_qos())
    plant = node_launcher.start_plant("-p", "lockstep:=false",
                                      "-p", "start.recorder_status:=test_recorder/matched")
    odom.wait_matched()
    plant.wait_for_output("plant:")
    time.sleep(2.0)
    assert len(odom) == 0, "the plant flew before the recorder had matched the publisher"
    report(1)
    odom.wait_for(10, timeout_s=10.0)
    assert plant.alive(), plant.describe()


def test_recorder_match_waits_for_the_topics_asked_for_and_only_those(
        ros_client: RosClient) -> None:
    """:class:`RecorderMatch` (the plant's and the SITL Vicon's start gate): not caught up
    before a report, nor while the report says fewer matched publishers than the graph shows
    on a topic asked for, nor for a topic the report lacks; caught up on the asked-for topics
    once they are matched, whatever the other topics say; nothing to wait for without a
    report topic."""
    from diagnostic_msgs.msg import KeyValue
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_msgs.msg import String

    from adaptive_smc.nodes.recorder_match import RecorderMatch

    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    status = ros_client.publisher(DiagnosticStatus, "match_test/matched", latched)
    ros_client.publisher(String, "match_test/odom")
    ros_client.publisher(String, "match_test/other")
    node = ros_client.node
    wait_until(lambda: node.count_publishers("/match_test/odom") == 1, 10.0, "own publisher")
    gate = RecorderMatch(node, "match_test/matched")
    assert not gate.caught_up(["/match_test/odom"])  # no report yet

    def report(odom: int, other: int) -> None:
        status.publish(DiagnosticStatus(name="recorder", values=[
            KeyValue(key="/match_test/odom", value=str(odom)),
            KeyValue(key="/match_test/other", value=str(other))]))

    report(0, 0)
    wait_until(lambda: gate._matched is not None, 10.0, "the report")
    assert not gate.caught_up(["match_test/odom"])
    report(1, 0)
    wait_until(lambda: gate.caught_up(["match_test/odom"]), 10.0, "odom matched")
    assert not gate.caught_up()  # every reported topic: /match_test/other is not matched yet
    assert not gate.caught_up(["match_test/odom", "match_test/unrecorded"])
    assert RecorderMatch(node, "").caught_up()


def test_recorder_reports_the_publishers_matched_to_its_subscriptions(
        node_launcher: NodeLauncher, ros_client: RosClient, tmp_path: Path) -> None:
    """``recorder/matched_publishers``: 0 for a recorded topic nobody publishes, 1 once a
    publisher is matched (the count DDS matched, latched for late subscribers)."""
    from rclpy.qos import DurabilityPolicy, QoSProfile

    node_launcher.start("recorder", "-p", f"output:={tmp_path / 'bag'}",
                        "-p", "topics:=['cmd/wrench', 'odom']", params_file=None)
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    reports = ros_client.subscribe(DiagnosticStatus, "recorder/matched_publishers", latched)

    def matched(msg: DiagnosticStatus) -> dict[str, str]:
        return {kv.key: kv.value for kv in msg.values}

    first = reports.wait_for(1, timeout_s=START_TIMEOUT_S)[-1]
    assert matched(first) == {"/cmd/wrench": "0", "/odom": "0"}
    ros_client.publisher(WrenchStamped, "cmd/wrench")
    reports.wait_for(1, where=lambda m: matched(m)["/cmd/wrench"] == "1", timeout_s=10.0)


def test_settling_is_judged_on_the_settle_topic_not_on_the_odometry_flown(
        node_launcher: NodeLauncher, ros_client: RosClient) -> None:
    """On motion capture the controller flies on a steady ``odom`` while the autopilot's EKF
    is still converging (PX4 SIH: its estimate 0.33 m off 1 s after it started fusing the
    mocap, with the hand-over already done). With ``engage.settle_topic`` the ``ready`` the
    bridge engages on waits for that estimate: not ready without it, not while it wanders,
    ready once it has been steady for ``engage.settle_s``."""
    controller = node_launcher.start_controller(
        "-p", "engage.vehicle_state_topic:=vehicle/state", "-p", "odom_timeout_s:=0.5",
        "-p", "engage.settle_s:=1.0", "-p", "engage.settle_m:=0.05",
        "-p", "engage.settle_topic:=vehicle/odom", sim=False)
    states = ros_client.subscribe(DiagnosticStatus, "controller/state")
    wait_until(lambda: len(states) > 0 and ros_client.node.count_subscribers("vehicle/odom"),
               START_TIMEOUT_S, f"controller/state and its subscription ({controller.describe()})")
    odom_pub = ros_client.publisher(Odometry, "odom", sensor_qos())
    estimate_pub = ros_client.publisher(Odometry, "vehicle/odom", sensor_qos())

    def pose(z_m: float) -> Odometry:
        msg = Odometry()
        msg.header.stamp = ros_client.node.get_clock().now().to_msg()
        msg.header.frame_id, msg.child_frame_id = "world", "base_link"
        msg.pose.pose.position.z = z_m
        msg.pose.pose.orientation.w = 1.0
        return msg

    def latest() -> dict[str, str]:
        messages = states.messages()
        return diagnostic_values(messages[-1]) if messages else {}

    def fly(seconds: float, estimate_z=None) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            odom_pub.publish(pose(0.0))  # the mocap: steady
            if estimate_z is not None:
                estimate_pub.publish(pose(estimate_z(time.monotonic())))
            time.sleep(0.02)

    def fly_until(what: str, condition, estimate_z=None) -> None:
        deadline = time.monotonic() + START_TIMEOUT_S
        while not condition(latest()):
            assert time.monotonic() < deadline, f"{what} never came: {latest()}"
            fly(0.1, estimate_z)

    # both publishers matched before anything is judged (a clean-clone CI run under load
    # judged the first 2.5 s of a not yet matched `odom`)
    wait_until(lambda: odom_pub.get_subscription_count() and
               estimate_pub.get_subscription_count(), START_TIMEOUT_S, "the controller matched")
    fly_until("fresh odometry", lambda v: v.get("odometry_fresh") == "True")  # no estimate
    fly(2.5)  # steady odometry well past settle_s, still no estimate at all
    assert latest()["ready"] == "False", latest()
    start = time.monotonic()
    fly(2.5, lambda t: 0.3 * (t - start))  # converging: 0.3 m/s
    assert latest()["ready"] == "False", latest()
    fly(1.5, lambda t: 0.75)  # converged, for longer than settle_s
    fly_until("ready on the settled estimate", lambda v: v.get("ready") == "True",
              lambda t: 0.75)
