"""The controller comparison: every controller × every scenario × N flights, headless.

Flight ``i`` of every (scenario, controller) uses seed ``S + i`` (common random numbers: the
controllers of one flight index meet the same turbulence, gusts and sensor noise; dropouts
follow the scenario's own schedule). ``asmc-cascaded-warm`` starts from the mean final weights
of :data:`~.controllers.TRAINING_FLIGHTS` training flights of the same controller on the same
scenario, seeded ``S + N``, ``S + N + 1``, … — never an evaluation seed. Training flights that
failed are left out of the mean (a crashed vehicle's controller keeps adapting to a frozen
state); if all failed, the warm start is a cold one (zero weights).

Flights that can share a batch do (same controller kind and structure, same rates, delay,
dropout schedule and duration; the plant and the reference may differ per flight), because a
batch of 50 flights costs little more than one (``docs/design.md``). The batches run in a pool
of worker processes; each worker returns per-flight metrics only (records stay in the worker).
The warm-started flights are submitted as soon as the training flights are done.

Outputs under ``DIR``: ``compare.md`` (the table), ``figures/compare.png`` and, last and
atomically, ``compare.json`` — its presence means the run completed. Schema::

    {"schema": "adaptive_smc.compare/1",
     "settings": {"flights": N, "seed": S, "duration_scale": f, "training_flights": T,
                  "evaluation_seeds": [...], "training_seeds": [...]},
     "controllers": {name: {"description": ...}},
     "scenarios": {name: {"description": ..., "duration_s": s, "near_wall": bool,
                          "group": one of scenarios.GROUPS}},
     "results": {scenario: {controller: cell}},      # cell: analysis.comparison
     "flights": {scenario: {controller: [row, ...]}},
     "training": {scenario: {"seeds": [...], "used": k, "mean_weights_norm": ‖λ̂‖}},
     "wall_time_s": t, "sim_time_s": t}
"""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..analysis.analyze import write_summary_json
from ..analysis.comparison import flight_row, format_comparison, summarize_cell
from ..core.controllers.asmc import ControllerParams
from .batch import FlightSpec, simulate_batch
from .controllers import TRAINING_FLIGHTS, controllers
from .executors import flight_executor
from .experiment import prepare_output
from .scenarios import scenarios

SCHEMA = "adaptive_smc.compare/1"
RESULT_FILE = "compare.json"
TABLE_FILE = "compare.md"
FIGURE_FILE = "figures/compare.png"

EVALUATE, TRAIN = "evaluate", "train"

Progress = Callable[[str, float], None]
"""progress(stage, fraction 0…1)."""


@dataclass(frozen=True)
class CompareSettings:
    """What to compare.

    Attributes:
        flights: evaluation flights per (scenario, controller).
        seed: base seed S.
        duration_scale: factor on every scenario's duration (< 1 cuts the flights short, for
            smoke runs; the references are not compressed).
        controllers, scenarios: names, in table order (default: all).
        jobs: worker processes (1: in this process).
        cluster: address of a Dask scheduler to run on instead (:mod:`.executors`).
    """

    flights: int = 12
    seed: int = 0
    duration_scale: float = 1.0
    controllers: tuple[str, ...] = field(default_factory=lambda: tuple(controllers()))
    scenarios: tuple[str, ...] = field(default_factory=lambda: tuple(scenarios()))
    jobs: int = 2
    cluster: str | None = None

    @property
    def training_seeds(self) -> list[int]:
        """Seeds of the warm start's training flights (after the evaluation seeds)."""
        return [self.seed + self.flights + j for j in range(TRAINING_FLIGHTS)]


@dataclass(frozen=True)
class PlannedFlight:
    """One flight of the plan: its spec and what it is for."""

    spec: FlightSpec
    scenario: str
    controller: str
    role: str = EVALUATE


@dataclass
class Task:
    """One batch for :func:`simulate_batch` (picklable, sent to a worker)."""

    flights: list[PlannedFlight]
    duration_s: float
    initial_weights: np.ndarray | None = None

    @property
    def trains(self) -> bool:
        """Whether the batch holds training flights."""
        return any(f.role == TRAIN for f in self.flights)


def _batch_key(flight: PlannedFlight, duration_s: float) -> tuple:
    """Flights with equal keys can fly in one :func:`simulate_batch` call."""
    p, c = flight.spec.plant, flight.spec.controller
    structure = ((c.formulation, c.rbf, c.vehicle) if isinstance(c, ControllerParams) else ())
    dropouts = ((p.sensor.dropout_rate_hz, p.sensor.dropout_mean_s, p.sensor.dropout_seed)
                if p.sensor.dropout_rate_hz > 0 else None)
    return (type(c).__name__, structure, p.physics_rate_hz, p.sensor.rate_hz, p.sensor.delay_s,
            dropouts, p.ground_effect.model, duration_s)


def _batches(flights: list[PlannedFlight], duration_s: Callable[[str], float],
             weights: Callable[[PlannedFlight], np.ndarray] | None = None) -> list[Task]:
    """Group ``flights`` into tasks; ``weights(flight)`` warm-starts every flight."""
    groups: dict[tuple, list[PlannedFlight]] = {}
    for f in flights:
        groups.setdefault(_batch_key(f, duration_s(f.scenario)), []).append(f)
    return [Task(group, key[-1], None if weights is None
                 else np.stack([weights(f) for f in group]))
            for key, group in groups.items()]


def _mean_weights(learned: list[np.ndarray | None], shape: tuple[int, ...]) -> np.ndarray:
    """Mean of the weights of the training flights that did not fail (zeros if none)."""
    used = [w for w in learned if w is not None]
    return np.mean(used, axis=0) if used else np.zeros(shape)


def _planned(scenario: str, controller: str, seeds: list[int], role: str) -> list[PlannedFlight]:
    sc, entry = scenarios()[scenario], controllers()[controller]
    label = "train" if role == TRAIN else "flight"
    return [PlannedFlight(FlightSpec(name=f"{scenario}/{controller}/{label}{i:02d}",
                                     case=f"{scenario}/{controller}", seed=seed, plant=sc.plant,
                                     controller=entry.params, trajectory=sc.trajectory),
                          scenario, controller, role)
            for i, seed in enumerate(seeds)]


def fly_task(task: Task) -> list[dict]:
    """Worker: fly one batch; one flight row per flight (plus ``final_weights`` for training
    flights), in the order of ``task.flights``."""
    result = simulate_batch([f.spec for f in task.flights], task.duration_s,
                            initial_weights=task.initial_weights)
    rows = []
    for i, (flight, record) in enumerate(zip(task.flights, result.records)):
        row = flight_row(record, flight.spec.plant.vehicle)
        if flight.role == TRAIN:
            row["final_weights"] = result.final_weights[i]
        rows.append(row)
    return rows


class _Runner:
    """Runs tasks on an executor (:mod:`.executors`), submitting follow-up tasks as they
    unlock."""

    def __init__(self, executor: Executor,
                 on_done: Callable[[Task, list[dict]], list[Task]]) -> None:
        self._executor = executor
        self._on_done = on_done

    def run(self, tasks: list[Task]) -> None:
        pending: dict[Future, Task] = {self._executor.submit(fly_task, t): t for t in tasks}
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                task = pending.pop(future)
                for follow in self._on_done(task, future.result()):
                    pending[self._executor.submit(fly_task, follow)] = follow


def run_compare(settings: CompareSettings, progress: Progress | None = None) -> dict:
    """Fly the comparison and return its document (module docstring), without writing it."""
    started = time.perf_counter()
    all_scenarios, all_controllers = scenarios(), controllers()
    evaluation_seeds = [settings.seed + i for i in range(settings.flights)]
    duration = {name: all_scenarios[name].duration_s * settings.duration_scale
                for name in settings.scenarios}
    first: list[PlannedFlight] = []
    warm: list[PlannedFlight] = []
    for s in settings.scenarios:
        for c in settings.controllers:
            flights = _planned(s, c, evaluation_seeds, EVALUATE)
            if all_controllers[c].warm_start:
                warm += flights
                first += _planned(s, c, settings.training_seeds, TRAIN)
            else:
                first += flights
    tasks = sorted(_batches(first, duration.__getitem__), key=lambda t: not t.trains)
    training_tasks = sum(t.trains for t in tasks)
    rows: dict[tuple[str, str], list[dict]] = {}
    learned: dict[tuple[str, str], list[np.ndarray | None]] = {}
    total_s = sum(t.duration_s for t in tasks) + sum(
        t.duration_s for t in _batches(warm, duration.__getitem__))
    done_s = 0.0

    def on_done(task: Task, task_rows: list[dict]) -> list[Task]:
        nonlocal done_s, training_tasks
        for flight, row in zip(task.flights, task_rows):
            if flight.role == TRAIN:
                weights = row.pop("final_weights")
                learned.setdefault((flight.scenario, flight.controller), []).append(
                    weights if row["failure"] is None else None)
            else:
                rows.setdefault((flight.scenario, flight.controller), []).append(row)
        done_s += task.duration_s
        if progress is not None:
            progress("simulate", done_s / total_s)
        if task.trains:
            training_tasks -= 1
            if training_tasks == 0 and warm:
                return _batches(warm, duration.__getitem__, warm_weights)
        return []

    def warm_weights(flight: PlannedFlight) -> np.ndarray:
        params = flight.spec.controller
        shape = (params.rbf.network().n_features, 6)
        return _mean_weights(learned[flight.scenario, flight.controller], shape)

    if progress is not None:
        progress("simulate", 0.0)
    with flight_executor(settings.jobs, settings.cluster) as executor:
        _Runner(executor, on_done).run(tasks)
    sim_time_s = sum(duration[s] for s, _ in rows) * settings.flights + sum(
        duration[s] * len(w) for (s, _), w in learned.items())
    return {
        "schema": SCHEMA,
        "settings": {"flights": settings.flights, "seed": settings.seed,
                     "duration_scale": settings.duration_scale,
                     "training_flights": TRAINING_FLIGHTS,
                     "evaluation_seeds": evaluation_seeds,
                     "training_seeds": settings.training_seeds, "jobs": settings.jobs},
        "controllers": {c: {"description": all_controllers[c].description}
                        for c in settings.controllers},
        "scenarios": {s: {"description": all_scenarios[s].description,
                          "duration_s": duration[s], "near_wall": all_scenarios[s].near_wall,
                          "group": all_scenarios[s].group}
                      for s in settings.scenarios},
        "results": {s: {c: summarize_cell(rows[s, c]) for c in settings.controllers}
                    for s in settings.scenarios},
        "flights": {s: {c: rows[s, c] for c in settings.controllers} for s in settings.scenarios},
        "training": {s: {"controller": c, "seeds": settings.training_seeds,
                         "used": sum(x is not None for x in w),
                         "mean_weights_norm": float(np.linalg.norm(_mean_weights(w, (1,))))}
                     for (s, c), w in learned.items()},
        "wall_time_s": round(time.perf_counter() - started, 3),
        "sim_time_s": round(sim_time_s, 3),
    }


def write_compare(doc: dict, out_dir: Path) -> None:
    """``compare.md``, ``figures/compare.png``, then ``compare.json`` (atomically, last)."""
    from ..analysis.comparison_figure import plot_comparison  # matplotlib only here

    (out_dir / TABLE_FILE).write_text(format_comparison(doc["results"], markdown=True),
                                      encoding="utf-8")
    plot_comparison(doc, out_dir / FIGURE_FILE)
    write_summary_json(doc, out_dir / RESULT_FILE)


def compare(settings: CompareSettings, out_dir: Path,
            progress: Progress | None = None) -> dict:
    """Prepare ``out_dir`` (stale ``compare.json`` removed), fly, write; return the document.

    Raises:
        adaptive_smc.sim.experiment.OutputError: ``out_dir`` cannot be used.
    """
    prepare_output(out_dir, subdirs=("figures",), result_file=RESULT_FILE)
    doc = run_compare(settings, progress)
    write_compare(doc, out_dir)
    return doc
