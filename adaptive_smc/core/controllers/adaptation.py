"""Weight update of the paper's Eq. (24), ``λ̂̇ = γ H(ẋ) Sᵀ``, with robust modifications.

Plain gradient adaptation drifts under measurement noise and bounded approximation error
(P. A. Ioannou, J. Sun, *Robust Adaptive Control*, 1996, §8.4). Three standard remedies are
offered, each a parameter:

* **dead zone** through the boundary layer: adapt on ``S_Δ = S − Φ sat(S/Φ)`` instead of S,
  so nothing is learned inside the boundary layer, where noise dominates (R. M. Sanner,
  J.-J. E. Slotine, "Gaussian networks for direct adaptive control", IEEE TNN 3(6), 1992);
* **leakage** toward zero, one of (``leakage``):

  - ``sigma`` — σ-modification ``−γ σ λ̂`` (Ioannou & Kokotović 1983). Bounded, but under a
    constant disturbance the equilibrium is ``γ H s = γ σ λ̂``: a steady surface, i.e. a
    steady tracking error, proportional to σ and to the weights the disturbance needs;
  - ``switching_sigma`` — the switching σ-modification (Ioannou & Tsakalis 1986; Ioannou &
    Sun §8.4.1): per column, no leak while ``‖λ̂_j‖ ≤ M_0``, ``σ (‖λ̂_j‖/M_0 − 1)`` up to
    ``2 M_0``, ``σ`` beyond, with ``M_0 = leak_start · λ_max,j``. Inside ``M_0`` the law is
    Eq. (24) itself, so a constant disturbance the network can represent within ``M_0`` is
    learned without bias (S → 0), while drifting weights are still pulled back;
  - ``e_modification`` — ``−γ σ |s_j| λ̂`` (K. S. Narendra, A. M. Annaswamy, "A new adaptive
    law for robust adaptation without persistent excitation", IEEE TAC 32(2), 1987): the leak
    fades with the surface, so the steady-state bias of ``sigma`` shrinks with the error;
  - ``layer_sigma`` — ``−γ σ min(|s_j|/Φ_j, 1) λ̂``: the σ-modification outside the boundary
    layer Φ, fading linearly to zero inside it — e-modification with its leak capped at σ,
    so a large surface (a vehicle pushed off its track) does not leak the estimate faster
    than ``sigma`` would;
* **projection** of every output column of λ̂ onto the ball ``‖λ̂_j‖ ≤ λ_max`` (Ioannou & Sun
  §8.5.4; discrete-time: rescale after the step), which keeps the weights bounded whatever the
  noise.

With the dead zone off, σ = 0 and λ_max = ∞, the law is exactly Eq. (24) and the Lyapunov
argument (25)–(27) applies.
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
        sigma_modification: σ ≥ 0 of the leak [1/s] (``e_modification``: per unit |s|,
            [1/(m/s)] or [1/(rad/s)]).
        weight_bound: λ_max (6,) > 0 of the projection (inf disables it).
        dead_zone: adapt on S_Δ instead of S.
        leakage: ``sigma``, ``switching_sigma``, ``e_modification`` or ``layer_sigma``
            (module docstring).
        leak_start: M_0 / λ_max of ``switching_sigma``, in (0, 1].
        bias_rate: γ_b (6,) of the bias neuron's weights (``rbf.bias``), per output.
        prediction_weight: κ (6,) [s] of composite adaptation (:mod:`.composite`); 0 learns
            from the tracking error alone (Eq. (24)).
        prediction_filter_radps: λ_f of the prediction filters [rad/s].
        prediction_filter_order: n of ``W(p) = (λ_f/(p + λ_f))ⁿ``, 1…4.
    """

    rate: tuple[float, ...] = (40.0, 40.0, 40.0, 10.0, 10.0, 2.0)
    sigma_modification: float = 0.25
    weight_bound: tuple[float, ...] = (20.0, 20.0, 20.0, 100.0, 100.0, 50.0)
    dead_zone: bool = False
    leakage: str = "e_modification"
    leak_start: float = 0.5
    bias_rate: tuple[float, ...] = (3.0, 3.0, 6.0, 0.0, 0.0, 0.0)
    prediction_weight: tuple[float, ...] = (1.5, 1.5, 1.5, 0.0, 0.0, 0.0)
    prediction_filter_radps: float = 40.0
    prediction_filter_order: int = 4


LEAKAGES = ("sigma", "switching_sigma", "e_modification", "layer_sigma")
"""Values of :attr:`AdaptationParams.leakage`, in the order of their kernel codes."""


@kernel
def saturate(x: float) -> float:
    """``sat(x)``: x clipped to [−1, 1] (the boundary-layer replacement of sign)."""
    return min(max(x, -1.0), 1.0)


@kernel
def leak_factor(leakage: int, sigma: float, column_norm: float, start_norm: float,
                s: float, layer: float) -> float:
    """σ_eff of one column: the leak is ``−γ σ_eff λ̂_j`` (module docstring; ``leakage`` is
    the index of :data:`LEAKAGES`, ``column_norm`` = ‖λ̂_j‖, ``start_norm`` = M_0, ``s`` the
    surface, ``layer`` its boundary layer Φ)."""
    if leakage == 1:
        if column_norm <= start_norm:
            return 0.0
        return sigma * min(column_norm / start_norm - 1.0, 1.0)
    if leakage == 2:
        return sigma * abs(s)
    if leakage == 3:
        return sigma * min(abs(s) / layer, 1.0)
    return sigma


@kernel
def _row_rate(i: int, n_rows: int, has_bias: bool, rate: float, bias_rate: float) -> float:
    """γ of row ``i`` of λ̂: the bias neuron's (the last row, with ``has_bias``) or the
    Gaussians'."""
    return bias_rate if has_bias and i == n_rows - 1 else rate


@kernel
def robust_update(weights: np.ndarray, features: np.ndarray, surface: np.ndarray,
                  rate: np.ndarray, sigma: float, bound: np.ndarray, dead_zone: bool,
                  boundary_layer: np.ndarray, dt_s: float, leakage: int,
                  leak_start: float, has_bias: bool, bias_rate: np.ndarray,
                  filtered_features: np.ndarray, prediction_error: np.ndarray,
                  prediction_weight: np.ndarray) -> None:
    """One explicit-Euler step of ``dt_s`` [s] of the robust Eq. (24) for one vehicle, in place.

    ``λ̂ ← λ̂ + dt γ_j (s_j H − κ_j ε_j H_f − σ_eff λ̂)`` (σ_eff: :func:`leak_factor` of the
    column before the step; the κ term is composite adaptation's, :mod:`.composite`), then
    every column projected onto ``‖λ̂_j‖ ≤ λ_max,j``; ``s = S``, or ``S_Δ = S − Φ sat(S/Φ)``
    with the dead zone. The κ term is integrated implicitly — ε taken at the new weights,
    which divides it by ``1 + dt κ_j Σ_i γ_i H_f,i²`` (Sherman–Morrison) — so that, like a
    normalised LMS step, it cannot overshoot whatever κ, dt and ‖H_f‖ (an explicit step
    diverges once ``dt κ γ ‖H_f‖² > 2``).

    Args:
        weights: λ̂ (F, 6), updated in place; features: H (F,); surface: S (6,).
        rate: γ (6,) (0 where the vehicle does not adapt); sigma: σ; bound: λ_max (6,);
        dead_zone: adapt on S_Δ; boundary_layer: Φ (6,) (for the dead zone); dt_s: step [s];
        leakage: index of :data:`LEAKAGES`; leak_start: M_0 / λ_max (``switching_sigma``);
        has_bias: the last row of λ̂ is the bias neuron's, updated at ``bias_rate`` (6,) γ_b
            instead of γ (its leak and prediction term likewise);
        filtered_features: H_f (F,); prediction_error: ε (6,) [m/s², rad/s²];
        prediction_weight: κ (6,) [s] (0: the column learns from S alone).
    """
    n_rows = weights.shape[0]
    for j in range(6):
        s = surface[j]
        if dead_zone:
            s = s - boundary_layer[j] * saturate(s / boundary_layer[j])
        sigma_eff = 0.0
        if sigma > 0.0:
            norm2 = 0.0
            if leakage == 1:
                for i in range(n_rows):
                    norm2 += weights[i, j] * weights[i, j]
            sigma_eff = leak_factor(leakage, sigma, math.sqrt(norm2), leak_start * bound[j],
                                    surface[j], boundary_layer[j])
        correction = 0.0
        if prediction_weight[j] > 0.0:
            # implicit Euler on the prediction term: ε at the new weights, by Sherman–Morrison
            step = dt_s * prediction_weight[j]
            weighted = 0.0
            for i in range(n_rows):
                weighted += _row_rate(i, n_rows, has_bias, rate[j], bias_rate[j]) \
                    * filtered_features[i] * filtered_features[i]
            correction = step * prediction_error[j] / (1.0 + step * weighted)
        norm2 = 0.0
        for i in range(n_rows):
            gamma = _row_rate(i, n_rows, has_bias, rate[j], bias_rate[j])
            old = weights[i, j]
            new = old + features[i] * (dt_s * gamma * s)
            if correction != 0.0:
                new -= filtered_features[i] * (gamma * correction)
            if sigma_eff > 0.0:
                new -= dt_s * (sigma_eff * gamma) * old
            weights[i, j] = new
            norm2 += new * new
        if norm2 > bound[j] * bound[j]:
            shrink = bound[j] / math.sqrt(max(norm2, 1e-300))
            for i in range(n_rows):
                weights[i, j] *= shrink
