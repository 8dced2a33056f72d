"""Issue 10's figures: one flight, the experiment, a controller step, the comparison — compiled
kernels against the NumPy implementation they replaced.

The NumPy implementation no longer exists in the package (one implementation of each model),
so the baseline is measured *in the same run* from the last NumPy commit (:data:`NUMPY_COMMIT`,
checked out into a temporary ``git worktree`` and run in its own processes): one flight, the
experiment's simulation, the controller steps and ``adaptive-smc experiment --flights 12``.
The machine's speed varies by up to 2× from day to day for unchanged code, so only a same-run
ratio says what the code gained. The issue's absolute targets were set against the NumPy
figures the issue measured (``benchmarks/numpy_baseline.json``), so each target is also read
as the speed-up over NumPy it asks for (≤ 0.4 s for a flight NumPy flew in 19.3 s: ≥ 48×) and
judged on today's same-run ratio. ``compare`` with NumPy takes many minutes: its baseline stays
the recorded figure. Without git history (an installed copy) the recorded figures are all.

Cold figures use an empty kernel cache (a fresh ``ADAPTIVE_SMC_CACHE_DIR``) in a new process;
warm ones a filled cache (a new process that loads the kernels) and, in-process, the second call.

Usage: ``python benchmarks/bench_speed.py [--skip-compare] [--recorded-baseline]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from adaptive_smc.params.case_file import load_case
from adaptive_smc.resources import paper_case_files
from adaptive_smc.sim.batch import simulate_batch
from adaptive_smc.sim.experiment import flight_specs

HERE = Path(__file__).resolve().parent
BASELINE = HERE / "numpy_baseline.json"
ROOT = HERE.parent
ONE_FLIGHT = """
import time
from adaptive_smc.params.case_file import load_case
from adaptive_smc.resources import paper_case_files
from adaptive_smc.sim.experiment import flight_specs
from adaptive_smc.sim.batch import simulate_batch
case = load_case(paper_case_files()[2])
spec = flight_specs([case], 1, 0)
for _ in range(2):
    t0 = time.perf_counter()
    simulate_batch(spec, case.duration_s)
    print(time.perf_counter() - t0, flush=True)
"""


NUMPY_COMMIT = "e4e78b4^"
"""The last commit whose models and laws were NumPy (the compiled kernels came with e4e78b4)."""
NUMPY_FIGURES = """
import json, time
import numpy as np
import adaptive_smc
from bench_experiment import controller_step_times, pd_baseline_times
from adaptive_smc.params.case_file import load_case
from adaptive_smc.resources import paper_case_files
from adaptive_smc.sim.batch import simulate_batch
from adaptive_smc.sim.experiment import flight_specs
out = {"package": adaptive_smc.__file__,
       "pd_median_us": float(np.median(pd_baseline_times())) * 1e6}
for formulation in ("paper", "cascaded"):
    t = controller_step_times(formulation)
    out[formulation + "_median_us"] = float(np.median(t)) * 1e6
    out[formulation + "_p99_us"] = float(np.percentile(t, 99)) * 1e6
cases = [load_case(p) for p in paper_case_files()]
t0 = time.perf_counter()
simulate_batch(flight_specs([cases[2]], 1, 0), cases[2].duration_s)
out["one_flight_in_process_warm_s"] = time.perf_counter() - t0
t0 = time.perf_counter()
simulate_batch(flight_specs(cases, 12, 0), cases[0].duration_s)
out["experiment_simulation_s"] = time.perf_counter() - t0
print(json.dumps(out))
"""


def numpy_figures_now() -> dict[str, float] | None:
    """The NumPy implementation's figures measured now (:data:`NUMPY_COMMIT` in a temporary git
    worktree, its own process); None without the repository's history."""
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "numpy"
        added = subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q",
                                str(tree), NUMPY_COMMIT], capture_output=True, text=True)
        if added.returncode != 0:
            print(f"no same-run NumPy baseline ({added.stderr.strip()}): recorded figures used")
            return None
        try:
            env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
            env["PYTHONPATH"] = os.pathsep.join((str(tree), str(tree / "benchmarks")))
            result = subprocess.run([sys.executable, "-c", NUMPY_FIGURES], cwd=tree, env=env,
                                    check=True, capture_output=True, text=True)
            figures = json.loads(result.stdout.splitlines()[-1])
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "adaptive_smc.cli", "experiment", "--flights",
                            "12", "--out", str(Path(tmp) / "experiment")], cwd=tree, env=env,
                           check=True, capture_output=True)
            figures["experiment_cli_s"] = time.perf_counter() - t0
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)],
                           check=False, capture_output=True)
    if not figures.pop("package").startswith(str(tree)):
        raise RuntimeError("the NumPy baseline imported the working copy, not its worktree")
    return figures


def _env(cache: str | None) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    if cache is not None:
        env["ADAPTIVE_SMC_CACHE_DIR"] = cache
    return env


def one_flight_s(cache: str | None) -> tuple[float, float]:
    """(first call, second call) [s] of one 80-s case-3 flight in a new process."""
    out = subprocess.run([sys.executable, "-c", ONE_FLIGHT], env=_env(cache), check=True,
                         capture_output=True, text=True).stdout.split()
    return float(out[0]), float(out[1])


def command_s(args: list[str], cache: str | None = None) -> float:
    """Wall time [s] of an ``adaptive-smc`` command in a new process."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "adaptive_smc.cli", *args, "--out", tmp],
                       env=_env(cache), check=True, capture_output=True, cwd=ROOT)
        return time.perf_counter() - t0


def experiment_simulation_s(flights: int = 12) -> float:
    """The experiment's simulation alone (3 cases × ``flights``), in this process, warm."""
    cases = [load_case(p) for p in paper_case_files()]
    specs = flight_specs(cases, flights, 0)
    simulate_batch(specs[:1], 0.1)  # load the kernels
    t0 = time.perf_counter()
    simulate_batch(specs, cases[0].duration_s)
    return time.perf_counter() - t0


POOL_SIMULATION = """
import tempfile, time
from pathlib import Path
from adaptive_smc.params.case_file import load_case
from adaptive_smc.resources import paper_case_files
from adaptive_smc.sim.experiment import run_experiment
stages = {}
with tempfile.TemporaryDirectory() as tmp:
    run_experiment([load_case(p) for p in paper_case_files()], 12, Path(tmp),
                   progress=lambda stage, f: stages.setdefault((stage, f), time.perf_counter()))
print(stages[("simulate", 1.0)] - stages[("simulate", 0.0)])
"""


def experiment_pool_simulation_s() -> float:
    """The simulation stage of the experiment as ``adaptive-smc experiment`` flies it, in a new
    process (kernel cache filled): its batches on the local pool of two workers, which load
    the kernels themselves, from the first submission to the last result, as
    ``run_experiment`` reports its stages."""
    out = subprocess.run([sys.executable, "-c", POOL_SIMULATION], env=_env(None), check=True,
                         capture_output=True, text=True).stdout.split()
    return float(out[-1])


def controller_step_us() -> dict[str, float]:
    """Median and p99 [µs] of one ASMC step, one vehicle, both formulations, and the PD
    baseline of :mod:`bench_experiment`."""
    sys.path.insert(0, str(HERE))
    from bench_experiment import controller_step_times, pd_baseline_times

    out = {"pd_median_us": float(np.median(pd_baseline_times())) * 1e6}
    for formulation in ("paper", "cascaded"):
        t = controller_step_times(formulation)
        out[f"{formulation}_median_us"] = float(np.median(t)) * 1e6
        out[f"{formulation}_p99_us"] = float(np.percentile(t, 99)) * 1e6
    return out


def measure(skip_compare: bool) -> dict[str, float]:
    figures: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as cache:
        figures["one_flight_cold_s"], figures["one_flight_in_process_warm_s"] = one_flight_s(
            cache)
        figures["one_flight_cached_s"], _ = one_flight_s(cache)
    figures["experiment_simulation_s"] = experiment_simulation_s()
    figures["experiment_pool_simulation_s"] = experiment_pool_simulation_s()
    figures["experiment_cli_s"] = command_s(["experiment", "--flights", "12"])
    figures.update(controller_step_us())
    if not skip_compare:
        figures["compare_cli_s"] = command_s(["compare", "--flights", "12"])
    return figures


ROWS = (
    ("one_flight_cold_s", "one case-3 flight (80 s), empty cache, first call", "s", None),
    ("one_flight_cached_s", "one case-3 flight, new process, cache filled", "s", None),
    ("one_flight_in_process_warm_s", "one case-3 flight, second call in a process", "s", 0.4),
    ("experiment_simulation_s", "experiment simulation, one batch in one process", "s", 2.0),
    ("experiment_pool_simulation_s", "experiment simulation as `experiment` flies it", "s",
     2.0),
    ("experiment_cli_s", "adaptive-smc experiment --flights 12, end to end", "s", 10.0),
    ("paper_median_us", "controller step, paper, median", "µs", 10.0),
    ("paper_p99_us", "controller step, paper, p99", "µs", 25.0),
    ("cascaded_median_us", "controller step, cascaded, median", "µs", 10.0),
    ("cascaded_p99_us", "controller step, cascaded, p99", "µs", 25.0),
    ("pd_median_us", "bare PD law (same input handling), median", "µs", None),
    ("compare_cli_s", "adaptive-smc compare --flights 12, end to end", "s", 60.0),
)


def report(figures: dict[str, float], baseline: dict, numpy_now: dict[str, float] | None) -> None:
    """Today's figures against NumPy measured now (where it was) and against the issue's
    targets, both as absolute values and as the speed-up over NumPy each target asks for."""
    recorded = baseline.get("figures", {})
    now_base = numpy_now or {}
    print(f"baseline: NumPy at {NUMPY_COMMIT}, measured "
          f"{'in this run' if numpy_now else 'never here'}; recorded: {baseline.get('note', '')}")
    print(f"{'figure':50s} {'now':>10s} {'NumPy now':>11s} {'speed-up':>9s} "
          f"{'NumPy rec.':>11s} {'target':>8s} {'asks':>7s}  met (absolute / speed-up)")
    for key, label, unit, target in ROWS:
        if key not in figures:
            continue
        now, then, base = figures[key], recorded.get(key), now_base.get(key)
        ratio = base / now if base else None
        asks = then / target if (then and target) else None
        verdicts = []
        if target:
            verdicts.append("yes" if now <= target else "no")
            if ratio and asks:
                verdicts.append("yes" if ratio >= asks else "no")
        print(f"{label:50s} {now:8.3g} {unit:2s}"
              f" {f'{base:8.3g} {unit}' if base else '–':>11s}"
              f" {f'{ratio:8.1f}×' if ratio else '–':>9s}"
              f" {f'{then:8.3g} {unit}' if then else '–':>11s}"
              f" {f'≤ {target:g}' if target else '':>8s}"
              f" {f'{asks:5.1f}×' if asks else '':>7s}  {' / '.join(verdicts)}")
    if "one_flight_in_process_warm_s" in figures:
        print(f"one flight: {80.0 / figures['one_flight_in_process_warm_s']:.0f}× real time warm "
              "(target ≥ 200×)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--skip-compare", action="store_true",
                        help="leave out adaptive-smc compare (about a minute)")
    parser.add_argument("--recorded-baseline", action="store_true",
                        help="do not measure the NumPy implementation now (saves ≈ 1–2 min); "
                             "compare with its recorded figures only")
    args = parser.parse_args()
    numpy_now = None if args.recorded_baseline else numpy_figures_now()
    figures = measure(args.skip_compare)
    report(figures, json.loads(BASELINE.read_text()) if BASELINE.exists() else {}, numpy_now)


if __name__ == "__main__":
    main()
