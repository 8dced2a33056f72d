"""Speed of the headless experiment and of one controller step, against baselines measured in
the same run.

Prints:
* the paper's experiment (3 cases × 12 flights × 80 s, RK4 at 500 Hz, odometry 100 Hz), one
  formulation, simulation only and end to end (bags, figures, summary), and its ratio to real
  time; baseline: the same physics stepped one flight at a time (a one-flight plant step,
  measured here and extrapolated to the experiment's step count);
* one controller step (one vehicle), median and p99 over many steps, both formulations;
  baseline: a bare PD attitude/thrust law on the same inputs (prebuilt, untimed).

Usage: ``python benchmarks/bench_experiment.py [--flights N] [--skip-experiment]``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from adaptive_smc.core.controllers.asmc import AdaptiveSlidingModeController, ControllerParams
from adaptive_smc.core.controllers.interface import ReferenceSample, VehicleState
from adaptive_smc.core.plant.simulator import BatchPlant, PlantParams
from adaptive_smc.core.vehicle import GRAVITY_MPS2
from adaptive_smc.params.case_file import load_case
from adaptive_smc.resources import paper_case_files
from adaptive_smc.sim.batch import simulate_batch
from adaptive_smc.sim.experiment import flight_specs, run_experiment


def _timed_steps(step, n: int) -> np.ndarray:
    times = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        step(i)
        times[i] = time.perf_counter() - t0
    return times


def unbatched_plant_step_s(plant: PlantParams, n: int = 300) -> float:
    """Median cost of one physics step (environment, RK4, contact) of one flight, open loop
    from hover (``n`` steps: before the open-loop drift could end the flight)."""
    one = BatchPlant([plant], [0])
    return float(np.median(_timed_steps(lambda i: one.step(), n)))


def hover_states(n: int) -> list[VehicleState]:
    """``n`` one-vehicle states around hover at 1 m (seeded noise), built before any timing:
    the figures are the controller's step, not the building of its input."""
    noise = np.random.default_rng(0).normal(0.0, 0.01, (n, 13))
    return [VehicleState(x[None, 0:3] + [0, 0, 1.0], x[None, 3:6],
                         np.array([[1.0, x[6], x[7], x[8]]]), x[None, 9:12]) for x in noise]


def controller_step_times(formulation: str, n: int = 20000) -> np.ndarray:
    """Per-step wall times [s] of the ASMC's ``update`` for one vehicle on a moving hover
    state (inputs prebuilt: :func:`hover_states`)."""
    ctrl = AdaptiveSlidingModeController([ControllerParams(formulation=formulation)])
    states = hover_states(n)
    ref = ReferenceSample(np.array([[0.0, 0.0, 1.0]]), np.zeros((1, 3)), np.zeros((1, 3)),
                          np.zeros(1), np.zeros(1))
    return _timed_steps(lambda i: ctrl.update(i * 0.01, states[i], ref), n)


def pd_baseline_times(n: int = 20000) -> np.ndarray:
    """A bare PD law on the same prebuilt states, with an array out (what any controller
    step must at least do)."""
    states = hover_states(n)

    def step(i: int) -> None:
        state = states[i]
        e = state.position_m[0] - [0.0, 0.0, 1.0]
        a = -4.0 * e - 3.0 * state.velocity_mps[0]
        np.array([0.8 * (GRAVITY_MPS2 + a[2]), a[0], a[1], 0.0])

    return _timed_steps(step, n)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--flights", type=int, default=12)
    parser.add_argument("--skip-experiment", action="store_true")
    args = parser.parse_args()

    print("== controller step, one vehicle (20 000 steps) ==")
    base = pd_baseline_times()
    print(f"  PD baseline        median {np.median(base) * 1e6:6.1f} µs  "
          f"p99 {np.percentile(base, 99) * 1e6:6.1f} µs")
    for formulation in ("paper", "cascaded"):
        t = controller_step_times(formulation)
        print(f"  ASMC {formulation:9s}     median {np.median(t) * 1e6:6.1f} µs  "
              f"p99 {np.percentile(t, 99) * 1e6:6.1f} µs  "
              f"({np.median(t) / np.median(base):.1f}× the PD baseline; target ≤ 10 µs)")

    if args.skip_experiment:
        return
    cases = [load_case(p) for p in paper_case_files()]
    specs = flight_specs(cases, args.flights, 0)
    duration = cases[0].duration_s
    steps = int(duration * cases[0].plant.physics_rate_hz)
    step_s = unbatched_plant_step_s(cases[0].plant)
    unbatched = step_s * steps * len(specs)
    print(f"\n== experiment: {len(cases)} cases × {args.flights} flights × {duration:.0f} s, "
          f"RK4 {cases[0].plant.physics_rate_hz:.0f} Hz ==")
    print(f"  baseline: a one-flight plant step {step_s * 1e6:.1f} µs → "
          f"{unbatched:.1f} s for the experiment's {steps * len(specs):,} flight-steps "
          "(physics alone, one flight at a time)")
    t0 = time.perf_counter()
    simulate_batch(specs, duration)
    sim_s = time.perf_counter() - t0
    flown = duration * len(specs)
    print(f"  simulation, batched:   {sim_s:6.1f} s  ({flown / sim_s:5.0f}× real time; "
          f"{unbatched / sim_s:.1f}× faster than the unbatched physics baseline)")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run_experiment(cases, args.flights, Path(tmp) / "out", seed=0)
        total_s = time.perf_counter() - t0
    print(f"  end to end (+ bags, figures, summary): {total_s:6.1f} s  "
          f"({flown / total_s:5.0f}× real time; target ≤ 10 s)")


if __name__ == "__main__":
    main()
