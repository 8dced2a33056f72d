"""The controller comparison's figure: error 1-norm per scenario × controller, failures marked.

Three heat maps side by side (x, y, z), one row per scenario and one column per controller, the
colour the mean error 1-norm of the flights that did not fail on a shared logarithmic scale,
the value written in the cell in mm. A cell with failed flights carries ``✗ k/N`` and a red
frame; a cell where every flight failed is grey. Matplotlib object API on the Agg canvas, as
:mod:`.figures`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from adaptive_smc.analysis.figures import save_png, styled
from adaptive_smc.core.metrics import AXES

_FAILED, _ALL_FAILED, _COLOURS = "tab:red", "0.75", "viridis"


def _grid(doc: dict, axis: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(scenarios, controllers) arrays: 1-norm [m] (NaN: none succeeded), failures, flights."""
    results = doc["results"]
    cells = [[results[s][c] for c in doc["controllers"]] for s in doc["scenarios"]]
    value = np.array([[np.nan if cell["error_1norm"][axis] is None else cell["error_1norm"][axis]
                       for cell in row] for row in cells])
    failures = np.array([[cell["failures"] for cell in row] for row in cells])
    flights = np.array([[cell["flights"] for cell in row] for row in cells])
    return value, failures, flights


def plot_comparison(doc: dict, path: str | Path) -> Path:
    """Write the comparison figure of a ``compare.json`` document to ``path`` (PNG)."""
    scenarios, controllers = list(doc["scenarios"]), list(doc["controllers"])
    grids = {axis: _grid(doc, axis) for axis in AXES}
    finite = np.concatenate([g[0][np.isfinite(g[0])] for g in grids.values()])
    positive = finite[finite > 0]
    norm = (LogNorm(vmin=positive.min(), vmax=positive.max()) if positive.size
            else LogNorm(vmin=1e-3, vmax=1e-1))
    width = 2.0 + 3 * (1.0 + 0.62 * len(controllers))
    height = 1.6 + 0.36 * len(scenarios)
    with styled():
        figure = Figure(figsize=(width, height), layout="constrained")
        FigureCanvasAgg(figure)
        axes = figure.subplots(1, 3, sharey=True, squeeze=False)[0]
        image = None
        for ax, axis in zip(axes, AXES):
            value, failures, flights = grids[axis]
            image = ax.imshow(np.ma.masked_invalid(value), cmap=_COLOURS, norm=norm,
                              aspect="auto")
            ax.set_facecolor(_ALL_FAILED)
            ax.grid(False)
            for i in range(len(scenarios)):
                for j in range(len(controllers)):
                    text = "" if np.isnan(value[i, j]) else f"{1000 * value[i, j]:.1f}"
                    if failures[i, j]:
                        text += f"\n✗ {failures[i, j]}/{flights[i, j]}"
                        ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False,
                                               ec=_FAILED, lw=1.6))
                    dark = np.isfinite(value[i, j]) and norm(value[i, j]) < 0.55
                    ax.text(j, i, text.strip(), ha="center", va="center", fontsize=6.5,
                            color="white" if dark else "black")
            ax.set_xticks(range(len(controllers)), controllers, rotation=40, ha="right")
            ax.set_yticks(range(len(scenarios)), scenarios)
            ax.set_title(f"{axis}: mean |e| [mm]")
        figure.colorbar(image, ax=list(axes), label="error 1-norm [m] (flights that did not "
                        "fail)", shrink=0.9)
        settings = doc["settings"]
        figure.suptitle(f"Controller comparison: {settings['flights']} flights per cell "
                        f"(seeds {settings['seed']}…{settings['seed'] + settings['flights'] - 1});"
                        " ✗ k/N = failed flights, grey = all failed",
                        fontsize=10, fontweight="bold")
        return save_png(figure, path)
