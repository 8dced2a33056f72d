"""Figures in the style of the paper's Figs. 5–9, written as PNG files.

* :func:`plot_tracking` — Figs. 5–7: x, y, z vs time, reference dashed, measured solid.
* :func:`plot_disturbance` — Fig. 8, plus what the paper could not show: the estimate Δ̂
  against the plant's true disturbance Δ (raw and 1-s moving average), with RMS error and
  correlation per component.
* :func:`plot_error_norms` — Fig. 9: per-flight absolute error 1-norm, one series per case.
* :func:`plot_all` — all of them for an experiment, under ``<out_dir>/figures/``.

Matplotlib is used through its object API with the Agg canvas (no pyplot, no display, no
global backend switch), so the functions are safe in headless runs and worker processes.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

import matplotlib as mpl
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from adaptive_smc.analysis.summary import group_by_case
from adaptive_smc.core.metrics import (
    AXES,
    DISTURBANCE_COMPONENTS,
    disturbance_tracking,
    flight_failed,
    tracking_error_1norm,
)
from adaptive_smc.flight_record import FlightRecord

DPI = 120
"""Resolution of the written PNGs [dots per inch]."""

MOVING_AVERAGE_S = 1.0
"""Window of the moving average drawn over the (turbulent) true disturbance [s]."""

_STYLE = {
    "font.size": 9, "axes.titlesize": 9, "axes.labelsize": 9, "legend.fontsize": 7.5,
    "xtick.labelsize": 8, "ytick.labelsize": 8, "axes.grid": True, "grid.alpha": 0.35,
    "grid.linewidth": 0.6, "axes.spines.top": False, "axes.spines.right": False,
    "legend.framealpha": 0.85, "figure.dpi": DPI, "savefig.dpi": DPI,
}
_MEASURED, _REFERENCE, _BACKGROUND = "tab:blue", "black", "0.65"
_ESTIMATE, _TRUTH = "tab:blue", "tab:orange"
_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
_DISTURBANCE_UNITS = {"x": "m/s²", "y": "m/s²", "z": "m/s²",
                      "roll": "rad/s²", "pitch": "rad/s²", "yaw": "rad/s²"}
_DISTURBANCE_SYMBOLS = {"x": "x", "y": "y", "z": "z", "roll": r"\phi", "pitch": r"\theta",
                        "yaw": r"\psi"}


# --------------------------------------------------------------------------- shared helpers


@contextmanager
def styled() -> Iterator[None]:
    """The house style for every figure of this module."""
    with mpl.rc_context(_STYLE):
        yield


MARGINS_IN = {"left": 0.85, "right": 0.2, "top": 0.5, "bottom": 0.5, "hspace": 0.3,
              "wspace": 0.95, "legend_row": 0.22}
"""Fixed figure margins [in]: y label and tick labels on the left of every column, the title
on top, the x label on the bottom; the legend adds a row each. (Matplotlib's constrained layout
found the same places at 40 % of the figures' drawing time.)"""


def _new_figure(rows: int, cols: int, size_in: tuple[float, float]) -> tuple[Figure, np.ndarray]:
    """A figure with a (rows, cols) array of axes sharing the x axis, laid out by
    :data:`MARGINS_IN` (:func:`_bottom_legend` makes room below for the legend)."""
    figure = Figure(figsize=size_in)
    FigureCanvasAgg(figure)
    axes = figure.subplots(rows, cols, sharex=True, squeeze=False)
    width, height = size_in
    m = MARGINS_IN
    axes_width = (width - m["left"] - m["right"] - (cols - 1) * m["wspace"]) / cols
    axes_height = (height - m["top"] - m["bottom"] - (rows - 1) * m["hspace"]) / rows
    figure.subplots_adjust(left=m["left"] / width, right=1.0 - m["right"] / width,
                           top=1.0 - m["top"] / height, bottom=m["bottom"] / height,
                           wspace=m["wspace"] / axes_width, hspace=m["hspace"] / axes_height)
    return figure, axes


def _label_axis(ax: Axes, ylabel: str, xlabel: str | None = None) -> None:
    """Y label always; x label (and tick labels) only on the bottom row."""
    ax.set_ylabel(ylabel)
    if xlabel is not None:
        ax.set_xlabel(xlabel)
    ax.margins(x=0.0)


def save_png(figure: Figure, path: str | Path) -> Path:
    """Write ``figure`` as PNG at :data:`DPI` (parents created) and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=DPI, format="png")
    return path


def _title(figure: Figure, what: str, subject: str, formulation: str) -> None:
    """Figure title: what is shown, of which case or flight, and the formulation."""
    detail = f"{subject} — {formulation} formulation" if formulation else subject
    figure.suptitle(f"{what}: {detail}", fontsize=10, fontweight="bold")


def _bottom_legend(figure: Figure, handles: list[Line2D], ncols: int) -> None:
    """The figure's legend, frameless, centred below the axes (the bottom margin grows by a
    row of :data:`MARGINS_IN` per legend row)."""
    rows = math.ceil(len(handles) / ncols)
    height = figure.get_figheight()
    m = MARGINS_IN
    figure.subplots_adjust(bottom=(m["bottom"] + rows * m["legend_row"]) / height)
    figure.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.0), ncols=ncols,
                  frameon=False, borderaxespad=0.3)


def _column(record: FlightRecord, series: str, column: int) -> np.ndarray:
    """One column of a series, all NaN if the record lacks the series."""
    values = record.series.get(series)
    return np.full(len(record), np.nan) if values is None else values[:, column]


def _fmt(value: float, digits: int = 3) -> str:
    return "n/a" if not math.isfinite(value) else f"{value:.{digits}f}"


def moving_average(t_s: np.ndarray, values: np.ndarray, window_s: float) -> np.ndarray:
    """Centred moving average over ``window_s`` [s] of samples at times ``t_s`` [s].

    The window is counted in samples from the median sample period; NaN samples are left out
    of each window's mean (a window of only NaN gives NaN).
    """
    n = values.shape[0]
    if n < 2:
        return values.astype(float).copy()
    period = float(np.median(np.diff(t_s))) or 1.0
    half = max(round(0.5 * window_s / period), 0)
    finite = np.isfinite(values)
    sums = np.concatenate([[0.0], np.cumsum(np.where(finite, values, 0.0))])
    counts = np.concatenate([[0], np.cumsum(finite)])
    lo = np.clip(np.arange(n) - half, 0, n)
    hi = np.clip(np.arange(n) + half + 1, 0, n)
    count = counts[hi] - counts[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, (sums[hi] - sums[lo]) / np.maximum(count, 1), np.nan)


def _safe_filename(name: str) -> str:
    """A case name as a file-name stem (anything but letters, digits, ``._-`` → ``_``)."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("_") or "case"


# --------------------------------------------------------------------------- Figs. 5–7


def _tracking_axis(ax: Axes, records: Sequence[FlightRecord], column: int) -> None:
    """One axis of the tracking figure: other flights faint, reference dashed, first solid."""
    first = records[0]
    for other in records[1:]:
        ax.plot(other.t_s, _column(other, "position_m", column), color=_BACKGROUND,
                lw=0.6, alpha=0.6, zorder=1)
    ax.plot(first.t_s, _column(first, "reference_position_m", column), color=_REFERENCE,
            ls="--", lw=1.1, zorder=3)
    ax.plot(first.t_s, _column(first, "position_m", column), color=_MEASURED, lw=0.9,
            zorder=2)
    norm = tracking_error_1norm(first)[AXES[column]]
    ax.text(0.995, 0.96, f"mean |e| = {_fmt(norm, 4)} m", transform=ax.transAxes,
            ha="right", va="top", fontsize=7.5,
            bbox={"boxstyle": "round,pad=0.25", "fc": "white", "ec": "0.8", "alpha": 0.85})


def plot_tracking(records: Sequence[FlightRecord], path: str | Path) -> Path:
    """Position tracking of one case, paper Figs. 5–7 style.

    Three stacked axes x, y, z [m] vs time [s]: the reference dashed, the first flight's
    measured position solid (its error 1-norm in the corner), the other flights of the case
    faint behind. Returns ``path``.
    """
    if not records:
        raise ValueError("plot_tracking: no records")
    first = records[0]
    with styled():
        figure, axes = _new_figure(3, 1, (7.0, 6.0))
        for column, ax in enumerate(axes[:, 0]):
            _tracking_axis(ax, records, column)
            _label_axis(ax, f"{AXES[column]} [m]", "time [s]" if column == 2 else None)
        status = ", failed" if flight_failed(first) else ""
        handles = [Line2D([], [], color=_REFERENCE, ls="--", lw=1.1, label="reference"),
                   Line2D([], [], color=_MEASURED, lw=0.9,
                          label=f"measured ({first.name}{status})")]
        if len(records) > 1:
            handles.append(Line2D([], [], color=_BACKGROUND, lw=0.8,
                                  label=f"other flights ({len(records) - 1})"))
        _bottom_legend(figure, handles, ncols=len(handles))
        _title(figure, "Position tracking", first.case, first.formulation)
        return save_png(figure, path)


# --------------------------------------------------------------------------- Fig. 8


def _robust_limits(*series: np.ndarray, pad: float = 0.08) -> tuple[float, float] | None:
    """Y limits covering the 0.5–99.5 % range of the given series, padded; None if no data."""
    values = np.concatenate([s[np.isfinite(s)] for s in series])
    if values.size == 0:
        return None
    low, high = np.percentile(values, [0.5, 99.5])
    span = max(high - low, 1e-6)
    return float(low - pad * span), float(high + pad * span)


def _disturbance_handles() -> list[Line2D]:
    """Legend entries shared by the six disturbance axes."""
    return [Line2D([], [], color=_TRUTH, lw=0.8, alpha=0.4, label="true disturbance Δ (raw)"),
            Line2D([], [], color=_TRUTH, lw=1.2,
                   label=f"true Δ, {MOVING_AVERAGE_S:g}-s moving average"),
            Line2D([], [], color=_ESTIMATE, lw=1.0, label=r"estimate $\hat{\Delta}$")]


def _disturbance_axis(ax: Axes, record: FlightRecord, column: int, stats: dict[str, float]
                      ) -> None:
    """One component: raw truth faint, its moving average, and the estimate, whose legend
    entry gives the RMS estimation error and the correlation with the truth."""
    t = record.t_s
    truth = _column(record, "true_disturbance", column)
    estimate = _column(record, "disturbance_estimate", column)
    smooth = moving_average(t, truth, MOVING_AVERAGE_S)
    unit = _DISTURBANCE_UNITS[DISTURBANCE_COMPONENTS[column]]
    ax.plot(t, truth, color=_TRUTH, lw=0.4, alpha=0.35)
    ax.plot(t, smooth, color=_TRUTH, lw=1.2)
    (line,) = ax.plot(t, estimate, color=_ESTIMATE, lw=0.9)
    limits = _robust_limits(truth, smooth, estimate)
    if limits is not None:
        ax.set_ylim(*limits)
    label = (rf"$\hat{{\Delta}}$: RMS error {_fmt(stats['rms_error'], 2)} {unit}, "
             f"r = {_fmt(stats['correlation'], 2)}")
    ax.legend(handles=[line], labels=[label], loc="upper left", handlelength=1.2,
              borderpad=0.3)


def plot_disturbance(record: FlightRecord, path: str | Path) -> Path:
    """Disturbance estimate vs truth of one flight, paper Fig. 8 style (brief §2).

    A 3×2 grid: translational components δ_x, δ_y, δ_z [m/s²] on the left, rotational δ_φ,
    δ_θ, δ_ψ [rad/s²] on the right, each vs time [s]. Drawn: the true disturbance (raw,
    faint, and its 1-s centred moving average) and the controller's estimate, whose legend
    entry carries the RMS estimation error and the Pearson correlation r with the truth
    (:func:`~adaptive_smc.core.metrics.disturbance_tracking`; ``n/a`` for a constant
    estimate). Y limits cover the central 99 % of the data so that turbulence spikes do not
    flatten the plot. Returns ``path``.
    """
    stats = disturbance_tracking(record)
    with styled():
        figure, axes = _new_figure(3, 2, (10.0, 7.0))
        for column, component in enumerate(DISTURBANCE_COMPONENTS):
            row, side = column % 3, column // 3
            ax = axes[row, side]
            _disturbance_axis(ax, record, column, stats[component])
            _label_axis(ax, f"$\\delta_{{{_DISTURBANCE_SYMBOLS[component]}}}$ "
                            f"[{_DISTURBANCE_UNITS[component]}]",
                        "time [s]" if row == 2 else None)
        _bottom_legend(figure, _disturbance_handles(), ncols=3)
        _title(figure, "Disturbance estimate vs truth", record.name, record.formulation)
        return save_png(figure, path)


# --------------------------------------------------------------------------- Fig. 9


def _values(entry: dict, axis: str) -> np.ndarray:
    """A case's per-flight 1-norms on ``axis`` (None → NaN)."""
    return np.array([np.nan if v is None else v for v in entry["error_1norm"][axis]], float)


def _norm_limit(summary: dict, axis: str) -> float | None:
    """Top of the y axis: 1.15 × the largest 1-norm of a flight that did not fail, or None
    when failed flights are not far above it (then matplotlib's own limit is kept)."""
    ok, everything = [], []
    for entry in summary["cases"].values():
        values = _values(entry, axis)
        failed = np.array(entry.get("failed", [False] * values.size), dtype=bool)
        ok += list(values[~failed & np.isfinite(values)])
        everything += list(values[np.isfinite(values)])
    if not ok or max(everything) <= 2.0 * max(ok):
        return None
    return 1.15 * max(ok)


def _mark_failed(ax: Axes, index: np.ndarray, values: np.ndarray, top: float | None) -> None:
    """Black × on failed flights; off-scale ones sit on the top edge, labelled with their value."""
    shown = values if top is None else np.minimum(values, top)
    (marks,) = ax.plot(index, shown, ls="none", marker="x", color="black", ms=7, mew=1.5,
                       zorder=5, clip_on=False)
    marks.set_in_layout(False)  # on the edge by design; must not shrink the axes
    if top is None:
        return
    for i, value in zip(index, values):
        if value > top:
            ax.annotate(f"{value:.3g} m", (i, top), xytext=(5, -3), textcoords="offset points",
                        fontsize=7, va="top")


def _norm_axis(ax: Axes, summary: dict, axis: str) -> None:
    """One axis of Fig. 9: every case's per-flight 1-norms, its mean dashed, failures marked."""
    top = _norm_limit(summary, axis)
    flights = 1
    for k, entry in enumerate(summary["cases"].values()):
        values = _values(entry, axis)
        index = np.arange(1, values.size + 1)
        flights = max(flights, values.size)
        color, marker = f"C{k}", _MARKERS[k % len(_MARKERS)]
        ax.plot(index, values, color=color, marker=marker, ms=4.5, lw=1.0)
        mean = entry["mean"].get(axis)
        if mean is not None:
            ax.axhline(mean, color=color, ls="--", lw=0.8, alpha=0.7)
        failed = np.array(entry.get("failed", [False] * values.size), dtype=bool)
        _mark_failed(ax, index[failed], values[failed], top)
    ax.set_ylim(bottom=0.0, top=top)
    ax.set_xlim(0.5, flights + 0.5)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))


def plot_error_norms(summary: dict, path: str | Path) -> Path:
    """Per-flight absolute error 1-norm per axis, paper Fig. 9 style.

    Three stacked axes (x, y, z) of the 1-norm [m] vs flight index (1…N), one marker/line
    series per case with its mean dashed in the same colour; failed flights carry a black ×
    (drawn at the top edge when far off scale). Returns ``path``.
    """
    cases = summary["cases"]
    with styled():
        figure, axes = _new_figure(3, 1, (7.0, 6.5))
        for row, axis in enumerate(AXES):
            _norm_axis(axes[row, 0], summary, axis)
            _label_axis(axes[row, 0], f"{axis} 1-norm [m]", "flight" if row == 2 else None)
        handles = [Line2D([], [], color=f"C{k}", marker=_MARKERS[k % len(_MARKERS)], ms=4.5,
                          lw=1.0, label=f"{case} ({entry.get('formulation', '')})")
                   for k, (case, entry) in enumerate(cases.items())]
        handles += [Line2D([], [], color="0.3", ls="--", lw=0.8, label="case mean"),
                    Line2D([], [], color="black", ls="none", marker="x", ms=7, mew=1.5,
                           label="failed flight")]
        _bottom_legend(figure, handles, ncols=min(len(handles), 3))
        figure.suptitle("Absolute error 1-norm per flight (mean |p − p_r|, cf. paper Fig. 9)",
                        fontsize=10, fontweight="bold")
        return save_png(figure, path)


# --------------------------------------------------------------------------- all


def _has(record: FlightRecord, *series: str) -> bool:
    return all(name in record.series for name in series)


def plot_all(records: Sequence[FlightRecord], summary: dict, out_dir: str | Path) -> list[Path]:
    """Write every figure of an experiment under ``out_dir/figures/``.

    Per case (summary order): ``tracking_<case>.png`` (all its flights) and
    ``disturbance_<case>.png`` (its first flight by name; skipped if the records lack the
    disturbance series); then ``error_norms.png``. Characters of a case name other than
    letters, digits and ``._-`` become ``_`` in the file name. Returns the paths written.
    """
    figures = Path(out_dir) / "figures"
    groups = group_by_case(records)
    written: list[Path] = []
    for case in summary["cases"]:
        group = groups.get(case)
        if not group:
            continue
        stem = _safe_filename(case)
        written.append(plot_tracking(group, figures / f"tracking_{stem}.png"))
        if _has(group[0], "disturbance_estimate", "true_disturbance"):
            written.append(plot_disturbance(group[0], figures / f"disturbance_{stem}.png"))
    written.append(plot_error_norms(summary, figures / "error_norms.png"))
    return written
