"""Helpers for tests (and benchmarks) that run the package's nodes as real ROS 2 processes.

* :func:`ros_environment` — the environment of every ROS process of a session: discovery kept
  on this host and one ``ROS_DOMAIN_ID`` per session (``os.getpid() % 100 + 1`` of the session
  process), so parallel runs never see each other.
* :class:`NodeLauncher` / :class:`NodeProcess` — start a node (``python -m adaptive_smc.nodes.X
  --ros-args …`` or a script), its stdout and stderr captured to files; wait for a log line;
  stop it (SIGINT → wait → SIGKILL) and read its exit code.
* :class:`RosClient` — an rclpy node of the test process, on its *own* context and spinning
  on a background thread: topic logs with receive times (:class:`TopicLog`), service and
  parameter-service calls with timeouts.
* :func:`wait_until` — poll a condition until it holds or fail after a timeout (never a fixed
  sleep for correctness).

The pytest fixtures at the end (``ros_session``, ``node_launcher``, ``ros_client``) are
re-exported by ``test/conftest.py``; rclpy is imported lazily so that importing this module
never fails on a machine without ROS (the ROS tests skip themselves there).
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import pytest

from adaptive_smc.live.process_environment import overridden_environment

REPO = Path(__file__).resolve().parents[1]
CONFIG_DIR = REPO / "config"
CASE3 = CONFIG_DIR / "case3_wall_adaptive.yaml"

SIM_LOCKSTEP = ("-p", "clock.mode:=sim", "-p", "lockstep:=true",
                "-p", "clock.real_time_factor:=1.0")
"""Plant arguments: simulated time from the plant, paced to real time, lockstep."""
WALL_CLOCK = ("-p", "clock.mode:=wall")
"""Plant arguments: wall-clock plant (what a real vehicle sees)."""
USE_SIM_TIME = ("-p", "use_sim_time:=true")
"""Controller arguments matching :data:`SIM_LOCKSTEP`."""

START_TIMEOUT_S = 60.0
"""Longest wait for a node to come up and data to flow (2 busy cores: imports are slow)."""
STOP_TIMEOUT_S = 15.0
"""Longest wait for a node to end after a signal before it is killed."""

T = TypeVar("T")


XDIST_DOMAIN_SLOTS = 3
"""pytest-xdist workers that get a domain of their own (``make test`` runs two)."""


def session_domain_id() -> int:
    """The ``ROS_DOMAIN_ID`` of this session: ``os.getpid() % 100 + 1`` of the calling process;
    in pytest-xdist worker ``gwK`` (K < :data:`XDIST_DOMAIN_SLOTS`) ``ppid % 70 + 1 + 70 K`` of
    its controlling process (at most 210, below Fast DDS's limit of 232), so the workers of one
    run never share a domain.

    Called once per session (by the ``ros_session`` fixture, or once by a benchmark).
    """
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    if worker.startswith("gw") and worker[2:].isdigit() and int(worker[2:]) < XDIST_DOMAIN_SLOTS:
        return os.getppid() % 70 + 1 + 70 * int(worker[2:])
    return os.getpid() % 100 + 1


PRIVATE_DOMAIN_BASE = 211
"""First ``ROS_DOMAIN_ID`` of the tests that run a whole system on a domain of their own
(:func:`private_domain_id`): above every session's domain (≤ 210), below Fast DDS's limit."""
PRIVATE_DOMAIN_SLOTS = 7
"""Private domains per pytest-xdist worker."""


def private_domain_id(slot: int) -> int:
    """A ``ROS_DOMAIN_ID`` of its own for one test's system (``slot`` < 7, one per such test),
    apart from every worker's session domain and from the other workers' private ones — so a
    flight started by one test never shares a domain with another test's nodes."""
    if not 0 <= slot < PRIVATE_DOMAIN_SLOTS:
        raise ValueError(f"private_domain_id: slot {slot} outside 0…{PRIVATE_DOMAIN_SLOTS - 1}")
    worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
    index = int(worker[2:]) if worker[2:].isdigit() else 0
    if index >= XDIST_DOMAIN_SLOTS:
        raise ValueError(f"private_domain_id: worker {worker} beyond the {XDIST_DOMAIN_SLOTS} "
                         "that have domains of their own")
    return PRIVATE_DOMAIN_BASE + PRIVATE_DOMAIN_SLOTS * index + slot


def ros_environment(domain_id: int, log_dir: Path,
                    base: Mapping[str, str] | None = None) -> dict[str, str]:
    """Environment for ROS processes: localhost discovery, ``domain_id``, logs in ``log_dir``.

    The repository root is put first on ``PYTHONPATH`` so scripts (``benchmarks/echo_node.py``)
    import the checked-out package; output is unbuffered and uncoloured for log assertions.
    """
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_STATIC_PEERS", None)
    env["ROS_LOG_DIR"] = str(log_dir)
    env["PYTHONUNBUFFERED"] = "1"
    env["RCUTILS_COLORIZED_OUTPUT"] = "0"
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH")) if p)
    return env


ISOLATION_KEYS = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOG_DIR")


def isolation(env: Mapping[str, str]) -> dict[str, str | None]:
    """What this process's ``os.environ`` needs for the isolation of ``env`` (see
    :func:`ros_environment`) — before the process' first ``rclpy.init``; ``ROS_STATIC_PEERS``
    unset."""
    return {**{k: env[k] for k in ISOLATION_KEYS}, "ROS_STATIC_PEERS": None}


SERVICE_RESEND_S = 10.0
"""A service request unanswered this long is sent again (:meth:`RosClient.call`) [s]."""


def wait_until(condition: Callable[[], T], timeout_s: float, what: str,
               interval_s: float = 0.02) -> T:
    """Poll ``condition`` until it returns something truthy; return that.

    Raises:
        AssertionError: ``timeout_s`` passed first; the message says ``what`` was awaited.
    """
    deadline = time.monotonic() + timeout_s
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s:g} s waiting for {what}")
        time.sleep(interval_s)


# --------------------------------------------------------------------------------- processes


class NodeProcess:
    """One node process; stdout and stderr go to ``<log_dir>/<name>.out`` / ``.err``."""

    def __init__(self, name: str, command: Sequence[str], env: Mapping[str, str],
                 log_dir: Path) -> None:
        self.name = name
        self.command = list(command)
        self.stdout_path = log_dir / f"{name}.out"
        self.stderr_path = log_dir / f"{name}.err"
        with self.stdout_path.open("wb") as out, self.stderr_path.open("wb") as err:
            self.popen = subprocess.Popen(self.command, cwd=REPO, env=dict(env),
                                          stdin=subprocess.DEVNULL, stdout=out, stderr=err)

    @property
    def pid(self) -> int:
        """Process id."""
        return self.popen.pid

    @property
    def returncode(self) -> int | None:
        """Exit code, or None while it runs."""
        return self.popen.poll()

    def alive(self) -> bool:
        """Still running."""
        return self.popen.poll() is None

    def stdout(self) -> str:
        """Everything it wrote to stdout so far."""
        return self.stdout_path.read_text(encoding="utf-8", errors="replace")

    def stderr(self) -> str:
        """Everything it wrote to stderr so far (rcutils logs to stderr)."""
        return self.stderr_path.read_text(encoding="utf-8", errors="replace")

    def output(self) -> str:
        """stdout followed by stderr."""
        return self.stdout() + self.stderr()

    def describe(self) -> str:
        """Name, exit state and output, for assertion messages."""
        state = "running" if self.alive() else f"exit code {self.returncode}"
        return f"--- {self.name} ({state}) ---\n{self.output()[-4000:]}"

    def wait_for_output(self, text: str, timeout_s: float = START_TIMEOUT_S) -> str:
        """Wait until ``text`` appears in its output; return the first line holding it.

        Raises:
            AssertionError: timeout, or the process ended without writing it.
        """
        def found() -> str | None:
            for line in self.output().splitlines():
                if text in line:
                    return line
            if not self.alive():
                raise AssertionError(f"{text!r} never written:\n{self.describe()}")
            return None
        return wait_until(found, timeout_s, f"{text!r} in the output of {self.name}")

    def wait(self, timeout_s: float = STOP_TIMEOUT_S) -> int:
        """Wait for the process to end by itself; its exit code.

        Raises:
            AssertionError: it is still running after ``timeout_s`` (it is then killed).
        """
        try:
            return self.popen.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.kill()
            raise AssertionError(f"{self.name} did not end within {timeout_s:g} s") from None

    def stop(self, sig: int = signal.SIGINT, timeout_s: float = STOP_TIMEOUT_S) -> int:
        """Send ``sig`` (if running), wait up to ``timeout_s``, then SIGKILL; the exit code."""
        if self.alive():
            self.popen.send_signal(sig)
        try:
            return self.popen.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.kill()
            return self.popen.returncode

    def kill(self) -> None:
        """SIGKILL (if running) and reap."""
        if self.alive():
            self.popen.kill()
        self.popen.wait()


class NodeLauncher:
    """Starts node processes and, on :meth:`close`, stops every one still running."""

    def __init__(self, env: Mapping[str, str], log_dir: Path) -> None:
        self.env = dict(env)
        self.log_dir = log_dir
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.processes: list[NodeProcess] = []

    def _unique(self, name: str) -> str:
        taken = {p.name for p in self.processes}
        if name not in taken:
            return name
        return next(f"{name}-{i}" for i in range(2, 10_000) if f"{name}-{i}" not in taken)

    def start_command(self, name: str, command: Sequence[str],
                      env: Mapping[str, str] | None = None) -> NodeProcess:
        """Start any command (cwd = repository root) with the launcher's environment."""
        proc = NodeProcess(self._unique(name), command, env or self.env, self.log_dir)
        self.processes.append(proc)
        return proc

    def start(self, module: str, *ros_args: str | Path, params_file: Path | None = CASE3,
              name: str | None = None) -> NodeProcess:
        """``python -m adaptive_smc.nodes.<module> --ros-args [--params-file F] <ros_args>``."""
        args = ["--params-file", str(params_file)] if params_file is not None else []
        command = [sys.executable, "-m", f"adaptive_smc.nodes.{module}", "--ros-args",
                   *args, *map(str, ros_args)]
        return self.start_command(name or module, command)

    def start_plant(self, *ros_args: str | Path, params_file: Path | None = CASE3,
                    sim: bool = True) -> NodeProcess:
        """The plant: sim-time lockstep (``sim``) or wall clock, plus ``ros_args``."""
        clock = SIM_LOCKSTEP if sim else WALL_CLOCK
        return self.start("plant", *clock, *ros_args, params_file=params_file)

    def start_controller(self, *ros_args: str | Path, params_file: Path | None = CASE3,
                         sim: bool = True) -> NodeProcess:
        """The controller, on sim time when ``sim``, plus ``ros_args``."""
        clock = USE_SIM_TIME if sim else ()
        return self.start("controller", *clock, *ros_args, params_file=params_file)

    def close(self) -> None:
        """SIGINT every running process, wait, SIGKILL the ones that do not end."""
        running = [p for p in self.processes if p.alive()]
        for proc in running:
            proc.popen.send_signal(signal.SIGINT)
        deadline = time.monotonic() + STOP_TIMEOUT_S
        for proc in running:
            try:
                proc.popen.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()


# ------------------------------------------------------------------------------ messages


def stamp_ns(stamp: Any) -> int:
    """A ``builtin_interfaces/Time`` in nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def numbers(msg: Any, path: str = "") -> Iterator[tuple[str, float]]:
    """Every floating-point number of a message (recursively), as ``(field path, value)``."""
    if isinstance(msg, float):  # numpy float64 too
        yield path, msg
    elif hasattr(msg, "get_fields_and_field_types"):
        for name in msg.get_fields_and_field_types():
            yield from numbers(getattr(msg, name), f"{path}.{name}" if path else name)
    elif isinstance(msg, Iterable) and not isinstance(msg, (str, bytes)):
        for i, item in enumerate(msg):  # lists, array.array, numpy arrays
            yield from numbers(item, f"{path}[{i}]")


def non_finite(msg: Any) -> list[str]:
    """Field paths of the non-finite numbers of ``msg`` (empty = all finite)."""
    return [name for name, value in numbers(msg) if not math.isfinite(value)]


@dataclass
class Received:
    """One received message and the wall time of its arrival [ns] (``time.time_ns``)."""

    msg: Any
    received_ns: int


@dataclass
class TopicLog:
    """Messages received on one topic, thread-safe."""

    topic: str
    items: list[Received] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)
    subscription: Any = None
    """The rclpy subscription (set by :meth:`RosClient.subscribe`)."""

    def wait_matched(self, timeout_s: float = START_TIMEOUT_S) -> None:
        """Wait until a publisher is *matched* to the subscription (DDS endpoint discovery
        done both ways — the graph can show a node before its writer reaches our reader)."""
        wait_until(lambda: self.subscription.get_publisher_count() > 0, timeout_s,
                   f"a publisher matched to our {self.topic} subscription")

    def add(self, msg: Any) -> None:
        """Subscription callback."""
        now = time.time_ns()
        with self.lock:
            self.items.append(Received(msg, now))

    def __len__(self) -> int:
        with self.lock:
            return len(self.items)

    def snapshot(self, start: int = 0) -> list[Received]:
        """A copy of the items from index ``start`` on."""
        with self.lock:
            return list(self.items[start:])

    def messages(self, start: int = 0) -> list[Any]:
        """The messages from index ``start`` on."""
        return [r.msg for r in self.snapshot(start)]

    def stamps(self, start: int = 0) -> list[int]:
        """``header.stamp`` [ns] of the messages from index ``start`` on."""
        return [stamp_ns(m.header.stamp) for m in self.messages(start)]

    def wait_for(self, count: int, timeout_s: float = START_TIMEOUT_S, start: int = 0,
                 where: Callable[[Any], bool] | None = None) -> list[Any]:
        """Wait until ``count`` messages (from index ``start``, passing ``where``) arrived.

        Returns those messages (all of them, not only ``count``).
        """
        def enough() -> list[Any] | None:
            picked = [m for m in self.messages(start) if where is None or where(m)]
            return picked if len(picked) >= count else None
        return wait_until(enough, timeout_s, f"{count} messages on {self.topic}")


def unanswered(commands: Iterable[int], samples: Iterable[int]) -> tuple[list[int], int]:
    """Command stamps that are no sample stamp, within the span of the received samples.

    Commands outside ``[first, last]`` sample stamp are left out: a subscription of the test
    process may match a little later (or its last samples still be in flight).

    Returns:
        (stamps with no matching sample, number of commands inside the span).
    """
    sample_set = set(samples)
    if not sample_set:
        return [], 0
    lo, hi = min(sample_set), max(sample_set)
    inside = [s for s in commands if lo <= s <= hi]
    return [s for s in inside if s not in sample_set], len(inside)


def diagnostic_status(msg: Any, name_part: str) -> Any | None:
    """The status of a DiagnosticArray whose name contains ``name_part`` (or None)."""
    return next((s for s in msg.status if name_part in s.name), None)


def diagnostic_values(status: Any) -> dict[str, str]:
    """A DiagnosticStatus' key/value pairs as a dict."""
    return {kv.key: kv.value for kv in status.values}


# ----------------------------------------------------------------------------- the client


class RosClient:
    """A node of the test process on its own rclpy context, spun by a background thread.

    Args:
        name: node name.
        args: rclpy arguments (e.g. ``["--ros-args", "-p", "use_sim_time:=true"]``).
    """

    def __init__(self, name: str = "adaptive_smc_test_client",
                 args: Sequence[str] = ()) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(args=list(args), context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self.node)
        self._stop = threading.Event()
        self._clients: dict[tuple[type, str], Any] = {}
        self._thread = threading.Thread(target=self._spin, name=f"{name}-spin", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self.context.ok():
            self._executor.spin_once(timeout_sec=0.05)

    def subscribe(self, msg_type: type, topic: str, qos: Any = 10) -> TopicLog:
        """Log every message on ``topic`` (``qos``: depth or a QoSProfile)."""
        log = TopicLog(topic)
        log.subscription = self.node.create_subscription(msg_type, topic, log.add, qos)
        return log

    def publisher(self, msg_type: type, topic: str, qos: Any = 10) -> Any:
        """A publisher of the client node."""
        return self.node.create_publisher(msg_type, topic, qos)

    def call(self, srv_type: type, service: str, request: Any | None = None,
             timeout_s: float = START_TIMEOUT_S) -> Any:
        """Call ``service`` (waits for it to appear); the response.

        Raises:
            AssertionError: the service did not appear or answer within ``timeout_s``.
        """
        key = (srv_type, service)
        if key not in self._clients:
            self._clients[key] = self.node.create_client(srv_type, service)
        client = self._clients[key]
        deadline = time.monotonic() + timeout_s
        if not client.wait_for_service(timeout_sec=timeout_s):
            raise AssertionError(f"service {service} not available within {timeout_s:g} s")
        while True:  # a request sent before the server matched our response reader is
            # answered into the void (seen once in a full CI run: no answer in 60 s although
            # the service was there): after SERVICE_RESEND_S without an answer, ask again
            done = threading.Event()
            future = client.call_async(srv_type.Request() if request is None else request)
            future.add_done_callback(lambda _f, d=done: d.set())
            remaining = deadline - time.monotonic()
            if done.wait(max(0.1, min(SERVICE_RESEND_S, remaining))):
                return future.result()
            client.remove_pending_request(future)
            if time.monotonic() >= deadline:
                raise AssertionError(f"service {service} did not answer within {timeout_s:g} s")

    def trigger(self, service: str, timeout_s: float = START_TIMEOUT_S) -> Any:
        """Call a ``std_srvs/Trigger`` service; the response (``success``, ``message``)."""
        from std_srvs.srv import Trigger

        return self.call(Trigger, service, timeout_s=timeout_s)

    def set_parameters(self, node: str, values: Mapping[str, Any],
                       timeout_s: float = START_TIMEOUT_S) -> list[Any]:
        """``<node>/set_parameters``: one ``SetParametersResult`` per value, in order."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        request = SetParameters.Request(parameters=[
            Parameter(name, value=_ros_value(value)).to_parameter_msg()
            for name, value in values.items()])
        return list(self.call(SetParameters, f"{node}/set_parameters", request,
                              timeout_s).results)

    def get_parameters(self, node: str, names: Sequence[str],
                       timeout_s: float = START_TIMEOUT_S) -> dict[str, Any]:
        """``<node>/get_parameters``: name → Python value (lists for arrays)."""
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python

        response = self.call(GetParameters, f"{node}/get_parameters",
                             GetParameters.Request(names=list(names)), timeout_s)
        return {name: _python_value(parameter_value_to_python(value))
                for name, value in zip(names, response.values)}

    def describe_parameters(self, node: str, names: Sequence[str],
                            timeout_s: float = START_TIMEOUT_S) -> dict[str, Any]:
        """``<node>/describe_parameters``: name → ``ParameterDescriptor``."""
        from rcl_interfaces.srv import DescribeParameters

        response = self.call(DescribeParameters, f"{node}/describe_parameters",
                             DescribeParameters.Request(names=list(names)), timeout_s)
        return {d.name: d for d in response.descriptors}

    def list_parameters(self, node: str, timeout_s: float = START_TIMEOUT_S) -> list[str]:
        """``<node>/list_parameters``: every declared name."""
        from rcl_interfaces.srv import ListParameters

        response = self.call(ListParameters, f"{node}/list_parameters",
                             ListParameters.Request(), timeout_s)
        return list(response.result.names)

    def close(self) -> None:
        """Stop spinning, destroy the node and shut the context down."""
        self._stop.set()
        self._thread.join(timeout=5.0)
        self._executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        if self.context.ok():
            self._rclpy.shutdown(context=self.context)


def _ros_value(value: Any) -> Any:
    """Python value → what ``rclpy.parameter.Parameter`` infers the right ROS type from."""
    if isinstance(value, tuple):
        value = list(value)
    if isinstance(value, list) and any(isinstance(v, float) for v in value):
        return [float(v) for v in value]
    return value


def _python_value(value: Any) -> Any:
    """Arrays from a parameter service (array.array / ndarray) as plain lists."""
    if isinstance(value, (str, bytes, bool, int, float)) or value is None:
        return value
    return list(value)


def sensor_qos(depth: int = 200) -> Any:
    """``qos_profile_sensor_data`` (best effort, volatile) with a deeper history.

    Compatible with every sensor-data publisher; the depth only keeps a busy test process
    from overwriting samples it has not taken yet.
    """
    from rclpy.qos import QoSProfile, qos_profile_sensor_data

    return QoSProfile(history=qos_profile_sensor_data.history, depth=depth,
                      reliability=qos_profile_sensor_data.reliability,
                      durability=qos_profile_sensor_data.durability)


# ------------------------------------------------------------------------------- fixtures


@dataclass(frozen=True)
class RosSession:
    """What the ROS tests of one pytest session share."""

    domain_id: int
    env: dict[str, str]
    log_dir: Path


@pytest.fixture(scope="session")
def ros_session(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RosSession]:
    """Isolate the session's ROS traffic: ``os.environ`` gets localhost discovery and the
    session's ``ROS_DOMAIN_ID`` (before any rclpy.init of the test process); restored after."""
    pytest.importorskip("rclpy")
    log_dir = tmp_path_factory.mktemp("ros_logs")
    env = ros_environment(session_domain_id(), log_dir)
    with overridden_environment(isolation(env)):
        yield RosSession(int(env["ROS_DOMAIN_ID"]), env, log_dir)


@pytest.fixture
def node_launcher(ros_session: RosSession, tmp_path: Path) -> Iterator[NodeLauncher]:
    """A :class:`NodeLauncher` whose processes are stopped (SIGINT, wait, SIGKILL) at the end
    of the test; their logs are in ``tmp_path/nodes``."""
    launcher = NodeLauncher(ros_session.env, tmp_path / "nodes")
    try:
        yield launcher
    finally:
        launcher.close()


@pytest.fixture
def ros_client(ros_session: RosSession, request: pytest.FixtureRequest) -> Iterator[RosClient]:
    """A :class:`RosClient` for one test (its own context, closed afterwards), on the
    session's domain — checked, since anything that changed ``os.environ`` for its own
    participant and left it so would put the client apart from the node processes."""
    assert os.environ.get("ROS_DOMAIN_ID") == str(ros_session.domain_id), (
        f"ROS_DOMAIN_ID is {os.environ.get('ROS_DOMAIN_ID')}, not the session's "
        f"{ros_session.domain_id}: an earlier test changed this process's environment")
    client = RosClient(f"test_client_{os.getpid()}_{abs(hash(request.node.nodeid)) % 10**6}")
    try:
        yield client
    finally:
        client.close()
