"""The paper's experiment (§IV.B): every case × N flights, headless, batched.

Flight ``i`` of every case uses seed ``S + i`` (common random numbers: the cases of one flight
index see the same turbulence and noise draws, so case differences are not draw differences).
Flights sharing the structural parameters (rates, delay, formulation, network, model) run in
one batch. Outputs under ``DIR``: one rosbag2 (MCAP) per flight in ``bags/``, ``figures/*.png``,
and ``summary.json`` last — its presence means the run completed.
"""

from __future__ import annotations

import contextlib
import shutil
import time
from collections.abc import Callable
from concurrent.futures import Future, as_completed
from dataclasses import dataclass
from pathlib import Path

from ..analysis.analyze import write_summary_json
from ..analysis.figures import plot_all
from ..analysis.summary import summarize
from ..bag import write_flight_bag
from ..flight_record import FlightRecord
from ..params.case_file import FlightCase
from .batch import FlightSpec, simulate_batch
from .executors import flight_executor

Progress = Callable[[str, float], None]
"""progress(stage, fraction 0…1)."""


class OutputError(ValueError):
    """The output directory cannot be used."""


@dataclass
class ExperimentResult:
    """What :func:`run_experiment` produced."""

    summary: dict
    records: list[FlightRecord]
    out_dir: Path


def flight_specs(cases: list[FlightCase], flights: int, seed: int) -> list[FlightSpec]:
    """All flights: case-major, flight ``i`` seeded ``seed + i``."""
    return [FlightSpec(name=f"{case.name}/flight{i:02d}", case=case.name, seed=seed + i,
                       plant=case.plant, controller=case.controller, trajectory=case.trajectory)
            for case in cases for i in range(flights)]


def _batch_key(spec: FlightSpec, duration_s: float) -> tuple:
    p, c = spec.plant, spec.controller
    return (p.physics_rate_hz, p.sensor.rate_hz, p.sensor.delay_s, p.ground_effect.model,
            c.formulation, c.rbf, c.vehicle, duration_s)


def _split(indices: list[int], workers: int) -> list[list[int]]:
    """``indices`` in ``workers`` near-equal runs (fewer when there are fewer flights): the
    paper's 36 flights share one batch key, and one batch would keep all but one worker idle.
    A flight's result does not depend on its batch (:func:`~.batch.build_controller`)."""
    parts = max(1, min(workers, len(indices)))
    size, extra = divmod(len(indices), parts)
    out, start = [], 0
    for n in range(parts):
        stop = start + size + (n < extra)
        out.append(indices[start:stop])
        start = stop
    return out


def prepare_output(out_dir: Path, subdirs: tuple[str, ...] = ("bags", "figures"),
                   result_file: str = "summary.json") -> None:
    """Create ``out_dir`` and fresh ``subdirs``, check it is writable, drop a stale
    ``result_file`` (the file whose presence says a run completed).

    Raises:
        OutputError: naming the path and why.
    """
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        probe = out_dir / ".write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise OutputError(f"--out {out_dir}: not a writable directory ({exc.strerror or exc})") \
            from None
    stale = out_dir / result_file
    if stale.exists():
        stale.unlink()  # a half-finished new run must not look complete
    for sub in subdirs:
        shutil.rmtree(out_dir / sub, ignore_errors=True)
        (out_dir / sub).mkdir()


def summarize_cases(cases: list[FlightCase], records: list[FlightRecord]) -> dict:
    """The summary of ``records``, each case's effort and saturation metrics against that
    case's true vehicle (its hover thrust and rotor limits), in the order of ``cases``."""
    summary: dict = {"cases": {}}
    for case in cases:
        own = [r for r in records if r.case == case.name]
        summary["cases"].update(summarize(own, case.plant.vehicle)["cases"])
    return summary


def _write_bag(args: tuple[Path, FlightRecord]) -> Path:
    path, record = args
    return write_flight_bag(path, record)


def bag_path(out_dir: Path, record: FlightRecord) -> Path:
    """``DIR/bags/<case>_<flight>``."""
    return out_dir / "bags" / record.name.replace("/", "_")


def run_experiment(cases: list[FlightCase], flights: int, out_dir: Path, seed: int = 0,
                   progress: Progress | None = None, workers: int = 2,
                   cluster: str | None = None) -> ExperimentResult:
    """Simulate, record, summarise and plot the experiment (see the module docstring).

    The batches fly on ``workers`` local processes, or on the Dask scheduler at ``cluster``
    (:mod:`.executors`); the bags are written by the local processes either way (they belong
    on this machine), while this process summarises and plots.

    Raises:
        ClusterError: ``cluster`` cannot be used.
    """
    started = time.perf_counter()
    prepare_output(out_dir)
    specs = flight_specs(cases, flights, seed)
    durations = {case.name: case.duration_s for case in cases}
    groups: dict[tuple, list[int]] = {}
    for index, spec in enumerate(specs):
        groups.setdefault(_batch_key(spec, durations[spec.case]), []).append(index)
    records: list[FlightRecord | None] = [None] * len(specs)
    with contextlib.ExitStack() as stack:
        local = stack.enter_context(flight_executor(workers))
        remote = (local if cluster is None
                  else stack.enter_context(flight_executor(workers, cluster)))
        if progress is not None:
            progress("simulate", 0.0)
        batches = {remote.submit(simulate_batch, [specs[i] for i in part], key[-1]): part
                   for key, indices in groups.items() for part in _split(indices, workers)}
        bags: list[Future] = []
        done_flights = 0
        for future in as_completed(batches):
            indices = batches[future]
            for i, record in zip(indices, future.result().records):
                records[i] = record
                bags.append(local.submit(_write_bag, (bag_path(out_dir, record), record)))
            done_flights += len(indices)
            if progress is not None:
                progress("simulate", done_flights / len(specs))
        flown = [r for r in records if r is not None]
        # the bags are written meanwhile, in the local worker processes
        summary = summarize_cases(cases, flown)
        if progress is not None:
            progress("figures", 0.0)
        plot_all(flown, summary, out_dir)
        if progress is not None:
            progress("figures", 1.0)
        for n, future in enumerate(bags, start=1):
            future.result()
            if progress is not None:
                progress("write bags", n / len(bags))
    summary["wall_time_s"] = round(time.perf_counter() - started, 3)
    summary["sim_time_s"] = round(sum(durations[s.case] for s in specs), 3)
    summary["seed"] = seed
    summary["case_files"] = {c.name: str(c.path) if c.path else None for c in cases}
    write_summary_json(summary, out_dir / "summary.json")
    return ExperimentResult(summary=summary, records=flown, out_dir=out_dir)

