"""Composite adaptation's prediction error (adaptive_smc.core.controllers.composite) against
independent transcriptions: the model acceleration of Eq. (12)/(5) from the allocation matrix
and the rotation matrix, and the filtered prediction error from a NumPy cascade of first-order
stages, on velocities integrated from known commands and a known disturbance."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from adaptive_smc.core.controllers.asmc import AdaptiveSlidingModeController, ControllerParams
from adaptive_smc.core.controllers.composite import (
    model_acceleration,
    prediction_error,
    state_size,
    stop_filters,
)
from adaptive_smc.core.controllers.interface import ReferenceSample, VehicleState
from adaptive_smc.core.rotations import quat_normalize, quat_to_matrix
from adaptive_smc.core.vehicle import GRAVITY_MPS2, VehicleParams

VEHICLE = VehicleParams()
N_FEATURES = 5


def _last_command(state: np.ndarray) -> np.ndarray:
    return state[1:7]  # the layout of composite's module docstring: flag, last a_m, stages


@given(st.lists(st.floats(0.0, 4.5), min_size=4, max_size=4),
       st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4))
def test_model_acceleration_is_the_wrench_of_the_rotors(rotors: list[float], q: list[float]):
    """a_m = [(T/m) R e_z − g e_z, τ/J] with [T, τ] = A F (Eq. (5)) and R of the attitude."""
    quat = np.asarray(q)
    if np.linalg.norm(quat) < 1e-3:
        quat = np.array([1.0, 0.0, 0.0, 0.0])
    quat = quat_normalize(quat)
    state = np.zeros(state_size(N_FEATURES, 1))
    model_acceleration(state, quat, VEHICLE.mass_kg, np.asarray(VEHICLE.inertia_kgm2),
                       VEHICLE.arm_length_m, VEHICLE.moment_ratio_m, np.asarray(rotors))
    wrench = VEHICLE.allocation_matrix @ np.asarray(rotors)
    linear = quat_to_matrix(quat)[:, 2] * wrench[0] / VEHICLE.mass_kg - [0, 0, GRAVITY_MPS2]
    angular = wrench[1:] / np.asarray(VEHICLE.inertia_kgm2)
    np.testing.assert_allclose(_last_command(state), np.concatenate([linear, angular]),
                               rtol=1e-12, atol=1e-12)


def _cascade(signal: np.ndarray, alpha: float, order: int, start: np.ndarray) -> np.ndarray:
    """n first-order stages y ← y + α (u − y) over a (K, …) signal, every stage from ``start``."""
    out = signal.copy()
    for _ in range(order):
        y = start.copy()
        for k in range(len(out)):
            y = y + alpha * (out[k] - y)
            out[k] = y
    return out


@pytest.mark.parametrize(("order", "motor_s"), [(1, 0.0), (2, 0.0), (3, 0.0), (4, 0.0),
                                               (3, 0.03)])
def test_prediction_error_is_the_filtered_model_mismatch(order: int, motor_s: float) -> None:
    """Velocities integrated from commands a_m passed through the motors' first-order lag
    (time constant ``motor_s``, none at 0) and a disturbance D(t), v_{k+1} = v_k +
    dt (a_acting,k + D_k): the kernel's ε is λ̂ᵀ W[H] − W[D] exactly (W the cascade, from
    rest) — the model part of the measured acceleration cancels whatever the commands were."""
    rng = np.random.default_rng(order)
    dt, radps, steps = 0.002, 20.0, 600
    alpha = 1.0 - np.exp(-radps * dt)
    disturbance = np.sin(np.linspace(0.0, 6.0, steps))[:, None] * rng.normal(0.0, 1.0, 6)
    features = rng.uniform(0.0, 1.0, (steps, N_FEATURES))
    weights = rng.normal(0.0, 1.0, (N_FEATURES, 6))
    state = np.zeros(state_size(N_FEATURES, order))
    velocity, error = rng.normal(0.0, 0.5, 6), np.empty(6)

    def command() -> np.ndarray:
        quat = quat_normalize(np.array([1.0, *rng.normal(0.0, 0.05, 3)]))
        model_acceleration(state, quat, VEHICLE.mass_kg, np.asarray(VEHICLE.inertia_kgm2),
                           VEHICLE.arm_length_m, VEHICLE.moment_ratio_m,
                           rng.uniform(1.0, 3.0, 4))
        return _last_command(state).copy()

    acting = command()  # the motors have settled on the command before the start
    prediction_error(state, velocity, features[0], weights, radps, order, motor_s, dt, error)
    np.testing.assert_array_equal(error, 0.0)  # a start from rest
    lag = 1.0 - np.exp(-dt / motor_s) if motor_s > 0.0 else 1.0
    errors = []
    for k in range(1, steps):
        acting = acting + lag * (command() - acting)
        velocity = velocity + dt * (acting + disturbance[k])
        prediction_error(state, velocity, features[k], weights, radps, order, motor_s, dt,
                         error)
        errors.append(error.copy())
    expected = (_cascade(features[1:], alpha, order, np.zeros(N_FEATURES)) @ weights
                - _cascade(disturbance[1:], alpha, order, np.zeros(6)))
    np.testing.assert_allclose(np.array(errors), expected, rtol=1e-9, atol=1e-9)


def test_a_stopped_filter_restarts_from_rest() -> None:
    state = np.zeros(state_size(N_FEATURES, 2))
    error = np.empty(6)
    weights, features = np.ones((N_FEATURES, 6)), np.ones(N_FEATURES)
    prediction_error(state, np.zeros(6), features, weights, 10.0, 2, 0.03, 0.01, error)
    prediction_error(state, np.ones(6), features, weights, 10.0, 2, 0.03, 0.01, error)
    assert np.all(error != 0.0)
    stop_filters(state)
    prediction_error(state, np.full(6, 5.0), features, weights, 10.0, 2, 0.03, 0.01, error)
    np.testing.assert_array_equal(error, 0.0)  # no step from the velocity jump is fused


def _weights_after_a_climb(kappa: float) -> np.ndarray:
    """λ̂ after 50 steps of a vehicle accelerating upward at a constant 0.1 m/s² that its
    controller neither commands nor expects (hover command, reference at rest)."""
    shipped = ControllerParams(formulation="cascaded")
    controller = AdaptiveSlidingModeController([replace(shipped, adaptation=replace(
        shipped.adaptation, prediction_weight=(kappa,) * 3 + (0.0,) * 3))])
    reference = ReferenceSample(np.array([[0.0, 0.0, 1.0]]), np.zeros((1, 3)), np.zeros((1, 3)),
                                np.zeros(1), np.zeros(1))
    for k in range(50):
        t = 0.01 * k
        state = VehicleState(np.array([[0.0, 0.0, 1.0 + 0.05 * t * t]]),
                             np.array([[0.0, 0.0, 0.1 * t]]), np.array([[1.0, 0.0, 0.0, 0.0]]),
                             np.zeros((1, 3)))
        controller.update(t, state, reference)
    return controller.weights.copy()


def test_the_prediction_weight_moves_the_estimate_toward_the_measured_disturbance() -> None:
    """κ > 0 adds a learning signal Eq. (24) does not have: the upward acceleration the
    vehicle shows is a disturbance (+z), so with κ the z estimate grows beyond the
    tracking-error-driven one, more with a larger κ (Lyapunov term −κ (λ̃ᵀH_f)²)."""
    features = np.append(np.zeros(40), 1.0)  # the bias neuron's row alone
    estimates = [_weights_after_a_climb(kappa)[0, :, 2] @ features for kappa in (0.0, 1.0, 10.0)]
    assert estimates[0] < estimates[1] < estimates[2], estimates


@pytest.mark.parametrize(("field", "value"), [("prediction_filter_order", 0),
                                              ("prediction_filter_order", 5),
                                              ("prediction_filter_radps", 0.0)])
def test_a_bad_prediction_filter_is_refused_by_name(field: str, value: float) -> None:
    shipped = ControllerParams()
    bad = replace(shipped, adaptation=replace(shipped.adaptation, **{field: value}))
    with pytest.raises(ValueError, match=f"adaptation.{field}"):
        AdaptiveSlidingModeController([bad])


def test_a_live_retune_keeps_the_filters_of_the_same_order_and_restarts_another() -> None:
    """A retune (the controller node builds a fresh controller and takes the adaptation over)
    continues the prediction filters; a new filter order cannot, so they restart from rest."""
    def composite(order: int) -> AdaptiveSlidingModeController:
        shipped = ControllerParams(formulation="cascaded")
        return AdaptiveSlidingModeController([replace(shipped, adaptation=replace(
            shipped.adaptation, prediction_weight=(1.0,) * 3 + (0.0,) * 3,
            prediction_filter_order=order))])

    running = composite(2)
    reference = ReferenceSample(np.array([[0.0, 0.0, 1.0]]), np.zeros((1, 3)), np.zeros((1, 3)),
                                np.zeros(1), np.zeros(1))
    for k in range(5):
        running.update(0.01 * k, VehicleState(np.array([[0.0, 0.0, 1.0]]),
                                              np.array([[0.0, 0.0, 0.01 * k]]),
                                              np.array([[1.0, 0.0, 0.0, 0.0]]), np.zeros((1, 3))),
                       reference)
    same, other = composite(2), composite(3)
    same.take_adaptation_from(running)
    other.take_adaptation_from(running)
    np.testing.assert_array_equal(same._filters, running._filters)
    assert same._filters is not running._filters
    assert other._filters[0, 0] == 0.0  # stopped: the next step starts it from rest
    np.testing.assert_array_equal(other.weights, running.weights)


def test_after_a_gap_longer_than_max_dt_the_prediction_restarts_instead_of_fusing_a_spike():
    """An odometry outage longer than ``max_dt_s``: the velocity change across it is not an
    acceleration over the clipped adaptation step, so the filters restart (ε = 0 on that step)
    and the κ controller's weights move exactly as the κ = 0 law's would."""
    shipped = ControllerParams(formulation="cascaded")

    def controller(kappa: float) -> AdaptiveSlidingModeController:
        return AdaptiveSlidingModeController([replace(shipped, adaptation=replace(
            shipped.adaptation, prediction_weight=(kappa,) * 3 + (0.0,) * 3))])

    def state(vz: float) -> VehicleState:
        return VehicleState(np.array([[0.0, 0.0, 1.0]]), np.array([[0.0, 0.0, vz]]),
                            np.array([[1.0, 0.0, 0.0, 0.0]]), np.zeros((1, 3)))

    reference = ReferenceSample(np.array([[0.0, 0.0, 1.0]]), np.zeros((1, 3)), np.zeros((1, 3)),
                                np.zeros(1), np.zeros(1))
    composite = controller(10.0)
    for k in range(20):
        composite.update(0.01 * k, state(0.001 * k), reference)
    plain = controller(0.0)
    plain.take_adaptation_from(composite)
    gap_s = 4.0 * shipped.max_dt_s
    for c in (composite, plain):
        c.update(0.19 + gap_s, state(0.5), reference)
    np.testing.assert_array_equal(composite.weights, plain.weights)
