"""The compiled network and update law against direct NumPy transcriptions of their equations:
the Gaussian features of Eq. (22) (adaptive_smc.core.controllers.rbf) and one step of Eq. (24)
with the robust modifications (adaptive_smc.core.controllers.adaptation.robust_update)."""

from __future__ import annotations

import numpy as np
import pytest

from adaptive_smc.core.controllers.adaptation import robust_update
from adaptive_smc.core.controllers.asmc import RBFParams

N_NEURONS = 40


def test_features_are_eq22_on_the_normalised_input() -> None:
    network = RBFParams(input="velocity_position", width=0.7).network()
    xi = np.random.default_rng(3).normal(0.0, 1.0, (5, 9))
    normalised = 2.0 * (xi - network.low) / (network.high - network.low) - 1.0
    distance2 = ((normalised[:, None, :] - network.centres[None]) ** 2).sum(axis=2)
    np.testing.assert_allclose(network.features(xi), np.exp(-distance2 / 0.7 ** 2),
                               rtol=1e-12, atol=1e-300)


def reference_step(weights: np.ndarray, h: np.ndarray, s: np.ndarray, rate: np.ndarray,
                   sigma: float, bound: np.ndarray, dead_zone: bool, phi: np.ndarray,
                   dt: float) -> np.ndarray:
    """λ̂ + dt (γ H sᵀ − σ γ λ̂), each column projected onto ‖λ̂_j‖ ≤ λ_max,j."""
    if dead_zone:
        s = s - phi * np.clip(s / phi, -1.0, 1.0)
    new = weights + dt * (h[:, None] * (rate * s)[None, :] - sigma * rate * weights)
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
    robust_update(weights, h, s, rate, sigma, bounds, dead_zone, phi, 0.01)
    np.testing.assert_allclose(weights, expected, rtol=1e-12, atol=1e-15)
    if np.isfinite(bound):
        assert np.all(np.linalg.norm(weights, axis=0) <= bound * (1.0 + 1e-12))
