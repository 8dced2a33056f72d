"""PX4-style attitude and rate loops (adaptive_smc.core.controllers.attitude_rate): sign
conventions, quaternion double cover, Brescianini's yaw weighting, rate limits, the rate PID's
anti-windup and derivative on measurement, guarded inputs, the closed loop on the real
rigid-body plant, and batch consistency."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from adaptive_smc.core.aerodynamics.turbulence import TurbulenceParams
from adaptive_smc.core.controllers.attitude_rate import (
    AttitudeRateController,
    AttitudeRateParams,
)
from adaptive_smc.core.plant.rigid_body import QUAT
from adaptive_smc.core.plant.simulator import BatchPlant, PlantParams
from adaptive_smc.core.rotations import euler_zyx_to_quat, quat_to_euler_zyx, quat_to_matrix
from adaptive_smc.core.vehicle import VehicleParams, allocate

PARAMS = AttitudeRateParams()
VEHICLE = VehicleParams()
LEVEL = np.array([[1.0, 0.0, 0.0, 0.0]])
DT_S = 0.01


def controller(b: int = 1, params: AttitudeRateParams = PARAMS) -> AttitudeRateController:
    return AttitudeRateController([params] * b, [VEHICLE] * b)


def quat(roll_deg: float = 0.0, pitch_deg: float = 0.0, yaw_deg: float = 0.0) -> np.ndarray:
    return euler_zyx_to_quat(np.radians([[roll_deg, pitch_deg, yaw_deg]]))


# --- attitude loop ---------------------------------------------------------------------------

@pytest.mark.parametrize("axis", [0, 1, 2])
def test_small_error_gives_restoring_rate_and_torque(axis: int) -> None:
    angles = [0.0, 0.0, 0.0]
    angles[axis] = 5.0
    c = controller()
    rate = c.attitude_to_rate(quat(*angles), LEVEL)
    torque = c.rate_to_torque(DT_S, np.zeros((1, 3)), rate)
    assert rate[0, axis] < 0.0 and torque[0, axis] < 0.0
    others = [i for i in range(3) if i != axis]
    np.testing.assert_allclose(rate[0, others], 0.0, atol=1e-12)
    # Small error: ω_sp ≈ K θ_e on every axis, yaw included (PX4 divides K_ψ by the yaw weight).
    assert rate[0, axis] == pytest.approx(-PARAMS.attitude_gain[axis] * math.radians(5.0),
                                          rel=0.01)


def test_yaw_rate_feed_forward_is_about_world_z() -> None:
    c = controller()
    level = c.attitude_to_rate(LEVEL, LEVEL, np.array([0.5]))
    np.testing.assert_allclose(level, [[0.0, 0.0, 0.5]], atol=1e-12)
    tilted = quat(roll_deg=30.0)
    rate = c.attitude_to_rate(tilted, tilted, np.array([0.5]))
    # World z in body axes for a roll φ: (0, sin φ, cos φ).
    np.testing.assert_allclose(rate, [[0.0, 0.5 * 0.5, 0.5 * math.cos(math.radians(30.0))]],
                               atol=1e-12)


unit_quat = st.tuples(*[st.floats(-1.0, 1.0)] * 4).filter(lambda q: sum(c * c for c in q) > 0.05)


@settings(max_examples=200, deadline=None)
@given(unit_quat, unit_quat)
def test_double_cover_q_and_minus_q_give_the_same_rate(q: tuple, q_d: tuple) -> None:
    q, q_d = np.array([q]), np.array([q_d])
    c = controller()
    ref = c.attitude_to_rate(q, q_d)
    for a, b in ((-q, q_d), (q, -q_d), (-q, -q_d), (3.0 * q, 0.5 * q_d)):
        np.testing.assert_allclose(c.attitude_to_rate(a, b), ref, atol=1e-9)


UNLIMITED = dataclasses.replace(PARAMS, max_rate_radps=(100.0, 100.0, 100.0))


def test_yaw_weight_zero_corrects_only_the_tilt() -> None:
    """Brescianini et al. 2013, §3: the reduced attitude moves body z onto the desired z by the
    shortest rotation; with yaw weight 0 nothing else is corrected, whatever the yaw error."""
    c = controller(params=dataclasses.replace(UNLIMITED, yaw_weight=0.0))
    np.testing.assert_allclose(c.attitude_to_rate(quat(yaw_deg=60.0), LEVEL), 0.0, atol=1e-12)
    combined = c.attitude_to_rate(quat(roll_deg=40.0, yaw_deg=90.0), quat(yaw_deg=90.0 - 70.0))
    tilt_only = c.attitude_to_rate(quat(roll_deg=40.0), LEVEL)
    np.testing.assert_allclose(combined, tilt_only, atol=1e-12)
    assert tilt_only[0, 0] == pytest.approx(-PARAMS.attitude_gain[0] * 2.0 * math.sin(
        math.radians(20.0)))


def test_yaw_weight_one_is_the_full_quaternion_error() -> None:
    c = controller(params=dataclasses.replace(UNLIMITED, yaw_weight=1.0))
    q, q_d = quat(30.0, -20.0, 100.0), quat(-10.0, 15.0, -40.0)
    # q_e = q⁻¹ ⊗ q_d for these angles, computed independently from rotation matrices.
    r_e = quat_to_matrix(q)[0].T @ quat_to_matrix(q_d)[0]
    angle = math.acos((np.trace(r_e) - 1.0) / 2.0)
    axis = np.array([r_e[2, 1] - r_e[1, 2], r_e[0, 2] - r_e[2, 0], r_e[1, 0] - r_e[0, 1]])
    axis /= np.linalg.norm(axis)
    expected = np.array(PARAMS.attitude_gain) * 2.0 * math.sin(angle / 2.0) * axis
    np.testing.assert_allclose(c.attitude_to_rate(q, q_d)[0], expected, atol=1e-9)


def test_yaw_weight_scales_a_large_yaw_error() -> None:
    """A pure 90° yaw error with weight w is corrected as a w·90° error with gain K_ψ/w."""
    w = PARAMS.yaw_weight
    rate = controller(params=UNLIMITED).attitude_to_rate(LEVEL, quat(yaw_deg=90.0))
    expected = PARAMS.attitude_gain[2] / w * 2.0 * math.sin(math.radians(w * 45.0))
    np.testing.assert_allclose(rate, [[0.0, 0.0, expected]], atol=1e-12)


@pytest.mark.parametrize("angles", [(170.0, 0.0, 0.0), (0.0, 89.0, 0.0), (180.0, 0.0, 0.0),
                                    (120.0, -60.0, 150.0)])
def test_rate_limit_respected(angles: tuple) -> None:
    c = controller()
    rate = c.attitude_to_rate(quat(*angles), LEVEL, np.array([50.0]))
    assert np.all(np.isfinite(rate))
    assert np.all(np.abs(rate[0]) <= np.array(PARAMS.max_rate_radps) + 1e-12)
    assert np.max(np.abs(rate[0])) == pytest.approx(max(PARAMS.max_rate_radps))


def test_upside_down_uses_the_full_attitude_error() -> None:
    """Body z exactly opposite the desired one: the tilt rotation is undefined; PX4 falls back
    to the full attitude error, a rotation about the roll axis here."""
    rate = controller(params=UNLIMITED).attitude_to_rate(quat(roll_deg=180.0), LEVEL)
    assert abs(rate[0, 0]) == pytest.approx(2.0 * PARAMS.attitude_gain[0])
    np.testing.assert_allclose(rate[0, 1:], 0.0, atol=1e-9)


# --- rate loop -------------------------------------------------------------------------------

def test_torque_is_inertia_times_angular_acceleration_without_derivative_kick() -> None:
    heavy = dataclasses.replace(VEHICLE, inertia_kgm2=(0.02, 0.03, 0.04))
    c = AttitudeRateController([PARAMS], [heavy])
    omega = np.array([[0.1, -0.2, 0.3]])
    c.rate_to_torque(DT_S, omega, np.zeros((1, 3)))
    integral = c.integral.copy()
    setpoint = np.array([[1.0, 2.0, -1.0]])  # a setpoint step at constant ω: no D kick
    torque = c.rate_to_torque(DT_S, omega, setpoint)
    expected = np.array(heavy.inertia_kgm2) * (np.array(PARAMS.rate_p) * (setpoint - omega)
                                               + integral)
    np.testing.assert_allclose(torque, expected, rtol=1e-12)


def test_derivative_acts_on_the_measured_rate() -> None:
    c = controller()
    c.rate_to_torque(DT_S, np.zeros((1, 3)), np.zeros((1, 3)))
    c.integral[:] = 0.0
    omega = np.array([[0.1, 0.1, 0.1]])
    torque = c.rate_to_torque(DT_S, omega, omega)  # zero error, rate rising at 10 rad/s²
    expected = -np.array(VEHICLE.inertia_kgm2) * np.array(PARAMS.rate_d) * 10.0
    np.testing.assert_allclose(torque, [expected], rtol=1e-9, atol=1e-15)


def test_integrator_is_clamped() -> None:
    c = controller()
    for _ in range(2000):
        c.rate_to_torque(DT_S, np.zeros((1, 3)), np.array([[1.0, -1.0, 1.0]]))
    limit = np.array(PARAMS.rate_integrator_limit)
    np.testing.assert_allclose(c.integral[0], limit * [1.0, -1.0, 1.0])


def test_integrator_frozen_while_saturated_but_may_unwind() -> None:
    c = controller()
    for _ in range(20):
        c.rate_to_torque(DT_S, np.zeros((1, 3)), np.full((1, 3), 0.5))
    wound = c.integral.copy()
    assert np.all(wound > 0.0)
    for _ in range(50):  # same sign of error while saturated: frozen
        c.rate_to_torque(DT_S, np.zeros((1, 3)), np.full((1, 3), 0.5), np.array([True]))
    np.testing.assert_array_equal(c.integral, wound)
    c.rate_to_torque(DT_S, np.zeros((1, 3)), np.full((1, 3), -0.5), np.array([True]))
    assert np.all(c.integral < wound) and np.all(c.integral >= 0.0)  # unwinding allowed
    c.rate_to_torque(DT_S, np.zeros((1, 3)), np.full((1, 3), 0.5), np.array([False]))
    assert np.all(c.integral > wound - 1.0)  # not saturated: integrates again


@pytest.mark.parametrize("dt", [0.0, -0.01, math.nan, math.inf])
def test_bad_dt_skips_integration_and_derivative(dt: float) -> None:
    c = controller()
    c.rate_to_torque(DT_S, np.zeros((1, 3)), np.ones((1, 3)))
    integral = c.integral.copy()
    torque = c.rate_to_torque(dt, np.full((1, 3), 0.5), np.ones((1, 3)))
    np.testing.assert_array_equal(c.integral, integral)
    expected = np.array(VEHICLE.inertia_kgm2) * (np.array(PARAMS.rate_p) * 0.5 + integral)
    np.testing.assert_allclose(torque, expected, rtol=1e-12)


def test_stalled_input_integrates_at_most_the_maximum_step() -> None:
    a, b = controller(), controller()
    for c, dt in ((a, 0.05), (b, 100.0)):
        c.rate_to_torque(dt, np.zeros((1, 3)), np.full((1, 3), 0.1))
    np.testing.assert_array_equal(a.integral, b.integral)


# --- guarded inputs --------------------------------------------------------------------------

@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 1e300])
@pytest.mark.parametrize("field", ["orientation", "reference", "omega", "yaw_rate"])
def test_invalid_input_zeroes_that_flight_only(field: str, bad: float) -> None:
    c = controller(b=3)
    q = np.repeat(quat(10.0, -5.0, 3.0), 3, axis=0)
    q_d = np.repeat(LEVEL, 3, axis=0)
    omega = np.full((3, 3), 0.2)
    ff = np.full(3, 0.1)
    c.update(DT_S, q, omega, q_d, ff)
    integral = c.integral.copy()
    {"orientation": q, "reference": q_d, "omega": omega}.get(field, ff[:, None])[1, 0] = bad
    if field == "yaw_rate":
        ff[1] = bad
    torque = c.update(DT_S, q, omega, q_d, ff)
    assert np.all(np.isfinite(torque))
    np.testing.assert_array_equal(torque[1], 0.0)
    np.testing.assert_array_equal(c.integral[1], integral[1])
    assert np.all(np.abs(torque[[0, 2]]) > 0.0)
    assert (c.attitude_invalid | c.rate_invalid).tolist() == [False, True, False]


def test_zero_quaternion_is_invalid_and_huge_finite_quaternion_is_fine() -> None:
    c = controller(b=2)
    rate = c.attitude_to_rate(np.array([[0.0, 0.0, 0.0, 0.0], [1e300, 1e300, 0.0, 0.0]]),
                              np.repeat(LEVEL, 2, axis=0))
    assert c.attitude_invalid.tolist() == [True, True]  # 1e300 > INPUT_BOUND
    np.testing.assert_array_equal(rate, 0.0)
    rate = c.attitude_to_rate(np.array([[1e5, 1e5, 0.0, 0.0]]).repeat(2, 0),
                              np.array([[1e-300, 0.0, 0.0, 0.0]]).repeat(2, 0))
    assert not c.attitude_invalid.any()
    np.testing.assert_allclose(rate, controller(b=2).attitude_to_rate(
        np.repeat(quat(roll_deg=90.0), 2, axis=0), np.repeat(LEVEL, 2, axis=0)), atol=1e-9)


def test_inputs_of_the_wrong_batch_size_are_refused() -> None:
    """The compiled loops index without bounds checks: a wrong shape is a ValueError."""
    c = controller(b=2)
    two = np.repeat(LEVEL, 2, axis=0)
    with pytest.raises(ValueError):
        c.attitude_to_rate(LEVEL, two)
    with pytest.raises(ValueError):
        c.rate_to_torque(DT_S, np.zeros((2, 3)), np.zeros((1, 3)))
    with pytest.raises(ValueError):
        c.update(DT_S, two, np.zeros((2, 3)), two, np.zeros(3))
    with pytest.raises(ValueError):
        c.attitude_to_rate(np.zeros((2, 3)), two)


# --- closed loop on the real plant -----------------------------------------------------------

def fly_attitude_step(initial_euler_deg: list[tuple], params: list[AttitudeRateParams],
                      duration_s: float = 1.0, seeds: list[int] | None = None) -> np.ndarray:
    """Level the vehicle from the given attitudes on the RK4 plant (500 Hz physics, 100 Hz
    odometry with noise, 30 ms motors), hover thrust, per-rotor clamped allocation.
    Returns the true Euler angles (n, B, 3) [deg] after each control period."""
    b = len(params)
    plant = BatchPlant([PlantParams(turbulence=TurbulenceParams(enabled=False))] * b,
                       list(range(b)) if seeds is None else seeds)
    plant.state[:, QUAT] = euler_zyx_to_quat(np.radians(np.array(initial_euler_deg)))
    c = AttitudeRateController(params, [VEHICLE] * b)
    saturated = np.zeros(b, dtype=bool)
    thrust = np.full(b, VEHICLE.hover_thrust_n)
    angles = []
    for _ in range(round(duration_s / DT_S)):
        odom = plant.measure()
        torque = c.update(DT_S, odom.orientation_wxyz, odom.angular_velocity_body_radps,
                          np.repeat(LEVEL, b, axis=0), None, saturated)
        allocation = allocate(VEHICLE, thrust, torque)
        saturated = allocation.saturated
        plant.set_rotor_command(allocation.rotor_thrust_n)
        for _ in range(5):
            plant.step()
        angles.append(np.degrees(quat_to_euler_zyx(plant.state[:, QUAT])))
    return np.array(angles)


@pytest.mark.parametrize("axis", [0, 1])
def test_closed_loop_20_degree_step_settles_below_1_degree_in_half_a_second(axis: int) -> None:
    start = [0.0, 0.0, 0.0]
    start[axis] = 20.0
    angles = fly_attitude_step([tuple(start)], [PARAMS])
    t = np.arange(1, angles.shape[0] + 1) * DT_S
    error = np.abs(angles[:, 0, :]).max(axis=1)
    assert np.all(error[t >= 0.5] < 1.0)
    assert angles[:, 0, axis].min() > -2.0  # well damped: overshoot below 10 %


def test_closed_loop_yaw_step_settles() -> None:
    angles = fly_attitude_step([(0.0, 0.0, 20.0)], [PARAMS], duration_s=1.5)
    t = np.arange(1, angles.shape[0] + 1) * DT_S
    assert np.all(np.abs(angles[t >= 1.0, 0, :]) < 1.0)


def test_batch_gives_the_same_result_per_flight_as_alone() -> None:
    starts = [(20.0, 0.0, 0.0), (0.0, -15.0, 10.0), (5.0, 5.0, -30.0)]
    params = [PARAMS, dataclasses.replace(PARAMS, attitude_gain=(6.5, 6.5, 2.8)),
              dataclasses.replace(PARAMS, yaw_weight=1.0, rate_p=(20.0, 20.0, 5.0))]
    together = fly_attitude_step(starts, params, duration_s=0.3)
    for i in range(3):  # each flight alone, with the seed it had in the batch
        alone = fly_attitude_step([starts[i]], [params[i]], duration_s=0.3, seeds=[i])
        np.testing.assert_array_equal(alone[:, 0], together[:, i])
