"""The "Controller comparison" section of docs/results.md (``make compare``, ``make results``).

Runs the same as ``adaptive-smc compare --flights N --out results/compare`` and turns its
document into the section: the command, the table, the figure and the checks of issue 5 —
near the wall the cascaded ASMC against the PID baseline in z and lateral error, the mass-error
robustness, and every cell with failed flights — each computed from the measured numbers.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

from adaptive_smc.analysis.comparison import failures_text, format_comparison
from adaptive_smc.sim.compare import FIGURE_FILE, CompareSettings, compare
from adaptive_smc.sim.controllers import TRAINING_FLIGHTS
from adaptive_smc.sim.scenarios import MASS_FACTORS

COMPARE_HEADING = "## Controller comparison"
CANDIDATE, BASELINE = "asmc-cascaded", "pid"
NOMINAL = "wall-dip"


class _Progress:
    """A line on stderr per 10 % done."""

    def __init__(self) -> None:
        self._decile = -1

    def __call__(self, stage: str, fraction: float) -> None:
        if int(10 * fraction) != self._decile:
            self._decile = int(10 * fraction)
            print(f"make_results: compare {stage} {100 * fraction:3.0f} %", file=sys.stderr)


def _mm(value: float | None) -> str:
    return "—" if value is None else f"{1000 * value:.1f}"


def _lateral(cell: dict) -> float | None:
    """Mean |e_x| + mean |e_y| [m] of a cell (None if no flight succeeded)."""
    x, y = cell["error_1norm"]["x"], cell["error_1norm"]["y"]
    return None if x is None or y is None else x + y


def _beats(ours: float | None, theirs: float | None, ours_failed: int,
           theirs_failed: int) -> bool:
    """Lower error with no more failures; a controller with numbers beats one without."""
    if ours is None:
        return False
    if theirs is None:
        return True
    return ours < theirs and ours_failed <= theirs_failed


def _wall_checks(doc: dict) -> tuple[list[str], int, int]:
    """One row per near-wall scenario (candidate vs baseline in z and lateral), the number of
    scenarios where the candidate beats the baseline in both, and the number of scenarios."""
    rows, wins, total = [], 0, 0
    for scenario, info in doc["scenarios"].items():
        if not info["near_wall"]:
            continue
        ours, theirs = doc["results"][scenario][CANDIDATE], doc["results"][scenario][BASELINE]
        z_ok = _beats(ours["error_1norm"]["z"], theirs["error_1norm"]["z"], ours["failures"],
                      theirs["failures"])
        lat_ok = _beats(_lateral(ours), _lateral(theirs), ours["failures"], theirs["failures"])
        wins += z_ok and lat_ok
        total += 1
        rows.append(f"| {scenario} | {_mm(ours['error_1norm']['z'])} / "
                    f"{_mm(theirs['error_1norm']['z'])} | {_mm(_lateral(ours))} / "
                    f"{_mm(_lateral(theirs))} | {failures_text(ours)} / {failures_text(theirs)} "
                    f"| {'yes' if z_ok else 'no'} | {'yes' if lat_ok else 'no'} |")
    return rows, wins, total


def _mass_rows(doc: dict) -> list[str]:
    rows = []
    scenarios = [NOMINAL, *(f"mass-{f:.1f}" for f in MASS_FACTORS)]
    for controller in doc["controllers"]:
        cells = [doc["results"][s][controller] for s in scenarios]
        z = [c["error_1norm"]["z"] for c in cells]
        growth = ["—" if v is None or z[0] is None else f"×{v / z[0]:.1f}" for v in z[1:]]
        rows.append(f"| {controller} | " + " | ".join(
            f"{_mm(v)} ({failures_text(c)})" for v, c in zip(z, cells)) + " | "
            + " / ".join(growth) + " |")
    return rows


def _failure_rows(doc: dict) -> list[str]:
    return [f"| {scenario} | {controller} | {failures_text(cell)} |"
            for scenario, by_controller in doc["results"].items()
            for controller, cell in by_controller.items() if cell["failures"]]


def compare_section(flights: int, out: Path, docs: Path) -> str:
    """Fly the comparison into ``out``, copy its figure into ``docs/figures/``, return the
    Markdown section."""
    print(f"make_results: controller comparison -> {out}", file=sys.stderr)
    doc = compare(CompareSettings(flights=flights), out, progress=_Progress())
    shutil.copyfile(out / FIGURE_FILE, docs / "figures" / "compare.png")
    wall_rows, wins, total = _wall_checks(doc)
    verdict = wins == total
    failures = _failure_rows(doc)
    settings = doc["settings"]
    lines = [
        COMPARE_HEADING, "",
        f"Regenerate with `make compare` (this section only) or `make results` (the whole "
        f"page); the same as `adaptive-smc compare --flights {flights} --out results/compare` "
        f"(writes `compare.md`, `figures/compare.png`, `compare.json`). "
        f"{len(doc['controllers'])} controllers × {len(doc['scenarios'])} scenarios × "
        f"{flights} flights, seeds {settings['seed']}…{settings['seed'] + flights - 1} (flight "
        "*i* of every cell uses seed *i*: every controller meets the same turbulence and noise); "
        f"{doc['sim_time_s']:.0f} s of flight simulated in {doc['wall_time_s']:.0f} s wall time "
        f"on 2 worker processes. `asmc-cascaded-warm` starts from the mean final weights of "
        f"{TRAINING_FLIGHTS} earlier flights of `asmc-cascaded` on the same scenario, seeds "
        f"{settings['training_seeds'][0]}…{settings['training_seeds'][-1]} (never an "
        "evaluation seed).", "",
        "Controllers and scenarios: `adaptive-smc compare --help`; their definitions, the "
        "wall-distance convention (rotor-tip gap) and the dropout model are in "
        "`adaptive_smc/sim/controllers.py`, `adaptive_smc/sim/scenarios.py` and "
        "[models.md](models.md).", "",
        format_comparison(doc["results"], markdown=True),
        "![controller comparison](figures/compare.png)", "",
        "### Near the wall: cascaded ASMC vs PID", "",
        f"Mean error 1-norm [mm], `{CANDIDATE}` / `{BASELINE}`; lateral = x + y. A controller "
        "beats the other on an axis when its error is lower and it failed no more flights.", "",
        "| scenario | z | lateral | failed | ASMC lower z | ASMC lower lateral |",
        "|:---|---:|---:|---:|:---|:---|", *wall_rows, "",
        f"**Verdict: {'holds' if verdict else 'does not hold'}** — the cascaded ASMC beats "
        f"the PID baseline in both z and lateral error in {wins} of the {total} near-wall "
        "scenarios.", "",
        "### Mass error (controllers keep the nominal 0.8-kg model)", "",
        "z error 1-norm [mm] (failed flights) on the near-wall dip, and its growth over the "
        "nominal mass.", "",
        "| controller | nominal | ×0.8 | ×1.2 | growth ×0.8 / ×1.2 |", "|:---|---:|---:|---:|---:|",
        *_mass_rows(doc), "",
        "### Failures", "",
        *(["| scenario | controller | failed |", "|:---|:---|:---|", *failures] if failures
          else ["No flight of any controller failed."]), "",
    ]
    return "\n".join(lines)
