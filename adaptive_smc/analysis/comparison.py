"""The controller comparison's numbers: per-flight rows → one cell per (scenario, controller),
and its table.

A *flight row* (what :func:`flight_row` makes of a record) holds the flight's metrics
(:mod:`adaptive_smc.core.metrics`) and its failure kind (:func:`~adaptive_smc.core.metrics.
failure_kind`: ``crash-ground``, ``crash-wall``, ``diverged``, ``saturated`` or None). A *cell*
(:func:`summarize_cell`) summarises the N flights of one controller on one scenario:

    {"flights": N, "failures": k, "failure_kinds": {"crash-wall": k1, ...},
     "succeeded": N - k,
     "error_1norm": {"x": m, "y": m, "z": m},   # paper Fig. 9 metric [m]
     "error_rms_m": m,                          # RMS of the 3-D position error [m]
     "thrust_deviation_rms_n": N, "torque_rms_nm": N·m,
     "saturation_fraction": 0…1,
     "saturated_error_1norm": {"x": m, "y": m, "z": m}}

Every number of a cell is the mean over the flights that did **not** fail; failed flights are
counted, by kind, and never averaged in (a crashed flight's frozen error would say nothing
about tracking). With no successful flight the numbers are None. The one exception is kept
apart: ``saturated_error_1norm`` is the mean 1-norm of the flights that failed as
``saturated`` — they flew to the end, so their tracking is worth seeing (None if there are
none). Everything is JSON-ready (finite floats or None).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence

import numpy as np

from adaptive_smc.analysis.tables import markdown_table, text_table
from adaptive_smc.core.metrics import (
    AXES,
    DIVERGED_ERROR_M,
    FAILURE_KINDS,
    SATURATED_FAILURE_FRACTION,
    failure_kind,
    flight_metrics,
)
from adaptive_smc.core.vehicle import VehicleParams
from adaptive_smc.flight_record import FlightRecord

_MISSING = "—"
_EFFORT = ("thrust_deviation_rms_n", "torque_rms_nm", "saturation_fraction")


def _json_number(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def flight_row(record: FlightRecord, vehicle: VehicleParams) -> dict:
    """The comparison's metrics of one flight (JSON-ready).

    Args:
        record: the flight.
        vehicle: the *true* vehicle (its hover thrust and rotor limits), so that a mass error
            is not counted as control effort.
    """
    m = flight_metrics(record, vehicle)
    rms = [m.error_rms[a] for a in AXES]
    return {
        "name": record.name, "seed": int(record.seed),
        "error_1norm": {a: _json_number(m.error_1norm[a]) for a in AXES},
        "error_rms_m": _json_number(math.sqrt(sum(r * r for r in rms))),
        "error_max": {a: _json_number(m.error_max[a]) for a in AXES},
        "thrust_deviation_rms_n": _json_number(m.thrust_deviation_rms_n),
        "torque_rms_nm": _json_number(m.torque_rms_nm),
        "saturation_fraction": _json_number(m.saturation_fraction),
        "odometry_lost_fraction": _json_number(record.meta.get("odometry_lost_fraction", 0.0)),
        "failure": failure_kind(record, vehicle),
    }


def _mean(values: Sequence[float | None]) -> float | None:
    finite = [v for v in values if v is not None]
    return float(np.mean(finite)) if finite else None


def summarize_cell(rows: Sequence[dict]) -> dict:
    """One (scenario, controller) cell from its flight rows (module docstring)."""
    ok = [r for r in rows if r["failure"] is None]
    saturated = [r for r in rows if r["failure"] == "saturated"]
    kinds = Counter(r["failure"] for r in rows if r["failure"] is not None)
    return {
        "flights": len(rows),
        "failures": len(rows) - len(ok),
        "failure_kinds": {k: kinds[k] for k in FAILURE_KINDS if kinds[k]},
        "succeeded": len(ok),
        "error_1norm": {a: _mean([r["error_1norm"][a] for r in ok]) for a in AXES},
        "error_rms_m": _mean([r["error_rms_m"] for r in ok]),
        **{key: _mean([r[key] for r in ok]) for key in _EFFORT},
        "saturated_error_1norm": {a: _mean([r["error_1norm"][a] for r in saturated])
                                  for a in AXES},
    }


def failures_text(cell: dict) -> str:
    """``"0/12"``, or ``"3/12 crash-wall 2, saturated 1"``."""
    text = f"{cell['failures']}/{cell['flights']}"
    if cell["failure_kinds"]:
        text += " " + ", ".join(f"{k} {n}" for k, n in cell["failure_kinds"].items())
    return text


CANDIDATE, BASELINE = "asmc-cascaded", "pid"
"""The acceptance check of the comparison: the cascaded ASMC against the PX4-style PID."""
ACCEPTANCE_GROUPS = ("paper", "wall")
"""Near-wall scenarios of these groups (nominal vehicle and sensing) make the acceptance check;
the other near-wall scenarios (mass error, dropouts, latency) are reported beside it."""


def lateral_1norm(cell: dict) -> float | None:
    """Mean |e_x| + mean |e_y| [m] of a cell (None if no flight succeeded)."""
    x, y = cell["error_1norm"]["x"], cell["error_1norm"]["y"]
    return None if x is None or y is None else x + y


def beats(ours: float | None, theirs: float | None, ours_failed: int,
          theirs_failed: int) -> bool:
    """Lower error with no more failures; a controller with numbers beats one without."""
    if ours is None:
        return False
    if theirs is None:
        return True
    return ours < theirs and ours_failed <= theirs_failed


def _number(value: float | None, digits: int) -> str:
    return _MISSING if value is None else f"{value:.{digits}f}"


HEADER = ("scenario", "controller", "1-norm x [m]", "1-norm y [m]", "1-norm z [m]",
          "RMS |e| [m]", "thrust dev. RMS [N]", "torque RMS [N·m]", "saturated [%]", "failed")


def table_rows(results: dict[str, dict[str, dict]]) -> list[list[str]]:
    """One row of strings per (scenario, controller), in the order of ``results``."""
    rows = []
    for scenario, by_controller in results.items():
        for controller, cell in by_controller.items():
            saturated = cell["saturation_fraction"]
            rows.append([scenario, controller,
                         *(_number(cell["error_1norm"][a], 4) for a in AXES),
                         _number(cell["error_rms_m"], 4),
                         _number(cell["thrust_deviation_rms_n"], 3),
                         _number(cell["torque_rms_nm"], 4),
                         _number(None if saturated is None else 100.0 * saturated, 1),
                         failures_text(cell)])
    return rows


NOTE = ("Error and effort columns: mean over the flights that did not fail (— where none "
        "succeeded); *failed* counts the others by kind: crash-ground (a rotor hit the ground "
        "or a hard landing), crash-wall (a rotor disc touched the wall), diverged (non-finite "
        f"state or an error > {DIVERGED_ERROR_M:g} m), saturated (a rotor at its limit for "
        f"> {100 * SATURATED_FAILURE_FRACTION:.0f} % of the flight).")


def format_comparison(results: dict[str, dict[str, dict]], markdown: bool = False) -> str:
    """The comparison table (text, or Markdown for the docs) and its note."""
    rows = table_rows(results)
    lines = markdown_table(HEADER, rows) if markdown else text_table(HEADER, rows)
    return "\n".join(lines) + "\n\n" + NOTE + "\n"
