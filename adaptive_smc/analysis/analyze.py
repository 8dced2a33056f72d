"""``adaptive-smc analyze``: flight bags → ``summary.json`` + figures (design brief §6).

The bags may come from this package's simulator/recorder or from ``ros2 bag record`` of the
same topics (:func:`adaptive_smc.bag.read_flight_bag`). The output is the experiment's: the
same summary schema (:func:`adaptive_smc.analysis.summary.summarize`) and the same figures
(:func:`adaptive_smc.analysis.figures.plot_all`), so an experiment can be re-analysed from
its bags alone.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from adaptive_smc.analysis.summary import summarize
from adaptive_smc.bag import list_bags, read_flight_bag
from adaptive_smc.core.metrics import flight_duration_s
from adaptive_smc.core.vehicle import VehicleParams
from adaptive_smc.flight_record import FlightRecord

#: ``progress(done, total)``: called after each bag is read.
Progress = Callable[[int, int], None]

#: Read bags in worker processes from this many bags on (below, the pool start-up costs more
#: than it saves: reading one 80-s flight takes ≈ 0.4 s).
POOL_MIN_BAGS = 4

#: Worker processes for reading bags.
POOL_WORKERS = 2

SUMMARY_FILE = "summary.json"


def _read_serially(bags: Sequence[Path], progress: Progress | None) -> list[FlightRecord]:
    records = []
    for done, bag in enumerate(bags, 1):
        records.append(read_flight_bag(bag))
        if progress is not None:
            progress(done, len(bags))
    return records


def pool_context() -> multiprocessing.context.BaseContext:
    """How to start the reader processes.

    ``fork`` when the platform has it and this process runs a single thread: no start-up
    cost, and no need for an ``if __name__ == "__main__"`` guard in the caller's script.
    Otherwise ``spawn`` (forking a multi-threaded process, e.g. one running an rclpy
    executor, can deadlock a child); the caller's main module must then be import-safe.
    """
    if "fork" in multiprocessing.get_all_start_methods() and threading.active_count() == 1:
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("spawn")


def _read_in_pool(bags: Sequence[Path], progress: Progress | None,
                  workers: int) -> list[FlightRecord]:
    context = pool_context()
    records: list[FlightRecord | None] = [None] * len(bags)
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        futures = {pool.submit(read_flight_bag, str(bag)): i for i, bag in enumerate(bags)}
        try:
            for done, future in enumerate(as_completed(futures), 1):
                records[futures[future]] = future.result()
                if progress is not None:
                    progress(done, len(bags))
        except BaseException:
            pool.shutdown(wait=True, cancel_futures=True)
            raise
    return records  # type: ignore[return-value]  # every slot is filled


def read_records(bags: Sequence[str | os.PathLike[str]], *, progress: Progress | None = None,
                 workers: int = POOL_WORKERS) -> list[FlightRecord]:
    """Read bags into records, in the order of ``bags`` whatever order they finish in.

    With at least :data:`POOL_MIN_BAGS` bags and ``workers`` ≥ 2 the bags are read by a pool
    of ``workers`` processes; otherwise in this process.

    Raises:
        adaptive_smc.bag.BagError: a bag cannot be read (the remaining reads are cancelled).
    """
    bags = [Path(bag) for bag in bags]
    if len(bags) >= POOL_MIN_BAGS and workers >= 2:
        return _read_in_pool(bags, progress, workers)
    return _read_serially(bags, progress)


def write_summary_json(summary: dict, path: str | os.PathLike[str]) -> Path:
    """Write ``summary`` as strict JSON (no NaN), atomically: a temporary file in the same
    directory, flushed to disk, then renamed over ``path``. Returns ``path``.

    Raises:
        ValueError: the summary holds NaN or ±inf (``summarize`` gives None instead).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as stream:
            json.dump(summary, stream, indent=2, allow_nan=False)
            stream.write("\n")
            stream.flush()
            os.fsync(stream.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return path


def analyze(paths: Iterable[str | os.PathLike[str]], out_dir: str | os.PathLike[str], *,
            progress: Progress | None = None, vehicle: VehicleParams | None = None,
            figures: bool = True) -> dict:
    """Metrics and figures of the flights in ``paths``.

    Args:
        paths: bag directories, storage files inside bags, or directories searched for bags
            (:func:`adaptive_smc.bag.list_bags`).
        out_dir: output directory; receives ``summary.json`` and ``figures/*.png``.
        progress: called as ``progress(done, total)`` after each bag is read.
        vehicle: vehicle for the effort/saturation metrics (default :class:`VehicleParams`).
        figures: write the figures (``plot_all``).

    Returns:
        The summary (schema of :func:`~adaptive_smc.analysis.summary.summarize`) plus
        ``sim_time_s`` (total flight time in the bags [s]) and ``wall_time_s`` (time this
        analysis took [s]). ``summary.json`` is written last, so its presence means the
        figures are complete.

    Raises:
        ValueError: ``paths`` holds no bag.
        adaptive_smc.bag.BagError: a path is not a bag or a bag cannot be read.
    """
    start = time.perf_counter()
    out_dir = Path(out_dir)
    bags = list_bags(paths)
    if not bags:
        raise ValueError("analyze: no bags given")
    records = read_records(bags, progress=progress)
    summary = summarize(records, vehicle)
    summary["sim_time_s"] = float(sum(flight_duration_s(r) for r in records))
    if figures:
        from adaptive_smc.analysis.figures import plot_all  # matplotlib only when needed

        plot_all(records, summary, out_dir)
    summary["wall_time_s"] = time.perf_counter() - start
    write_summary_json(summary, out_dir / SUMMARY_FILE)
    return summary
