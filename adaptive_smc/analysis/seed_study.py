"""Headline results as claims over seeds: the numbers the README and docs/results.md state.

One seed's 12 flights is one sample of the turbulence and the sensor noise; a ratio that holds
for it may not hold for the next 12 (seed 21 put the cascaded case 3 at 1.36× case 1 where the
default seed gave 1.29×). So every headline ratio is measured on :data:`SEED_BLOCKS` — disjoint
blocks of flights (``--seed S`` flies seeds S … S + 11) — and stated as the mean with its
spread; a claim ("within 1.5×", "every seed") is printed only as the bound every block meets.

:func:`headline_document` turns the experiment summaries (``summary.json``, per formulation and
seed block) and the controller-comparison documents (``compare.json``, per seed block) into
one JSON-ready document (``docs/results.json``); :func:`readme_block` and
:func:`results_section` render the README's results paragraph and the "Over seeds" section of
docs/results.md from it, so the two cannot disagree (``test_docs_numbers.py`` checks both
against the JSON). No simulation here: ``scripts/make_results.py`` flies.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass

from ..resources import PAPER_CASES
from .comparison import ACCEPTANCE_GROUPS, BASELINE, CANDIDATE, beats, lateral_1norm

SEED_BLOCKS = (0, 12, 24, 36, 48)
"""Base seeds of the blocks (12 flights each: disjoint seeds 0…59); block 0 is the default."""
OPEN, WALL, ADAPTIVE = PAPER_CASES
FORMULATIONS = ("paper", "cascaded")
WALL_SCENARIO = "wall-dip"
NARROW_GAP = "wall-hover-0.15"
MASS_SCENARIOS = ("mass-0.8", "mass-1.2")


@dataclass(frozen=True)
class Spread:
    """Mean, sample standard deviation and range of one quantity over the seed blocks."""

    mean: float
    std: float
    low: float
    high: float

    @classmethod
    def of(cls, values: list[float]) -> Spread:
        """Of ``values`` (one per block; std 0 for a single value)."""
        return cls(statistics.fmean(values), statistics.stdev(values) if len(values) > 1
                   else 0.0, min(values), max(values))

    def text(self, scale: float = 1.0, digits: int = 1) -> str:
        """``mean ± std (low…high)``, each times ``scale``."""
        f = f"{{:.{digits}f}}"
        return (f"{f.format(scale * self.mean)} ± {f.format(scale * self.std)} "
                f"({f.format(scale * self.low)}…{f.format(scale * self.high)})")


def experiment_ratios(summary: dict) -> dict[str, float]:
    """The experiment's headline ratios of one summary: case 3 vs case 2 reduction and case 3
    and case 2 over case 1, per lateral axis (z: the reduction only)."""
    means = {case: summary["cases"][case]["mean"] for case in PAPER_CASES}
    out = {f"reduction_{a}": 1.0 - means[ADAPTIVE][a] / means[WALL][a] for a in "xyz"}
    for a in "xy":
        out[f"case3_over_case1_{a}"] = means[ADAPTIVE][a] / means[OPEN][a]
        out[f"case2_over_case1_{a}"] = means[WALL][a] / means[OPEN][a]
    out["failures"] = float(sum(summary["cases"][c].get("failures", 0) for c in PAPER_CASES))
    return out


def comparison_headlines(doc: dict) -> dict[str, float]:
    """The comparison's headline numbers of one ``compare.json``: near-wall wins of the
    cascaded ASMC over the PID (lower z *and* lateral error, no more failures) among the
    nominal near-wall scenarios, the wall dip's z and x + y [m], the narrow gap's failed flights,
    and z under the mass errors [m]."""
    results = doc["results"]
    nominal = [s for s, info in doc["scenarios"].items()
               if info["near_wall"] and info["group"] in ACCEPTANCE_GROUPS]

    def z(cell: dict) -> float | None:
        return cell["error_1norm"]["z"]

    def wins_on(scenario: str, value) -> bool:
        ours, theirs = results[scenario][CANDIDATE], results[scenario][BASELINE]
        return beats(value(ours), value(theirs), ours["failures"], theirs["failures"])

    wins = sum(wins_on(s, z) and wins_on(s, lateral_1norm) for s in nominal)
    out = {"near_wall_wins": float(wins), "near_wall_scenarios": float(len(nominal))}
    for who in (CANDIDATE, BASELINE):
        dip = results[WALL_SCENARIO][who]
        out[f"{who}_wall_dip_z"] = z(dip)
        out[f"{who}_wall_dip_xy"] = lateral_1norm(dip)
        out[f"{who}_narrow_gap_failures"] = float(results[NARROW_GAP][who]["failures"])
        for scenario in MASS_SCENARIOS:
            out[f"{who}_{scenario}_z"] = z(results[scenario][who])
    smc = [z(results[s]["smc"]) for s in MASS_SCENARIOS]
    out["smc_mass_z"] = None if None in smc else max(smc)
    return out


def _spreads(per_seed: dict[int, dict[str, float]]) -> dict[str, dict]:
    keys = next(iter(per_seed.values())).keys()
    out = {}
    for key in keys:
        values = [per_seed[s][key] for s in per_seed]
        if any(v is None for v in values):
            out[key] = {"per_seed": values, "spread": None}
            continue
        spread = Spread.of(values)
        out[key] = {"per_seed": values, "spread": vars(spread)}
    return out


def headline_document(experiments: dict[str, dict[int, dict]],
                      comparisons: dict[int, dict], flights: int) -> dict:
    """The JSON document of the module docstring. ``experiments[formulation][seed]`` are
    experiment summaries, ``comparisons[seed]`` comparison documents; the first seed's
    per-case means are kept for the README's table."""
    first = min(next(iter(experiments.values())))
    return {
        "flights": flights, "seed_blocks": sorted(next(iter(experiments.values()))),
        "experiment": {f: _spreads({s: experiment_ratios(summary)
                                    for s, summary in sorted(by_seed.items())})
                       for f, by_seed in experiments.items()},
        "default_seed_means": {f: {c: by_seed[first]["cases"][c]["mean"] for c in PAPER_CASES}
                               for f, by_seed in experiments.items()},
        "comparison": _spreads({s: comparison_headlines(doc)
                                for s, doc in sorted(comparisons.items())}),
    }


def _spread(entry: dict) -> Spread:
    return Spread(**entry["spread"])


def _bound_above(value: float, step: float = 0.1) -> float:
    """The smallest multiple of ``step`` at or above ``value`` (a claim every seed meets)."""
    return math.ceil(round(value / step, 6)) * step


def _pct(entry: dict) -> str:
    """A reduction's mean ± std and range in per cent, negative = lower error."""
    s = _spread(entry)
    return (f"−{100 * s.mean:.0f} % ± {100 * s.std:.1f} "
            f"(−{100 * s.high:.0f}…−{100 * s.low:.0f} %)")


def _mm(entry: dict) -> str:
    return _spread(entry).text(1000.0) + " mm"


def _count_range(entry: dict) -> str:
    s = _spread(entry)
    return f"{s.low:.0f}" if s.low == s.high else f"{s.low:.0f}–{s.high:.0f}"


def readme_block(doc: dict) -> str:
    """The README's results paragraph (between its ``generated`` markers)."""
    blocks = doc["seed_blocks"]
    n = doc["flights"]
    lines = ["| formulation | case 1 x / y / z | case 2 x / y / z | case 3 x / y / z |",
             "|---|---|---|---|"]
    for f, means in doc["default_seed_means"].items():
        lines.append(f"| `{f}` | " + " | ".join(
            " / ".join(f"{means[c][a]:.4f}" for a in "xyz") for c in PAPER_CASES) + " |")
    cas, pap = doc["experiment"]["cascaded"], doc["experiment"]["paper"]
    c31 = max(_spread(cas["case3_over_case1_x"]).high, _spread(cas["case3_over_case1_y"]).high)
    c21 = min(_spread(cas["case2_over_case1_y"]).low, _spread(pap["case2_over_case1_y"]).low)
    c21_high = max(_spread(cas["case2_over_case1_x"]).high,
                   _spread(pap["case2_over_case1_x"]).high)
    failures = sum(_spread(e["failures"]).high for e in doc["experiment"].values())
    comp = doc["comparison"]
    wins = _spread(comp["near_wall_wins"])
    total = int(_spread(comp["near_wall_scenarios"]).low)
    lines += [
        "",
        f"The table is seed block 0 ({n} flights per case, seeds 0…{n - 1}). Over {len(blocks)} "
        "disjoint "
        f"seed blocks ({', '.join(str(b) for b in blocks)}: seeds 0…{blocks[-1] + n - 1}), "
        "mean ± standard deviation (range) of the block means: case 3 against case 2, "
        f"`cascaded` x {_pct(cas['reduction_x'])}, y {_pct(cas['reduction_y'])}, "
        f"z {_pct(cas['reduction_z'])}; `paper` x {_pct(pap['reduction_x'])}, "
        f"y {_pct(pap['reduction_y'])}, z {_pct(pap['reduction_z'])}. "
        f"Near the wall the non-adaptive x/y error is {c21:.1f}–{c21_high:.1f}× the "
        "open-space error; the adaptive law removes most of the ground-effect z error in both "
        "formulations and — only in `cascaded`, because the paper's x/y rows never reach the "
        "motors — most of the lateral wall error too: case 3 / case 1 x "
        f"{_spread(cas['case3_over_case1_x']).text(digits=2)}, y "
        f"{_spread(cas['case3_over_case1_y']).text(digits=2)}, within "
        f"{_bound_above(c31):.1f}× on every block. "
        + ("No flight crashed." if failures == 0 else f"Up to {failures:.0f} flights failed."),
        "",
        f"Controller comparison over the same {len(blocks)} blocks: near the wall the cascaded "
        f"ASMC has lower z and lateral error than the PID in {wins.low:.0f}"
        + (f"–{wins.high:.0f}" if wins.high != wins.low else "")
        + f" of the {total} scenarios with the nominal vehicle and sensing "
        f"(wall dip: z {_mm(comp['asmc-cascaded_wall_dip_z'])} against "
        f"{_mm(comp['pid_wall_dip_z'])}, x + y {_mm(comp['asmc-cascaded_wall_dip_xy'])} "
        f"against {_mm(comp['pid_wall_dip_xy'])}); at a 0.15-m gap it crashes "
        f"{_count_range(comp['asmc-cascaded_narrow_gap_failures'])} of {n} flights, the PID "
        f"{_count_range(comp['pid_narrow_gap_failures'])}. Under the mass errors (×0.8 / ×1.2) "
        f"its z error is {_mm(comp['asmc-cascaded_mass-0.8_z'])} / "
        f"{_mm(comp['asmc-cascaded_mass-1.2_z'])} against the PID's "
        f"{_mm(comp['pid_mass-0.8_z'])} / {_mm(comp['pid_mass-1.2_z'])} (the non-adaptive "
        f"SMC up to {_mm(comp['smc_mass_z'])}).",
    ]
    return "\n".join(lines)


def results_section(doc: dict) -> str:
    """docs/results.md's "Over seeds" section: every headline ratio per block and its spread."""
    blocks = doc["seed_blocks"]
    head = "| quantity | " + " | ".join(f"seed {b}" for b in blocks) + " | mean ± std |"
    rule = "|:---|" + "---:|" * (len(blocks) + 1)
    out = ["## Over seeds", "",
           f"Every headline number over {len(blocks)} disjoint blocks of {doc['flights']} "
           "flights (`--seed S` flies seeds S … S + "
           f"{doc['flights'] - 1}); regenerated with the rest of this page by `make results`, "
           "and the README's numbers are rendered from the same `docs/results.json` "
           "(`adaptive_smc/analysis/seed_study.py`).", ""]
    for f, entries in doc["experiment"].items():
        out += [f"### The experiment, `{f}` formulation", "", head, rule]
        for key, entry in entries.items():
            scale, digits = (100.0, 1) if key.startswith("reduction") else (1.0, 2)
            if key == "failures":
                scale, digits = 1.0, 0
            cells = [f"{scale * v:.{digits}f}" for v in entry["per_seed"]]
            spread = _spread(entry)
            unit = " %" if key.startswith("reduction") else ""
            out.append(f"| {key}{unit} | " + " | ".join(cells) + f" | "
                       f"{scale * spread.mean:.{digits}f} ± {scale * spread.std:.{digits}f} |")
        out.append("")
    out += ["### The controller comparison", "", head, rule]
    for key, entry in doc["comparison"].items():
        counts = key.endswith(("wins", "scenarios", "failures"))
        scale, digits = (1.0, 0) if counts else (1000.0, 1)
        cells = ["—" if v is None else f"{scale * v:.{digits}f}" for v in entry["per_seed"]]
        tail = ("—" if entry["spread"] is None else
                f"{scale * _spread(entry).mean:.{digits}f} ± "
                f"{scale * _spread(entry).std:.{digits}f}")
        out.append(f"| {key}{'' if counts else ' [mm]'} | " + " | ".join(cells)
                   + f" | {tail} |")
    return "\n".join(out) + "\n"
