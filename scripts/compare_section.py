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

from adaptive_smc.analysis.comparison import (
    ACCEPTANCE_GROUPS,
    BASELINE,
    CANDIDATE,
    beats,
    failures_text,
    format_comparison,
    lateral_1norm,
)
from adaptive_smc.sim.compare import FIGURE_FILE, CompareSettings, compare
from adaptive_smc.sim.controllers import TRAINING_FLIGHTS, controllers
from adaptive_smc.sim.scenarios import DROPOUTS, MASS_FACTORS, longest_outage_s, scenarios

COMPARE_HEADING = "## Controller comparison"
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


def _wall_checks(doc: dict, acceptance: bool) -> tuple[list[str], int, int]:
    """One row per near-wall scenario in (or, with ``acceptance`` False, outside) the acceptance
    groups: candidate vs baseline in z and lateral; the number of scenarios where the candidate
    beats the baseline in both, and the number of scenarios."""
    rows, wins, total = [], 0, 0
    for scenario, info in doc["scenarios"].items():
        if not info["near_wall"] or (info["group"] in ACCEPTANCE_GROUPS) != acceptance:
            continue
        ours, theirs = doc["results"][scenario][CANDIDATE], doc["results"][scenario][BASELINE]
        z_ok = beats(ours["error_1norm"]["z"], theirs["error_1norm"]["z"], ours["failures"],
                     theirs["failures"])
        lat_ok = beats(lateral_1norm(ours), lateral_1norm(theirs), ours["failures"],
                       theirs["failures"])
        wins += z_ok and lat_ok
        total += 1
        rows.append(f"| {scenario} | {_mm(ours['error_1norm']['z'])} / "
                    f"{_mm(theirs['error_1norm']['z'])} | {_mm(lateral_1norm(ours))} / "
                    f"{_mm(lateral_1norm(theirs))} | {failures_text(ours)} / "
                    f"{failures_text(theirs)} "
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
    rows = []
    for scenario, by_controller in doc["results"].items():
        for controller, cell in by_controller.items():
            if not cell["failures"]:
                continue
            saturated = cell["saturated_error_1norm"]
            note = ("" if saturated["x"] is None else "the saturated flights flew to the end: "
                    "1-norm x / y / z " + " / ".join(_mm(saturated[a]) for a in "xyz") + " mm")
            rows.append(f"| {scenario} | {controller} | {failures_text(cell)} | {note} |")
    return rows


def _relative_change(doc: dict, ours: str, theirs: str) -> list[float]:
    """Per scenario where both succeeded, 3-D RMS error of ``ours`` / ``theirs`` − 1."""
    out = []
    for by_controller in doc["results"].values():
        a, b = by_controller[ours]["error_rms_m"], by_controller[theirs]["error_rms_m"]
        if a is not None and b is not None:
            out.append(a / b - 1.0)
    return out


def _growth(doc: dict, controller: str) -> str:
    """"×a / ×b": z 1-norm with the mass errors over the nominal one."""
    nominal = doc["results"][NOMINAL][controller]["error_1norm"]["z"]
    ratios = [doc["results"][f"mass-{f:.1f}"][controller]["error_1norm"]["z"]
              for f in MASS_FACTORS]
    return " / ".join("—" if r is None or nominal is None else f"×{r / nominal:.1f}"
                      for r in ratios)


def _growth_sentence(doc: dict) -> str:
    mass = [f"mass-{f:.1f}" for f in MASS_FACTORS]
    failed = {c: sum(doc["results"][m][c]["failures"] for m in mass) for c in doc["controllers"]}
    worse = [m for m in mass if doc["results"][m][CANDIDATE]["error_1norm"]["z"]
             > doc["results"][m][BASELINE]["error_1norm"]["z"]]
    verdict = (f"`{CANDIDATE}`'s z error is above `{BASELINE}`'s on {', '.join(worse)}"
               if worse else f"`{CANDIDATE}`'s z error stays below `{BASELINE}`'s on both")
    return (f"the z error of `{CANDIDATE}` grows {_growth(doc, CANDIDATE)} "
            f"({failed[CANDIDATE]} failed flights), of `{BASELINE}` {_growth(doc, BASELINE)} "
            f"({failed[BASELINE]}), of the non-adaptive `smc` {_growth(doc, 'smc')} "
            f"({failed['smc']}); {verdict}. A constant weight error is what the bias neuron "
            "(an integral of S), the e-modification (a leak that fades with |S|, so no steady "
            "bias) and the composite term (the mass error shows directly in the measured "
            "acceleration) are for — docs/control-law.md, \"Adaptation law\" and \"Composite "
            "adaptation\".")


def _dropout_outcome(doc: dict, name: str) -> str:
    """"`name` (longest outage … ms): k of n flights failed"."""
    longest = longest_outage_s(scenarios()[name].plant.sensor, doc["scenarios"][name]["duration_s"])
    cells = doc["results"][name].values()
    return (f"`{name}` (longest outage {1000 * longest:.0f} ms): "
            f"{sum(c['failures'] for c in cells)} of {sum(c['flights'] for c in cells)} "
            "flights failed")


def _observations(doc: dict) -> list[str]:
    """Measured remarks that the tables do not spell out."""
    warm = _relative_change(doc, "asmc-cascaded-warm", CANDIDATE)
    pos = _relative_change(doc, "asmc-cascaded-pos", CANDIDATE)
    landing = doc["results"]["takeoff-landing"]
    law = controllers()[CANDIDATE].params.adaptation
    leak = law.sigma_modification * law.rate[0]
    leak_text = (f"σ-modification (σγ = {leak:.2g} 1/s on x, y, z)" if law.leakage == "sigma"
                 else f"{law.leakage.replace('_', '-')} (σγ|S| = {leak:.2g} 1/s per m/s of "
                 "|S| on x, y, z)")
    composite_text = (f"; composite term κ = {law.prediction_weight[0]:g} s, W = "
                      f"({law.prediction_filter_radps:g}/(p + {law.prediction_filter_radps:g}))"
                      f"^{law.prediction_filter_order}" if law.prediction_weight[0] > 0.0 else "")
    lines = [
        "* The `wall-dip` rows of `smc` and `asmc-cascaded` are the flights of cases 2 and 3 "
        "of the experiment above in the `cascaded` formulation, `asmc-paper` those of case 3 "
        "in the `paper` formulation: same case files, same seeds, the same numbers.",
        f"* Warm start: over the {len(warm)} scenarios where both flew, the RMS error of "
        f"`asmc-cascaded-warm` differs from the cold start's by {100 * min(warm):+.1f} % … "
        f"{100 * max(warm):+.1f} % (median {100 * sorted(warm)[len(warm) // 2]:+.1f} %). The "
        f"update law (γ = {law.rate[0]:g} on x, y, z; leak: {leak_text}{composite_text}) moves "
        "the weights to "
        "what the flight needs within seconds, so mostly the first seconds differ; the short "
        "take-off/landing shows it most (z "
        f"{_mm(landing[CANDIDATE]['error_1norm']['z'])} → "
        f"{_mm(landing['asmc-cascaded-warm']['error_1norm']['z'])} mm).",
        f"* The network on [velocity, position] is worse than on the velocity alone in "
        f"{sum(c > 0 for c in pos)} of {len(pos)} scenarios (RMS {100 * min(pos):+.0f} % … "
        f"{100 * max(pos):+.0f} %), probably because the same 40 neurons then cover a 9-D box "
        "instead of a 6-D one, so fewer of them are active at any state.",
        f"* Mass error: {_growth_sentence(doc)}",
        "* Dropouts: the N flights of a scenario share one outage schedule (seeded per "
        "scenario, `docs/design.md`), so a fatal outage is met by every flight and every "
        "controller: the failure count of a dropout row is one realisation of the outages, "
        "not N. While odometry is lost every controller here holds its rotor command — its "
        "attitude loop runs on the odometry too (a PX4 would keep its attitude loop on the "
        "IMU). " + "; ".join(_dropout_outcome(doc, name) for name in DROPOUTS
                             if name in doc["results"]) + ".",
    ]
    return lines


def compare_section(flights: int, out: Path, docs: Path) -> str:
    """Fly the comparison into ``out``, copy its figure into ``docs/figures/``, return the
    Markdown section."""
    print(f"make_results: controller comparison -> {out}", file=sys.stderr)
    doc = compare(CompareSettings(flights=flights), out, progress=_Progress())
    shutil.copyfile(out / FIGURE_FILE, docs / "figures" / "compare.png")
    return render_section(doc)


def render_section(doc: dict) -> str:
    """The Markdown section of a ``compare.json`` document."""
    flights = doc["settings"]["flights"]
    wall_rows, wins, total = _wall_checks(doc, acceptance=True)
    other_rows, other_wins, other_total = _wall_checks(doc, acceptance=False)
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
        "scenarios with the nominal vehicle and sensing.", "",
        "The same comparison on the near-wall dip with a mass error or degraded odometry (not "
        f"part of the check above): the ASMC is ahead in both in {other_wins} of "
        f"{other_total}.", "",
        "| scenario | z | lateral | failed | ASMC lower z | ASMC lower lateral |",
        "|:---|---:|---:|---:|:---|:---|", *other_rows, "",
        "### Mass error (controllers keep the nominal 0.8-kg model)", "",
        "z error 1-norm [mm] (failed flights) on the near-wall dip, and its growth over the "
        "nominal mass.", "",
        "| controller | nominal | ×0.8 | ×1.2 | growth ×0.8 / ×1.2 |", "|:---|---:|---:|---:|---:|",
        *_mass_rows(doc), "",
        "### Failures", "",
        *(["| scenario | controller | failed | note |", "|:---|:---|:---|:---|", *failures]
          if failures else ["No flight of any controller failed."]), "",
        "### Observations", "", *_observations(doc), "",
    ]
    return "\n".join(lines)
