"""The velocity-bias observer (``core.velocity_bias``) and why the controller needs it.

An autopilot estimate on GPS reports a velocity whose mean is not the derivative of its
position (PX4 v1.15.4 SITL: 3 / 4 / −6 mm/s in a hold that moved < 0.5 mm/s). The sliding
surface integrates it: the closed loop below — the shipped cascaded ASMC on the nominal
translational model with perfect attitude tracking — holds a steady position error with such a
bias, and none once the observer takes the velocity's slow part from the position.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from adaptive_smc.core.controllers.asmc import AdaptiveSlidingModeController, ControllerParams
from adaptive_smc.core.controllers.interface import ReferenceSample, VehicleState
from adaptive_smc.core.vehicle import GRAVITY_MPS2
from adaptive_smc.core.velocity_bias import VelocityBiasObserver

RATE_HZ = 100.0


def _walk(seed: int, n: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """A smooth random motion: positions (n, 1, 3) and their exact velocities."""
    rng = np.random.default_rng(seed)
    acc = np.cumsum(rng.normal(0.0, 0.3, (n, 1, 3)), axis=0) * dt
    velocity = np.cumsum(acc, axis=0) * dt
    position = np.cumsum(velocity, axis=0) * dt
    # the velocity whose integral the positions are (trapezoid-consistent differencing)
    return position, np.concatenate([velocity[:1], np.diff(position, axis=0) / dt])


@settings(max_examples=30)
@given(bias=st.tuples(*[st.floats(-0.05, 0.05)] * 3), seed=st.integers(0, 10_000),
       tau=st.floats(0.5, 5.0))
def test_a_constant_bias_is_found_and_removed(bias, seed, tau):
    dt = 1.0 / RATE_HZ
    n = int(10 * tau * RATE_HZ)
    position, velocity = _walk(seed, n, dt)
    observer = VelocityBiasObserver(tau)
    for k in range(n):
        corrected = observer.update(k * dt, position[k], velocity[k] + np.array(bias))
    np.testing.assert_allclose(observer.bias_mps[0], bias, atol=1e-3)
    np.testing.assert_allclose(corrected[0], velocity[-1, 0], atol=1e-3)


def test_fast_motion_passes_unchanged_and_a_consistent_velocity_is_left_alone():
    dt, tau = 1.0 / RATE_HZ, 2.0
    t = np.arange(0.0, 20.0, dt)
    omega = 2 * math.pi * 2.0  # 2 Hz, far above 1/τ
    position = 0.01 * np.sin(omega * t)
    velocity = 0.01 * omega * np.cos(omega * t)
    observer = VelocityBiasObserver(tau)
    out = np.array([observer.update(tk, np.full((1, 3), p), np.full((1, 3), v))[0, 0]
                    for tk, p, v in zip(t, position, velocity)])
    assert np.abs(out - velocity)[len(t) // 2:].max() < 0.03 * 0.01 * omega
    assert abs(observer.bias_mps[0, 0]) < 1e-3


def test_a_gap_restarts_the_differencing_and_keeps_the_bias():
    observer = VelocityBiasObserver(1.0, max_gap_s=0.5)
    for k in range(1000):
        observer.update(0.01 * k, np.zeros((1, 3)), np.full((1, 3), 0.02))
    held = observer.bias_mps.copy()
    np.testing.assert_allclose(held, 0.02, atol=1e-4)
    # an outage of 2 s across which the vehicle moved 0.3 m: no velocity of 0.15 m/s invented
    observer.update(12.0, np.full((1, 3), 0.3), np.full((1, 3), 0.02))
    np.testing.assert_array_equal(observer.bias_mps, held)


def test_a_position_reset_is_no_velocity():
    """PX4 SIH on GPS: EKF2's first fix moved the estimate 40 m in one 20-ms sample."""
    observer = VelocityBiasObserver(2.0)
    for k in range(500):
        observer.update(0.02 * k, np.zeros((1, 3)), np.full((1, 3), 0.003))
    held = observer.bias_mps.copy()
    observer.update(10.0, np.array([[-40.0, -20.0, 0.1]]), np.full((1, 3), 0.003))
    np.testing.assert_array_equal(observer.bias_mps, held)
    assert observer.resets == 1
    observer.update(10.02, np.array([[-40.0, -20.0, 0.1]]), np.full((1, 3), 0.003))
    assert np.abs(observer.bias_mps - held).max() < 1e-4  # differencing from the new position


def test_the_time_constant_must_be_positive():
    with pytest.raises(ValueError, match="time_constant_s"):
        VelocityBiasObserver(0.0)


def _hold_with_velocity_bias(bias_mps: tuple[float, float, float],
                             observer: VelocityBiasObserver | None,
                             duration_s: float = 60.0) -> np.ndarray:
    """Mean position error [m] over the last 10 s of a 1-m hover with the velocity reported
    ``bias_mps`` off; cascaded ASMC (shipped law), attitude taken at once."""
    params = ControllerParams(formulation="cascaded", adaptive=True)
    ctrl = AdaptiveSlidingModeController([params])
    m, dt = params.vehicle.mass_kg, 1.0 / RATE_HZ
    p, v = np.array([0.0, 0.0, 1.0]), np.zeros(3)
    ref = ReferenceSample(np.array([[0.0, 0.0, 1.0]]), np.zeros((1, 3)), np.zeros((1, 3)),
                          np.zeros(1), np.zeros(1))
    errors = []
    for k in range(int(duration_s * RATE_HZ)):
        measured = (v + np.asarray(bias_mps))[None]
        if observer is not None:
            measured = observer.update(k * dt, p[None], measured)
        q = np.array([[1.0, 0.0, 0.0, 0.0]])
        out = ctrl.update(k * dt, VehicleState(p[None].copy(), measured, q, np.zeros((1, 3))),
                          ref)
        w, x, y, z = out.attitude_reference_wxyz[0]
        thrust_axis = np.array([2 * (x * z + w * y), 2 * (y * z - w * x),
                                1 - 2 * (x * x + y * y)])
        acc = out.thrust_n[0] / m * thrust_axis - [0.0, 0.0, GRAVITY_MPS2]
        v = v + dt * acc
        p = p + dt * v
        if k * dt >= duration_s - 10.0:
            errors.append(p - ref.position_m[0])
    return np.mean(errors, axis=0)


def test_a_velocity_bias_holds_a_steady_error_the_observer_removes():
    """The ArduCopter-on-GPS symptom (a steady ≈ 1 cm offset, S ≠ 0 all through the hold),
    reproduced with a 16 mm/s bias, and removed."""
    bias = (0.016, -0.016, 0.0)
    biased = _hold_with_velocity_bias(bias, None)
    assert abs(biased[0]) > 4e-3 and abs(biased[1]) > 4e-3, biased
    assert np.sign(biased[0]) == -np.sign(bias[0])  # e balances the bias: Λ e ≈ −v_b
    fixed = _hold_with_velocity_bias(bias, VelocityBiasObserver(2.0))
    assert np.abs(fixed).max() < 1e-3, fixed
