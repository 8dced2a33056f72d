"""Save and load learned weights λ̂ so a flight can warm-start from the previous one.

Format: NumPy ``.npz`` with ``weights`` (F, 6) (F = N, or N + 1 with the bias neuron) and the
network description it belongs to (formulation, input, N, bias, width, input box); loading into
a different network is refused.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from .asmc import ControllerParams


def _describe(params: ControllerParams) -> dict[str, np.ndarray]:
    rbf = params.rbf
    return {"formulation": np.array(params.formulation), "input": np.array(rbf.input),
            "n_neurons": np.array(rbf.n_neurons), "bias": np.array(rbf.bias),
            "width": np.array(rbf.width),
            "box": np.array([rbf.velocity_range_mps, rbf.rate_range_radps,
                             *rbf.position_low_m, *rbf.position_high_m])}


def save_weights(path: str | Path, weights: np.ndarray, params: ControllerParams) -> Path:
    """Write ``weights`` (F, 6) atomically to ``path`` (``.npz``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz")
    os.close(fd)
    np.savez(tmp, weights=np.asarray(weights, dtype=float), **_describe(params))
    os.replace(tmp, path)
    return path


def load_weights(path: str | Path, params: ControllerParams) -> np.ndarray:
    """Weights (F, 6) from ``path``.

    Raises:
        ValueError: unreadable file, or saved for another network (the message says which
            field differs).
    """
    try:
        with np.load(path) as data:
            saved = {k: data[k] for k in data.files}
    except (OSError, ValueError) as exc:
        raise ValueError(f"weights file {path}: cannot read ({exc})") from None
    saved.setdefault("bias", np.array(False))  # files written before the bias neuron existed
    for key, value in _describe(params).items():
        if key not in saved or not np.array_equal(saved[key], value):
            raise ValueError(f"weights file {path}: saved for another network ({key} "
                             f"{saved.get(key)!s} != {value!s})")
    return saved["weights"]
