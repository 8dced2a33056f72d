"""The compiled network and update law against direct NumPy transcriptions of their equations:
the Gaussian features of Eq. (22) (adaptive_smc.core.controllers.rbf) and one step of Eq. (24)
with the robust modifications (adaptive_smc.core.controllers.adaptation.robust_update)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from adaptive_smc.core.controllers.adaptation import LEAKAGES, robust_update
from adaptive_smc.core.controllers.asmc import RBFParams

N_NEURONS = 40


def test_features_are_eq22_on_the_normalised_input() -> None:
    network = RBFParams(input="velocity_position", width=0.7, bias=False).network()
    xi = np.random.default_rng(3).normal(0.0, 1.0, (5, 9))
    normalised = 2.0 * (xi - network.low) / (network.high - network.low) - 1.0
    distance2 = ((normalised[:, None, :] - network.centres[None]) ** 2).sum(axis=2)
    np.testing.assert_allclose(network.features(xi), np.exp(-distance2 / 0.7 ** 2),
                               rtol=1e-12, atol=1e-300)


def reference_step(weights: np.ndarray, h: np.ndarray, s: np.ndarray, rate: np.ndarray,
                   sigma: float, bound: np.ndarray, dead_zone: bool, phi: np.ndarray,
                   dt: float, leakage: str = "sigma",
                   bias_rate: np.ndarray | None = None,
                   prediction: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
                   ) -> np.ndarray:
    """λ̂ + dt γ (H sᵀ − H_f (κ ε)ᵀ − σ_eff λ̂), each column projected onto ‖λ̂_j‖ ≤ λ_max,j;
    σ_eff = σ (``sigma``), σ|S_j| (``e_modification``, S before the dead zone); with
    ``bias_rate`` the last row (the bias neuron) uses γ_b instead of γ; ``prediction`` is
    (H_f, ε, κ) of composite adaptation (none: κ = 0)."""
    surface = s
    if dead_zone:
        s = s - phi * np.clip(s / phi, -1.0, 1.0)
    sigma_eff = sigma * np.abs(surface) if leakage == "e_modification" else np.full(6, sigma)
    gamma = np.tile(rate, (len(h), 1))
    if bias_rate is not None:
        gamma[-1] = bias_rate
    h_f, error, kappa = prediction or (np.zeros(len(h)), np.zeros(6), np.zeros(6))
    # the prediction term implicitly: ε at the new weights, (1 + dt κ_j Σ γ H_f²) ε_new = ε
    error = error / (1.0 + dt * kappa * (gamma * h_f[:, None] ** 2).sum(axis=0))
    new = weights + dt * gamma * (h[:, None] * s[None, :] - h_f[:, None] * (kappa * error)[None, :]
                                  - sigma_eff * weights)
    norm = np.linalg.norm(new, axis=0)
    return new * np.where(norm > bound, bound / np.maximum(norm, 1e-300), 1.0)


@pytest.mark.parametrize("sigma", [0.0, 0.5])
@pytest.mark.parametrize("dead_zone", [False, True])
@pytest.mark.parametrize("bound", [np.inf, 0.3])
def test_robust_update_is_eq24_with_the_modifications(sigma: float, dead_zone: bool,
                                                      bound: float) -> None:
    rng = np.random.default_rng(7)
    weights = rng.normal(0.0, 0.1, (N_NEURONS, 6))
    h = rng.uniform(0.0, 1.0, N_NEURONS)
    s = rng.normal(0.0, 1.0, 6)
    rate = np.array([6.0, 6.0, 6.0, 10.0, 0.0, 2.0])
    phi = np.full(6, 0.4)
    bounds = np.full(6, bound)
    expected = reference_step(weights, h, s, rate, sigma, bounds, dead_zone, phi, 0.01)
    robust_update(weights, h, s, rate, sigma, bounds, dead_zone, phi, 0.01, 0, 0.5, False,
                  np.zeros(6), np.zeros(N_NEURONS), np.zeros(6), np.zeros(6))
    np.testing.assert_allclose(weights, expected, rtol=1e-12, atol=1e-15)
    if np.isfinite(bound):
        assert np.all(np.linalg.norm(weights, axis=0) <= bound * (1.0 + 1e-12))


@pytest.mark.parametrize("dead_zone", [False, True])
@pytest.mark.parametrize("bound", [np.inf, 0.3])
def test_e_modification_with_a_bias_neuron_is_its_equation(dead_zone: bool, bound: float):
    """The shipped law: e-modification σ|S_j| and a last (bias) row at its own rate γ_b."""
    rng = np.random.default_rng(11)
    weights = rng.normal(0.0, 0.1, (N_NEURONS + 1, 6))
    h = np.append(rng.uniform(0.0, 1.0, N_NEURONS), 1.0)
    s = rng.normal(0.0, 1.0, 6)
    rate = np.array([6.0, 6.0, 6.0, 10.0, 0.0, 2.0])
    bias_rate = np.array([0.0, 1.0, 6.0, 0.0, 0.0, 0.5])
    phi, bounds = np.full(6, 0.4), np.full(6, bound)
    expected = reference_step(weights, h, s, rate, 0.25, bounds, dead_zone, phi, 0.01,
                              "e_modification", bias_rate)
    robust_update(weights, h, s, rate, 0.25, bounds, dead_zone, phi, 0.01,
                  LEAKAGES.index("e_modification"), 0.5, True, bias_rate, np.zeros(N_NEURONS + 1),
                  np.zeros(6), np.zeros(6))
    np.testing.assert_allclose(weights, expected, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("bias", [False, True])
def test_composite_update_adds_the_prediction_term(bias: bool) -> None:
    """With κ > 0 the columns also descend the prediction error: − γ κ_j ε_j H_f (the bias row at
    γ_b), ε taken at the new weights; a column with κ_j = 0 is Eq. (24) alone."""
    rng = np.random.default_rng(5)
    n = N_NEURONS + int(bias)
    weights = rng.normal(0.0, 0.1, (n, 6))
    h, h_f = rng.uniform(0.0, 1.0, n), rng.uniform(0.0, 1.0, n)
    if bias:
        h[-1] = 1.0
    s, error = rng.normal(0.0, 1.0, 6), rng.normal(0.0, 2.0, 6)
    rate = np.array([6.0, 6.0, 6.0, 10.0, 0.0, 2.0])
    bias_rate = np.array([1.0, 1.0, 6.0, 0.0, 0.0, 0.0])
    kappa = np.array([0.5, 0.5, 0.2, 0.0, 0.1, 0.0])
    phi, bounds = np.full(6, 0.4), np.full(6, np.inf)
    expected = reference_step(weights, h, s, rate, 0.25, bounds, False, phi, 0.01,
                              "e_modification", bias_rate if bias else None, (h_f, error, kappa))
    robust_update(weights, h, s, rate, 0.25, bounds, False, phi, 0.01,
                  LEAKAGES.index("e_modification"), 0.5, bias, bias_rate, h_f, error, kappa)
    np.testing.assert_allclose(weights, expected, rtol=1e-12, atol=1e-15)


@given(st.floats(1e-3, 1e4), st.floats(1e-4, 0.05), st.floats(0.0, 1.0))
def test_the_prediction_step_never_overshoots(kappa: float, dt: float, feature: float) -> None:
    """With S = 0 and no leak, one step moves λ̂ᵀH_f toward the target Δ_f and never past it,
    however large κ dt γ ‖H_f‖² (an explicit step would overshoot beyond 1 and diverge
    beyond 2): the prediction error shrinks by the factor 1/(1 + dt κ Σ γ H_f²) ∈ (0, 1]."""
    h_f = np.full(N_NEURONS, feature)
    weights, target = np.zeros((N_NEURONS, 6)), np.linspace(-3.0, 3.0, 6)
    error = weights.T @ h_f - target
    rate = np.full(6, 6.0)
    robust_update(weights, np.zeros(N_NEURONS), np.zeros(6), rate, 0.0, np.full(6, np.inf),
                  False, np.ones(6), dt, 0, 0.5, False, np.zeros(6), h_f, error, np.full(6, kappa))
    after = weights.T @ h_f - target
    assert np.all(np.abs(after) <= np.abs(error) * (1.0 + 1e-12))
    assert np.all(after * error >= -1e-12)
