"""Metrics of a SITL flight by phase: take-off transient, hold, periodic dip.

The controller publishes ``controller/reference`` only while it is engaged, stamped with the
odometry sample it answers, so in a flight record (:func:`adaptive_smc.bag.read_flight_bag`)
the first row with a reference is the hand-over (plan time 0) and the phases follow from the
flight plan's timing (:mod:`adaptive_smc.core.flight_plan`): take-off ``[0, spool_s +
climb_s]``, then the trajectory's own phases
(:meth:`~adaptive_smc.core.trajectories.HoldThenDip.phases`) shifted by that.

* ``takeoff_max_error_m`` — max ‖p − p_r‖ (Euclidean) from the hand-over over the spool-up,
  the climb and the first ``settle_s`` after it;
* ``hold_mean_error_m`` — mean |e| per axis over the hold, from ``settle_s`` after the climb on;
* ``dip_mean_error_m`` — mean |e| per axis over the dip (the paper's error 1-norm).

The error is against the autopilot's own estimate (``vehicle/odom``), the only position a SITL
or real vehicle without motion capture has.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..flight_record import FlightRecord
from ..params.nodes import CONTROLLER_SCHEMA
from ..params.schema import flatten_mapping

AXES = ("x", "y", "z")
SETTLE_S = 5.0
"""Time after the climb that still counts as the take-off transient [s]."""


@dataclass(frozen=True)
class SitlPlan:
    """The timing the metrics need: climb, mission length and the trajectory's phases [s]."""

    climb_s: float
    mission_s: float
    phases: dict[str, tuple[float, float]]
    spool_s: float = 0.0

    @property
    def takeoff_s(self) -> float:
        """Hand-over to the start of the trajectory [s]."""
        return self.spool_s + self.climb_s


def plan_from_files(files: Sequence[Path]) -> SitlPlan:
    """The controller's flight plan from its params files (later files override earlier)."""
    values: dict[str, Any] = {}
    for path in files:
        doc = yaml.safe_load(Path(path).read_text(encoding="utf-8")) or {}
        section = (doc.get("controller") or {}).get("ros__parameters") or {}
        values.update(flatten_mapping(section))
    known, _ = CONTROLLER_SCHEMA.split_known(values)
    trajectory = CONTROLLER_SCHEMA.build(known).reference.trajectory()
    mission_s = float(values.get("mission.duration_s", 0.0))
    phases = trajectory.phases() if hasattr(trajectory, "phases") else {}
    return SitlPlan(float(values.get("mission.climb_s", 4.0)), mission_s, phases,
                    float(values.get("mission.spool_s", 0.0)))


def _mean_abs(e: np.ndarray) -> dict[str, float] | None:
    if e.shape[0] == 0:
        return None
    return {axis: float(v) for axis, v in zip(AXES, np.mean(np.abs(e), axis=0))}


def phase_metrics(record: FlightRecord, plan: SitlPlan,
                  settle_s: float = SETTLE_S) -> dict[str, Any]:
    """The phase metrics of one flight (module docstring); None where a phase has no samples."""
    position = record.series.get("position_m")
    reference = record.series.get("reference_position_m")
    if position is None or reference is None:
        return {"takeoff_max_error_m": None, "hold_mean_error_m": None, "dip_mean_error_m": None}
    rows = np.flatnonzero(~np.isnan(reference).any(axis=1) & ~np.isnan(position).any(axis=1))
    if rows.size == 0:
        return {"takeoff_max_error_m": None, "hold_mean_error_m": None, "dip_mean_error_m": None}
    t = (record.stamp_ns[rows] - record.stamp_ns[rows[0]]) * 1e-9
    e = position[rows] - reference[rows]
    takeoff = t <= plan.takeoff_s + settle_s
    out: dict[str, Any] = {
        "takeoff_max_error_m": float(np.max(np.linalg.norm(e[takeoff], axis=1)))
        if takeoff.any() else None}
    for name in ("hold", "dip"):
        window = plan.phases.get(name)
        if window is None:
            out[f"{name}_mean_error_m"] = None
            continue
        start = window[0] + plan.takeoff_s + (settle_s if name == "hold" else 0.0)
        end = window[1] + plan.takeoff_s
        out[f"{name}_mean_error_m"] = _mean_abs(e[(t >= start) & (t <= end)])
    return out


def mission_only(record: FlightRecord, plan: SitlPlan) -> FlightRecord:
    """A copy of ``record`` whose reference is kept only from the hand-over to the start of the
    landing, so the ``fly``-schema error norms cover the flown plan: in the landing the
    reference deliberately goes on below the ground until the touchdown."""
    reference = record.series.get("reference_position_m")
    if reference is None:
        return record
    rows = np.flatnonzero(~np.isnan(reference).any(axis=1))
    if rows.size == 0:
        return record
    t = (record.stamp_ns - record.stamp_ns[rows[0]]) * 1e-9
    trimmed = reference.copy()
    trimmed[t > plan.takeoff_s + plan.mission_s] = np.nan
    series = dict(record.series, reference_position_m=trimmed)
    return replace(record, series=series)


def mean_over_runs(runs: Sequence[Mapping[str, Any]], key: str) -> dict[str, float] | None:
    """Mean over the runs that have ``key`` (a per-axis dict) — for tables."""
    values = [r[key] for r in runs if r.get(key)]
    if not values:
        return None
    return {axis: float(np.mean([v[axis] for v in values])) for axis in AXES}


def across_runs(runs: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The runs together: how many engaged / landed / disarmed, the worst take-off and the
    mean hold and dip errors per axis (``summary.json`` → ``sitl.all``)."""
    takeoff = [r["takeoff_max_error_m"] for r in runs if r.get("takeoff_max_error_m") is not None]
    return {"runs": len(runs),
            **{key: sum(1 for r in runs if r.get(key)) for key in ("engaged", "landed",
                                                                  "disarmed")},
            "left_running": sum(1 for r in runs if r.get("left_running")),
            "takeoff_max_error_m": max(takeoff) if takeoff else None,
            "hold_mean_error_m": mean_over_runs(runs, "hold_mean_error_m"),
            "dip_mean_error_m": mean_over_runs(runs, "dip_mean_error_m")}


def axes_mm(values: Mapping[str, float] | None) -> str:
    """``x / y / z`` of a per-axis error in millimetres (``-`` when absent), for one-liners."""
    return "-" if not values else " / ".join(f"{1000 * values[a]:.1f}" for a in AXES)
