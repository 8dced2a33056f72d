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

from .batch import FlightSpec, simulate_batch
from .controllers import controllers
from .scenarios import scenarios

WARM_UP_S = 0.05
"""Simulated time per warm-up flight [s] (a few odometry samples)."""


def compile_kernels(progress: Callable[[str], None] | None = None) -> float:
    """Fly every (scenario, controller) pair for :data:`WARM_UP_S`; return the wall time [s].

    Args:
        progress: called with the name of each flight before it flies.
    """
    start = time.perf_counter()
    for sc_name, scenario in scenarios().items():
        for ctrl_name, entry in controllers().items():
            if progress is not None:
                progress(f"{sc_name}/{ctrl_name}")
            simulate_batch([FlightSpec(name=f"{sc_name}/{ctrl_name}", case=sc_name, seed=0,
                                       plant=scenario.plant, controller=entry.params,
                                       trajectory=scenario.trajectory)], WARM_UP_S)
    return time.perf_counter() - start
