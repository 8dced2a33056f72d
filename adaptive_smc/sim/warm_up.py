"""Compile every numerical kernel into the on-disk cache before it is needed.

The kernels (:mod:`adaptive_smc.core.jit`) compile on first use; that costs seconds once per
machine and source version, then every process loads them from the cache. ``adaptive-smc
compile`` does it ahead of time — after an install, before timing anything, before starting
nodes whose first message should not wait for the compiler — by flying every controller of the
comparison on every scenario for a few physics steps: that reaches every kernel with the
argument types the simulation, the nodes and the vehicle double pass.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor

from ..analysis.analyze import pool_context
from ..core.jit import CACHE_DIR
from .batch import FlightSpec, simulate_batch
from .controllers import controllers
from .scenarios import scenarios

WARM_UP_S = 0.05
"""Simulated time per warm-up flight [s] (a few odometry samples)."""


def _flight(spec: FlightSpec) -> None:
    simulate_batch([spec], WARM_UP_S)


def compile_kernels(progress: Callable[[str], None] | None = None, workers: int = 2) -> float:
    """Fly every (scenario, controller) pair for :data:`WARM_UP_S`; return the wall time [s].

    The first flight of each controller kind flies first, one per worker process, so that the
    plant and each kind's controller compile side by side (≈ 18 → 12 s on two cores); the
    others then fly here and find almost everything in the cache. Without a writable cache
    (:data:`~adaptive_smc.core.jit.CACHE_DIR` empty) or with ``workers`` 1 everything flies
    here.

    Args:
        progress: called with the name of each flight before it flies.
        workers: processes for the first flights.
    """
    start = time.perf_counter()
    flights = [FlightSpec(name=f"{sc_name}/{ctrl_name}", case=sc_name, seed=0,
                          plant=scenario.plant, controller=entry.params,
                          trajectory=scenario.trajectory)
               for sc_name, scenario in scenarios().items()
               for ctrl_name, entry in controllers().items()]
    first: dict[type, FlightSpec] = {}
    for spec in flights:
        first.setdefault(type(spec.controller), spec)
    flown: set[str] = set()
    if CACHE_DIR and workers > 1 and len(first) > 1:
        with ProcessPoolExecutor(max_workers=min(workers, len(first)),
                                 mp_context=pool_context()) as pool:
            for spec in first.values():
                if progress is not None:
                    progress(spec.name)
            list(pool.map(_flight, first.values()))
        flown = {spec.name for spec in first.values()}
    for spec in flights:
        if spec.name in flown:
            continue
        if progress is not None:
            progress(spec.name)
        _flight(spec)
    return time.perf_counter() - start
