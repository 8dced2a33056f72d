"""Regenerate docs/results.md and docs/figures/: the paper's experiment, the comparison.

Run by ``make results`` (``.venv/bin/python scripts/make_results.py``, both parts) and
``make compare`` (``--part compare``). Part ``paper`` flies the three shipped cases × 12 flights
with ``--formulation paper`` and ``cascaded`` (the same as ``adaptive-smc experiment --flights 12
--formulation F --out results/F``), then writes the tables, the acceptance checks of the
experiment and the disturbance-tracking numbers. Part ``compare`` runs ``adaptive-smc compare
--flights 12 --out results/compare`` and writes the "Controller comparison" section with its
checks. A part that is not rerun keeps its text from the existing docs/results.md.
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
from pathlib import Path

from compare_section import COMPARE_HEADING, compare_section

from adaptive_smc.analysis.summary import format_markdown_table, reduction_vs
from adaptive_smc.params.case_file import load_case
from adaptive_smc.resources import PAPER_CASES, paper_case_files
from adaptive_smc.sim.experiment import run_experiment

ROOT = Path(__file__).resolve().parents[1]
OPEN, WALL, ADAPTIVE = PAPER_CASES
COMPONENTS = ("x", "y", "z", "roll", "pitch", "yaw")


def _checks(summaries: dict[str, dict]) -> list[str]:
    """The experiment's acceptance criteria, each with its measured value and verdict."""
    lines = []
    for formulation, summary in summaries.items():
        means = {case: summary["cases"][case]["mean"] for case in PAPER_CASES}
        for axis in ("x", "y"):
            ratio = means[WALL][axis] / means[OPEN][axis]
            lines.append(f"| {formulation} | wall/non-adaptive {axis} error vs open space | "
                         f"{ratio:.1f}× larger | > 1.5× | {'pass' if ratio > 1.5 else 'FAIL'} |")
        cut = reduction_vs(summary, ADAPTIVE, WALL)
        lines.append(f"| {formulation} | adaptive cuts the z 1-norm vs case 2 | "
                     f"{100 * cut['z']:.0f} % | ≥ 40 % | {'pass' if cut['z'] >= 0.4 else 'FAIL'} |")
        if formulation == "cascaded":
            for axis in ("x", "y"):
                ok = cut[axis] >= 0.3
                lines.append(f"| cascaded | adaptive cuts the {axis} 1-norm vs case 2 | "
                             f"{100 * cut[axis]:.0f} % | ≥ 30 % | {'pass' if ok else 'FAIL'} |")
        failed = sum(summary["cases"][c].get("failures", 0) for c in PAPER_CASES)
        lines.append(f"| {formulation} | flights that crashed or diverged | {failed} | 0 | "
                     f"{'pass' if failed == 0 else 'FAIL'} |")
    return lines


def _disturbance_table(summaries: dict[str, dict]) -> list[str]:
    lines = ["| formulation | " + " | ".join(COMPONENTS) + " |",
             "|:---|" + "---:|" * len(COMPONENTS)]
    for formulation, summary in summaries.items():
        dist = summary["cases"][ADAPTIVE]["disturbance"]

        def cell(c: str, d: dict = dist) -> str:
            rms, corr = d[c]["rms_error"], d[c]["correlation"]
            corr_text = "n/a" if corr is None or not math.isfinite(corr) else f"{corr:.2f}"
            return f"{rms:.3f} / {corr_text}"
        lines.append(f"| {formulation} | " + " | ".join(cell(c) for c in COMPONENTS) + " |")
    return lines


def _paper_part(flights: int, out_root: Path) -> str:
    """Fly the paper's experiment in both formulations; the paper part of docs/results.md."""
    cases = [load_case(p) for p in paper_case_files()]
    summaries = {}
    for formulation in ("paper", "cascaded"):
        out = out_root / formulation
        print(f"make_results: {formulation} formulation -> {out}", file=sys.stderr)
        result = run_experiment([c.with_formulation(formulation) for c in cases], flights,
                                out, seed=0)
        summaries[formulation] = result.summary
        figures = ROOT / "docs" / "figures" / formulation
        shutil.rmtree(figures, ignore_errors=True)
        shutil.copytree(out / "figures", figures)

    doc = ["# Results: the paper's experiment in simulation", "",
           "Regenerate with `make results` (this part ≈ 1–2 min, the whole page with the "
           "controller comparison ≈ 5–8 min). Each formulation is the same as "
           f"`adaptive-smc experiment --flights {flights} --formulation F --out results/F`"
           " on the three shipped cases (`config/case*.yaml`), seeds 0…11 (flight *i* of every "
           "case uses seed *i*). Error 1-norm = mean |e| over the 80 s flight (paper Fig. 9), "
           "averaged over the flights; *red.* = reduction against case 2 (wall, non-adaptive).",
           ""]
    for formulation, summary in summaries.items():
        doc += [f"## `{formulation}` formulation", "",
                format_markdown_table(summary, baseline=WALL),
                f"Wall time {summary['wall_time_s']:.1f} s for {summary['sim_time_s']:.0f} s "
                "of flight (simulation, 36 bags, figures).", "",
                f"![error norms](figures/{formulation}/error_norms.png)", "",
                f"![case 3 tracking](figures/{formulation}/tracking_{ADAPTIVE}.png)", "",
                f"![case 3 disturbance](figures/{formulation}/disturbance_{ADAPTIVE}.png)", ""]
    doc += ["## Acceptance checks", "", "| formulation | check | measured | required | verdict |",
            "|:---|:---|---:|---:|:---|", *_checks(summaries), "",
            "## Disturbance estimate vs the true disturbance (case 3)", "",
            "RMS of (estimate − truth) / Pearson correlation, per component, mean over the 12 "
            "flights (x, y, z in m/s²; roll, pitch, yaw in rad/s²). In the `paper` "
            "formulation the x and y columns estimate the slack inputs u5, u6 (Eq. (18)), not "
            "the force — the formulation's known limit — so they do not follow the truth.", "",
            *_disturbance_table(summaries), "",
            "Figures of cases 1 and 2 (tracking per axis, like the paper's Figs. 5–6) are in "
            "`docs/figures/<formulation>/`.", ""]
    return "\n".join(doc)


def _existing_parts(path: Path) -> tuple[str, str]:
    """(paper part, comparison part) of the current docs/results.md ("" where missing)."""
    text = path.read_text(encoding="utf-8") if path.exists() else ""
    head, found, tail = text.partition(COMPARE_HEADING)
    return head.rstrip("\n") + "\n", (found + tail) if found else ""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--flights", type=int, default=12)
    parser.add_argument("--out", type=Path, default=ROOT / "results")
    parser.add_argument("--part", choices=("all", "paper", "compare"), default="all",
                        help="what to regenerate (the rest of docs/results.md is kept)")
    args = parser.parse_args()
    results = ROOT / "docs" / "results.md"
    paper, comparison = _existing_parts(results)
    if args.part in ("all", "paper"):
        paper = _paper_part(args.flights, args.out)
    if args.part in ("all", "compare"):
        comparison = compare_section(args.flights, args.out / "compare", ROOT / "docs")
    results.write_text(paper + ("\n" + comparison if comparison else ""), encoding="utf-8")
    print("make_results: wrote docs/results.md", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
