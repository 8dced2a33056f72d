"""The experiment summary (design brief §6): per-case error 1-norms and friends, and its tables.

:func:`summarize` turns flight records into the ``summary.json`` document::

    {"cases": {"<case name>": {
        "formulation": "paper",          # the case's formulation(s), comma-joined if mixed
        "flights": N,
        "error_1norm": {"x": [..N..], "y": [...], "z": [...]},   # paper Fig. 9, m
        "mean": {"x": m, "y": m, "z": m},                        # mean over flights, m
        "rms": {...N per axis...}, "max": {...N per axis...},    # m
        "failed": [..N bools..], "failures": k,
        "names": [...], "seeds": [...],
        "thrust_deviation_rms_n": [...], "torque_rms_nm": [...],
        "saturation_fraction": [...],
        "disturbance": {"x": {"rms_error": r, "correlation": c}, ..., "yaw": {...}}}}}

Cases appear in the order their first record appears; a case's flights are sorted by name
(natural order, so ``flight2`` precedes ``flight10``). Per-case means are over the flights
with a finite value (failed flights included: the ``failed`` list says which they are). The
document is JSON-ready: a non-finite number (a metric without data, a correlation of a
constant estimate) is ``None``. The experiment runner adds ``wall_time_s``/``sim_time_s``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable, Sequence

import numpy as np

from adaptive_smc.analysis.tables import markdown_table, text_table
from adaptive_smc.core.metrics import (
    AXES,
    DISTURBANCE_COMPONENTS,
    FlightMetrics,
    flight_metrics,
)
from adaptive_smc.core.vehicle import VehicleParams
from adaptive_smc.flight_record import FlightRecord

_MISSING = "n/a"


# --------------------------------------------------------------------------- helpers


def _natural_key(name: str) -> list[str | int]:
    """Sort key comparing digit runs numerically: ``flight2`` < ``flight10``."""
    parts = re.split(r"(\d+)", name)
    return [int(part) if i % 2 else part for i, part in enumerate(parts)]


def group_by_case(records: Iterable[FlightRecord]) -> dict[str, list[FlightRecord]]:
    """Records grouped by ``record.case`` in first-appearance order, each group sorted by name."""
    groups: dict[str, list[FlightRecord]] = {}
    for record in records:
        groups.setdefault(record.case, []).append(record)
    return {case: sorted(group, key=lambda r: _natural_key(r.name))
            for case, group in groups.items()}


def _finite_or_none(value: float) -> float | None:
    """``value`` as a float, or None if it is NaN/±inf (strict JSON has neither)."""
    value = float(value)
    return value if math.isfinite(value) else None


def _mean(values: Sequence[float | None]) -> float | None:
    """Mean of the finite values, None if there are none."""
    finite = [v for v in values if v is not None and math.isfinite(v)]
    return float(np.mean(finite)) if finite else None


def _column(metrics: Sequence[FlightMetrics], get: Callable[[FlightMetrics], float]
            ) -> list[float | None]:
    """One number per flight, JSON-ready."""
    return [_finite_or_none(get(m)) for m in metrics]


def _per_axis(metrics: Sequence[FlightMetrics], attribute: str) -> dict[str, list[float | None]]:
    """``{axis: [value per flight]}`` of a per-axis FlightMetrics attribute."""
    return {axis: _column(metrics, lambda m, a=axis: getattr(m, attribute)[a]) for axis in AXES}


def _formulation(records: Sequence[FlightRecord]) -> str:
    """The case's formulation; several distinct ones are joined by commas."""
    return ",".join(dict.fromkeys(r.formulation for r in records))


def _disturbance(metrics: Sequence[FlightMetrics]) -> dict[str, dict[str, float | None]]:
    """Per component, the mean over flights of Δ̂-vs-Δ RMS error and correlation."""
    return {component: {key: _mean(_column(metrics, lambda m, c=component, k=key:
                                            m.disturbance[c][k]))
                        for key in ("rms_error", "correlation")}
            for component in DISTURBANCE_COMPONENTS}


def _case_summary(records: Sequence[FlightRecord], vehicle: VehicleParams | None) -> dict:
    """The summary entry of one case (records already sorted)."""
    metrics = [flight_metrics(record, vehicle) for record in records]
    error_1norm = _per_axis(metrics, "error_1norm")
    failed = [bool(m.failed) for m in metrics]
    return {
        "formulation": _formulation(records),
        "flights": len(records),
        "error_1norm": error_1norm,
        "mean": {axis: _mean(values) for axis, values in error_1norm.items()},
        "rms": _per_axis(metrics, "error_rms"),
        "max": _per_axis(metrics, "error_max"),
        "failed": failed,
        "failures": sum(failed),
        "names": [r.name for r in records],
        "seeds": [int(r.seed) for r in records],
        "thrust_deviation_rms_n": _column(metrics, lambda m: m.thrust_deviation_rms_n),
        "torque_rms_nm": _column(metrics, lambda m: m.torque_rms_nm),
        "saturation_fraction": _column(metrics, lambda m: m.saturation_fraction),
        "disturbance": _disturbance(metrics),
    }


# --------------------------------------------------------------------------- public API


def summarize(records: Sequence[FlightRecord], vehicle: VehicleParams | None = None) -> dict:
    """Summarise flights per case in the ``summary.json`` schema (see the module docstring).

    Args:
        records: flights of any cases, in any order.
        vehicle: vehicle for the effort/saturation metrics (default :class:`VehicleParams`).

    Returns:
        ``{"cases": {case: entry}}``; every number finite or None, so ``json.dumps`` gives
        strict JSON.
    """
    return {"cases": {case: _case_summary(group, vehicle)
                      for case, group in group_by_case(records).items()}}


def reduction_vs(summary: dict, case: str, baseline: str) -> dict[str, float]:
    """Relative reduction of ``case``'s mean 1-norm against ``baseline``'s, per axis.

    ``1 − mean_case / mean_baseline``: 0.45 means 45 % lower error than the baseline, a
    negative value a higher one. NaN where a mean is missing or the baseline's is 0.

    Raises:
        KeyError: ``case`` or ``baseline`` is not in the summary.
    """
    cases = summary["cases"]
    ours, theirs = cases[case]["mean"], cases[baseline]["mean"]
    out = {}
    for axis in AXES:
        a, b = ours.get(axis), theirs.get(axis)
        out[axis] = (float("nan") if a is None or b is None or not b
                     else float(1.0 - a / b))
    return out


def _number(value: float | None, digits: int = 4) -> str:
    """A fixed-point number, or ``n/a``."""
    if value is None or not math.isfinite(value):
        return _MISSING
    return f"{value:.{digits}f}"


def _percent(value: float) -> str:
    """A signed percentage with one decimal, or ``n/a``."""
    return _MISSING if not math.isfinite(value) else f"{100.0 * value:+.1f}%"


def _table_rows(summary: dict, baseline: str | None) -> tuple[list[str], list[list[str]]]:
    """Header and rows (as strings) shared by the text and Markdown tables."""
    header = ["case", "formulation", "flights",
              *(f"1-norm {axis} [m]" for axis in AXES), "failed"]
    if baseline is not None:
        header += [f"red. {axis}" for axis in AXES]
    rows = []
    for case, entry in summary["cases"].items():
        row = [case, entry.get("formulation", ""), str(entry.get("flights", 0)),
               *(_number(entry["mean"].get(axis)) for axis in AXES),
               f"{sum(entry.get('failed', []))}/{entry.get('flights', 0)}"]
        if baseline == case:
            row += ["base"] * len(AXES)
        elif baseline is not None:
            row += [_percent(v) for v in reduction_vs(summary, case, baseline).values()]
        rows.append(row)
    return header, rows


def _baseline_note(baseline: str | None) -> str:
    return ("" if baseline is None else
            f"red. = reduction of the mean 1-norm vs {baseline} (positive = lower error)")


def format_table(summary: dict, baseline: str | None = None) -> str:
    """Fixed-width text table, one row per case: formulation, flights, mean 1-norm x/y/z [m]
    (4 decimals), failed flights. With ``baseline`` (a case name), also the reduction of each
    axis' mean 1-norm against it (:func:`reduction_vs`)."""
    lines = text_table(*_table_rows(summary, baseline))
    note = _baseline_note(baseline)
    return "\n".join(lines + ([note] if note else [])) + "\n"


def format_markdown_table(summary: dict, baseline: str | None = None) -> str:
    """The :func:`format_table` table as a GitHub-flavoured Markdown table (for the docs)."""
    lines = markdown_table(*_table_rows(summary, baseline))
    note = _baseline_note(baseline)
    return "\n".join(lines + ([f"\n{note}"] if note else [])) + "\n"
