"""The leakage options of the update law and the bias neuron (adaptation-quality issue).

Unit and property tests of :func:`leak_factor`, :func:`robust_update` and the RBF bias
feature; the closed-loop consequences (no steady bias under a constant disturbance) are in
``test_adaptation.py``.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from adaptive_smc.core.controllers.adaptation import LEAKAGES, leak_factor, robust_update
from adaptive_smc.core.controllers.asmc import (
    AdaptiveSlidingModeController,
    ControllerParams,
    RBFParams,
)
from adaptive_smc.core.controllers.weights_file import load_weights, save_weights

SIGMA = 0.05
SWITCHING, E_MOD, LAYER = (LEAKAGES.index(name) for name in
                           ("switching_sigma", "e_modification", "layer_sigma"))


@given(st.floats(0.0, 100.0), st.floats(0.1, 50.0))
def test_switching_sigma_is_zero_inside_m0_continuous_and_full_beyond_2m0(norm, m0):
    """Ioannou & Tsakalis' profile: 0 up to M0, linear to σ at 2 M0, σ beyond, continuous."""
    value = leak_factor(SWITCHING, SIGMA, norm, m0, 0.0, 1.0)
    if norm <= m0:
        assert value == 0.0
    elif norm >= 2.0 * m0:
        assert value == pytest.approx(SIGMA)
    else:
        assert value == pytest.approx(SIGMA * (norm / m0 - 1.0))
    eps = 1e-9 * m0
    nearby = leak_factor(SWITCHING, SIGMA, norm + eps, m0, 0.0, 1.0)
    assert abs(nearby - value) <= 2e-9 * SIGMA + 1e-15


@given(st.floats(-10.0, 10.0))
def test_e_modification_scales_with_the_surface_and_layer_sigma_caps_it(s):
    assert leak_factor(E_MOD, SIGMA, 3.0, 1.0, s, 0.3) == pytest.approx(SIGMA * abs(s))
    assert leak_factor(0, SIGMA, 3.0, 1.0, s, 0.3) == SIGMA  # plain σ-modification
    layer = leak_factor(LAYER, SIGMA, 3.0, 1.0, s, 0.3)  # e-modification capped at σ
    assert layer == pytest.approx(SIGMA * min(abs(s) / 0.3, 1.0))


def _step(leakage: int, weights: np.ndarray, surface: float) -> np.ndarray:
    w = weights.copy()
    robust_update(w, np.ones(w.shape[0]), np.full(6, surface), np.ones(6), SIGMA,
                  np.full(6, 10.0), False, np.ones(6), 0.01, leakage, 0.5, False, np.zeros(6),
                  np.zeros(w.shape[0]), np.zeros(6), np.zeros(6))
    return w


def test_without_error_only_sigma_leaks_weights_inside_the_switching_threshold():
    """At S = 0 the σ-modification pulls a small weight vector to zero (the bias source); the
    switching σ leaves it (‖λ̂_j‖ = 2 < M0 = 5) and e-modification too (|S| = 0)."""
    weights = np.ones((4, 6))
    assert np.all(_step(0, weights, 0.0) < weights)
    np.testing.assert_array_equal(_step(SWITCHING, weights, 0.0), weights)
    np.testing.assert_array_equal(_step(E_MOD, weights, 0.0), weights)
    np.testing.assert_array_equal(_step(LAYER, weights, 0.0), weights)


def test_switching_sigma_still_pulls_large_weights_back():
    weights = np.full((4, 6), 4.0)  # ‖λ̂_j‖ = 8: between M0 = 5 and 2 M0 = 10
    leaked = _step(SWITCHING, weights, 0.0)
    assert np.all(leaked < weights)
    assert np.all(leaked > _step(0, weights, 0.0))  # less than the full σ at this norm


def test_bias_neuron_is_a_constant_last_feature_and_a_weight_row():
    params = ControllerParams(rbf=RBFParams(n_neurons=10, bias=True))
    network = params.rbf.network()
    assert (network.n_neurons, network.n_features) == (10, 11)
    xi = np.random.default_rng(0).uniform(-3.0, 3.0, (5, 6))
    features = network.features(xi)
    np.testing.assert_array_equal(features[:, -1], 1.0)
    np.testing.assert_array_equal(features[:, :-1],
                                  RBFParams(n_neurons=10, bias=False).network().features(xi))
    assert AdaptiveSlidingModeController([params]).weights.shape == (1, 11, 6)


def test_the_bias_neuron_adapts_at_its_own_rate():
    """With ``has_bias`` the last row moves at γ_b, the Gaussian rows at γ."""
    w = np.zeros((3, 6))
    robust_update(w, np.ones(3), np.ones(6), np.full(6, 2.0), 0.0, np.full(6, 1e9), False,
                  np.ones(6), 0.1, 0, 0.5, True, np.full(6, 5.0), np.zeros(3),
                  np.zeros(6), np.zeros(6))
    np.testing.assert_allclose(w[:2], 0.2)
    np.testing.assert_allclose(w[2], 0.5)


def test_weights_file_refuses_a_network_without_the_bias(tmp_path):
    with_bias = ControllerParams(rbf=RBFParams(bias=True))
    path = save_weights(tmp_path / "w.npz", np.zeros((41, 6)), with_bias)
    assert load_weights(path, with_bias).shape == (41, 6)
    with pytest.raises(ValueError, match="bias"):
        load_weights(path, ControllerParams(rbf=RBFParams(bias=False)))


def test_unknown_leakage_and_out_of_range_threshold_are_refused():
    from dataclasses import replace

    base = ControllerParams()
    with pytest.raises(ValueError, match=r"adaptation\.leakage"):
        AdaptiveSlidingModeController([replace(base, adaptation=replace(
            base.adaptation, leakage="none"))])
    with pytest.raises(ValueError, match=r"adaptation\.leak_start"):
        AdaptiveSlidingModeController([replace(base, adaptation=replace(
            base.adaptation, leak_start=0.0))])


def test_a_weights_file_from_before_the_bias_neuron_loads_into_a_network_without_it(tmp_path):
    """Files saved before ``bias`` was part of the description carry no ``bias`` key: they
    belong to a network without the bias neuron (and are refused by one with it)."""
    plain = ControllerParams(rbf=RBFParams(bias=False))
    path = save_weights(tmp_path / "old.npz", np.ones((40, 6)), plain)
    with np.load(path) as data:
        old = {k: data[k] for k in data.files if k != "bias"}
    np.savez(path, **old)
    assert load_weights(path, plain).shape == (40, 6)
    with pytest.raises(ValueError, match="bias"):
        load_weights(path, ControllerParams(rbf=RBFParams(bias=True)))
