"""Weight update of the paper's Eq. (24), ``λ̂̇ = γ H(ẋ) Sᵀ``, with robust modifications.

Plain gradient adaptation drifts under measurement noise and bounded approximation error
(P. A. Ioannou, J. Sun, *Robust Adaptive Control*, 1996, §8.4). Three standard remedies are
offered, each a parameter:

* **dead zone** through the boundary layer: adapt on ``S_Δ = S − Φ sat(S/Φ)`` instead of S,
  so nothing is learned inside the boundary layer, where noise dominates (R. M. Sanner,
  J.-J. E. Slotine, "Gaussian networks for direct adaptive control", IEEE TNN 3(6), 1992);
* **σ-modification** ``−γ σ λ̂`` leaking the weights toward zero (Ioannou & Kokotović 1983);
* **projection** of every output column of λ̂ onto the ball ``‖λ̂_j‖ ≤ λ_max`` (Ioannou & Sun
  §8.5.4; discrete-time: rescale after the step), which keeps the weights bounded whatever the
  noise.

With all three off, the law is exactly Eq. (24) and the Lyapunov argument (25)–(27) applies.
Sign: with ``e = x − x_r`` and ``Δ̂`` *subtracted* in the control (Eq. (23)), Eq. (26) gives
``L̇ = −Sᵀ(C1 S + C2 sat) + Sᵀ λ̃ᵀ H − tr(λ̃ᵀ λ̂̇)/γ`` with ``λ̃ = λ − λ̂``, so ``λ̂̇ = +γ H Sᵀ``
cancels the cross term.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..jit import kernel


@dataclass(frozen=True)
class AdaptationParams:
    """Adaptation-law parameters (per output, ordered x, y, z, φ, θ, ψ).

    Attributes:
        rate: γ (6,) of Eq. (24) [(m/s²)/(m/s) per unit feature² for translation, likewise
            rad/s² per rad/s for rotation]; 0 freezes a column.
        sigma_modification: σ ≥ 0 [1/s].
        weight_bound: λ_max (6,) > 0 of the projection (inf disables it).
        dead_zone: adapt on S_Δ instead of S.
    """

    rate: tuple[float, ...] = (6.0, 6.0, 6.0, 10.0, 10.0, 2.0)
    sigma_modification: float = 0.05
    weight_bound: tuple[float, ...] = (20.0, 20.0, 20.0, 100.0, 100.0, 50.0)
    dead_zone: bool = False


@kernel
def saturate(x: float) -> float:
    """``sat(x)``: x clipped to [−1, 1] (the boundary-layer replacement of sign)."""
    return min(max(x, -1.0), 1.0)


@kernel
def robust_update(weights: np.ndarray, features: np.ndarray, surface: np.ndarray,
                  rate: np.ndarray, sigma: float, bound: np.ndarray, dead_zone: bool,
                  boundary_layer: np.ndarray, dt_s: float) -> None:
    """One explicit-Euler step of ``dt_s`` [s] of the robust Eq. (24) for one vehicle, in place.

    ``λ̂ ← λ̂ + dt (γ_j s_j H − σ γ_j λ̂)``, then every column projected onto
    ``‖λ̂_j‖ ≤ λ_max,j``; ``s = S``, or ``S_Δ = S − Φ sat(S/Φ)`` with the dead zone.

    Args:
        weights: λ̂ (N, 6), updated in place; features: H (N,); surface: S (6,).
        rate: γ (6,) (0 where the vehicle does not adapt); sigma: σ [1/s]; bound: λ_max (6,);
        dead_zone: adapt on S_Δ; boundary_layer: Φ (6,) (for the dead zone); dt_s: step [s].
    """
    n_neurons = weights.shape[0]
    for j in range(6):
        s = surface[j]
        if dead_zone:
            s = s - boundary_layer[j] * saturate(s / boundary_layer[j])
        step = dt_s * rate[j] * s
        leak = dt_s * (sigma * rate[j])
        norm2 = 0.0
        for i in range(n_neurons):
            old = weights[i, j]
            new = old + features[i] * step
            if sigma > 0.0:
                new -= leak * old
            weights[i, j] = new
            norm2 += new * new
        if norm2 > bound[j] * bound[j]:
            shrink = bound[j] / math.sqrt(max(norm2, 1e-300))
            for i in range(n_neurons):
                weights[i, j] *= shrink
