"""Sweeps beyond one machine: ``experiment`` and ``compare`` on a real Dask cluster — a local
``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1 — give exactly what the local
process pool gives."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from adaptive_smc.bag import read_flight_bag
from adaptive_smc.params.case_file import load_case
from adaptive_smc.sim.compare import CompareSettings, run_compare
from adaptive_smc.sim.executors import ClusterError, flight_executor
from adaptive_smc.sim.experiment import run_experiment

distributed = pytest.importorskip("distributed")
pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[1]
DASK = str(Path(sys.executable).with_name("dask"))


def _free_port() -> int:
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    logs = tmp_path_factory.mktemp("dask")
    common = ["--no-dashboard"]
    procs = [subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               *common], stdout=(logs / "scheduler.log").open("w"),
                              stderr=subprocess.STDOUT)]
    for i in range(2):
        procs.append(subprocess.Popen(
            [DASK, "worker", address, "--nworkers", "1", "--nthreads", "1", "--host",
             "127.0.0.1", *common], cwd=ROOT, stdout=(logs / f"worker{i}.log").open("w"),
            stderr=subprocess.STDOUT))
    try:
        client = distributed.Client(address, timeout=60)
        client.wait_for_workers(2, timeout=120)
        client.close()
        yield address
    finally:
        # The workers first: a worker whose scheduler is gone retries it for seconds before it
        # exits (8 s of teardown), one that leaves a live scheduler exits at once (0.3 s).
        for group in (procs[1:], procs[:1]):
            for proc in group:
                proc.terminate()
            for proc in group:
                try:
                    proc.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    proc.kill()


def _without_timing(doc: dict) -> dict:
    return {k: v for k, v in doc.items() if k not in ("wall_time_s", "settings")}


def test_compare_on_the_cluster_equals_the_local_pool(cluster):
    settings = CompareSettings(flights=2, duration_scale=0.04,
                               controllers=("pid", "asmc-cascaded", "asmc-cascaded-warm"),
                               scenarios=("open-dip", "gusts"), jobs=2)
    local = run_compare(settings)
    remote = run_compare(dataclasses.replace(settings, cluster=cluster))
    assert json.dumps(_without_timing(remote), sort_keys=True, default=str) == \
        json.dumps(_without_timing(local), sort_keys=True, default=str)
    assert remote["training"]  # the warm start's two-stage sweep ran on the cluster too


def test_experiment_on_the_cluster_equals_the_local_run(cluster, tmp_path):
    cases = [dataclasses.replace(load_case(ROOT / "config" / f"{name}.yaml"), duration_s=2.0)
             for name in ("case1_open_nonadaptive", "case3_wall_adaptive")]
    local = run_experiment(cases, 2, tmp_path / "local", workers=2)
    remote = run_experiment(cases, 2, tmp_path / "remote", workers=2, cluster=cluster)
    assert _without_timing(remote.summary) == _without_timing(local.summary)
    bags = sorted((tmp_path / "local" / "bags").iterdir())
    assert len(bags) == 4
    for bag in bags:
        a, b = read_flight_bag(bag), read_flight_bag(tmp_path / "remote" / "bags" / bag.name)
        np.testing.assert_array_equal(a.series["position_m"], b.series["position_m"])


def test_an_unreachable_cluster_is_one_clear_error():
    start = time.monotonic()
    with pytest.raises(ClusterError, match="no Dask scheduler answers at"), \
            flight_executor(2, f"tcp://127.0.0.1:{_free_port()}", connect_timeout_s=2.0):
        pass
    assert time.monotonic() - start < 30
