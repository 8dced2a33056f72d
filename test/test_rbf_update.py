"""The compiled network and update law against direct NumPy transcriptions of their equations:
the Gaussian features of Eq. (22) (adaptive_smc.core.controllers.rbf) and one step of Eq. (24)
with the robust modifications (adaptive_smc.core.controllers.adaptation.robust_update)."""

from __future__ import annotations

import numpy as np
import pytest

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
                   bias_rate: np.ndarray | None = None) -> np.ndarray:
    """λ̂ + dt (γ H sᵀ − σ_eff γ λ̂), each column projected onto ‖λ̂_j‖ ≤ λ_max,j; σ_eff = σ
    (``sigma``), σ|S_j| (``e_modification``, S before the dead zone); with ``bias_rate`` the
    last row (the bias neuron) uses γ_b instead of γ."""
    surface = s
    if dead_zone:
        s = s - phi * np.clip(s / phi, -1.0, 1.0)
    sigma_eff = sigma * np.abs(surface) if leakage == "e_modification" else np.full(6, sigma)
    gamma = np.tile(rate, (len(h), 1))
    if bias_rate is not None:
        gamma[-1] = bias_rate
    new = weights + dt * (h[:, None] * gamma * s[None, :] - sigma_eff * gamma * weights)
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
                  np.zeros(6))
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
                  LEAKAGES.index("e_modification"), 0.5, True, bias_rate)
    np.testing.assert_allclose(weights, expected, rtol=1e-12, atol=1e-15)
