"""The PX4-style cascaded PID baseline (adaptive_smc.core.controllers.cascaded_pid) on the real
plant: hover, step response, anti-windup, a mass-model error removed by the integrator, guarded
inputs and batch consistency."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from adaptive_smc.core.aerodynamics.ground_effect import GroundEffectParams
from adaptive_smc.core.aerodynamics.turbulence import TurbulenceParams
from adaptive_smc.core.controllers.cascaded_pid import CascadedPIDController, CascadedPIDParams
from adaptive_smc.core.controllers.interface import ReferenceSample, VehicleState
from adaptive_smc.core.plant.rigid_body import QUAT
from adaptive_smc.core.plant.simulator import BatchPlant, PlantParams
from adaptive_smc.core.rotations import quat_to_euler_zyx
from adaptive_smc.core.trajectories import Hover, Trajectory
from adaptive_smc.core.vehicle import GRAVITY_MPS2, VehicleParams

PARAMS = CascadedPIDParams()
VEHICLE = VehicleParams()
CALM = PlantParams(turbulence=TurbulenceParams(enabled=False))
RATE_HZ = 100.0


def fly(controller: CascadedPIDController, plant: list[PlantParams], trajectory: Trajectory,
        duration_s: float, seeds: list[int] | None = None) -> dict[str, np.ndarray]:
    """Closed loop on the RK4 plant: 100 Hz odometry answered at once, 500 Hz physics.
    Returns per control step (n, B, ...): position error p − p_r [m], true yaw [rad],
    velocity integral [m/s²] and saturation flags."""
    b = len(plant)
    sim = BatchPlant(plant, list(range(b)) if seeds is None else seeds)
    per_sample = round(plant[0].physics_rate_hz / RATE_HZ)
    t = np.arange(round(duration_s * RATE_HZ)) / RATE_HZ
    track = trajectory.sample(t)
    log: dict[str, list] = {"error": [], "yaw": [], "integral": [], "saturated": []}
    for k in range(t.size):
        odom = sim.measure()
        state = VehicleState(odom.position_m, odom.velocity_world_mps(), odom.orientation_wxyz,
                             odom.angular_velocity_body_radps)
        reference = ReferenceSample(*(np.repeat(a[k][None], b, axis=0) for a in (
            track.position_m, track.velocity_mps, track.acceleration_mps2, track.yaw_rad,
            track.yaw_rate_radps)))
        out = controller.update(float(t[k]), state, reference)
        sim.set_rotor_command(out.rotor_thrust_n)
        log["error"].append(sim.state[:, :3] - track.position_m[k])
        log["yaw"].append(quat_to_euler_zyx(sim.state[:, QUAT])[:, 2])
        log["integral"].append(controller.integral.copy())
        log["saturated"].append(out.saturated)
        for _ in range(per_sample):
            sim.step()
    assert not sim.crashed.any()
    return {key: np.array(value) for key, value in log.items()}


def test_hover_holds_position_in_turbulence() -> None:
    plant = PlantParams(initial_position_m=(0.0, 0.0, 1.0))
    log = fly(CascadedPIDController([PARAMS]), [plant], Hover((0.0, 0.0, 1.0)), 20.0)
    error = np.abs(log["error"][:, 0])
    assert np.all(error.mean(axis=0) < 0.01)
    assert np.all(error.max(axis=0) < 0.04)


def test_step_response_is_well_damped() -> None:
    """0.5 m / −0.3 m / +0.5 m from hover: no more than 5 % overshoot, within 2 % after 3 s
    (measured: x, y within 2 % after 1.9 s, z after 2.4 s; the cascaded SMC: 2.8 s, 2.2 s)."""
    target = np.array([0.5, -0.3, 1.5])
    log = fly(CascadedPIDController([PARAMS]), [CALM], Hover(tuple(target)), 4.0)
    step = target - np.array(CALM.initial_position_m)
    fraction = log["error"][:, 0] / step  # −1 at the start, 0 at the target
    t = np.arange(fraction.shape[0]) / RATE_HZ
    assert np.all(fraction.max(axis=0) < 0.05)
    assert np.all(np.abs(fraction[t >= 3.0]) < 0.02)


def test_yaw_step_in_hover() -> None:
    """30° heading step: within 1° after 2 s, overshoot below 2°, position held to 1 cm."""
    log = fly(CascadedPIDController([PARAMS]), [CALM], Hover((0.0, 0.0, 1.0), math.radians(30.0)),
              3.0)
    yaw = np.degrees(log["yaw"][:, 0])
    t = np.arange(yaw.size) / RATE_HZ
    assert np.all(np.abs(yaw[t >= 2.0] - 30.0) < 1.0)
    assert yaw.max() < 32.0
    assert np.abs(log["error"][:, 0]).max() < 0.01


def test_integrator_removes_a_mass_model_error() -> None:
    """Plant 20 % heavier than the model: the integral settles at the missing 0.2 g and the
    height error goes to zero; without the integral it would stay at 0.2 g/(K_v K_p). (No
    ground effect, which at 1 m would supply part of the missing thrust.)"""
    heavy = dataclasses.replace(CALM, vehicle=dataclasses.replace(VEHICLE, mass_kg=0.96),
                                ground_effect=GroundEffectParams(model="none"))
    no_i = dataclasses.replace(PARAMS, velocity_i=(0.0, 0.0, 0.0))
    log = fly(CascadedPIDController([PARAMS, no_i]), [heavy, heavy], Hover((0.0, 0.0, 1.0)),
              15.0)
    t = np.arange(log["error"].shape[0]) / RATE_HZ
    late = t >= 13.0
    assert np.abs(log["error"][late, 0, 2]).max() < 0.002  # 12 cm after 2 s
    assert log["integral"][late, 0, 2].mean() == pytest.approx(0.2 * GRAVITY_MPS2, rel=0.02)
    droop = 0.2 * GRAVITY_MPS2 / (PARAMS.velocity_p[2] * PARAMS.position_gain[2])
    assert log["error"][late, 1, 2].mean() == pytest.approx(-droop, rel=0.05)


def test_integrator_does_not_wind_up_against_the_acceleration_limit() -> None:
    """A 3 m climb: the acceleration command sits at its limit for most of it. The integrator
    stays put while it does, so the vehicle arrives without the overshoot windup would cause
    (measured without the conditional integration: |I_z| up to 4.8 m/s², 18 cm overshoot)."""
    log = fly(CascadedPIDController([PARAMS]), [CALM], Hover((0.0, 0.0, 4.0)), 6.0)
    assert np.abs(log["integral"][:, 0, 2]).max() < 0.5
    assert log["error"][:, 0, 2].max() < 0.02


def test_integrator_bounded_and_frozen_while_the_rotors_saturate() -> None:
    """Weak rotors (thrust-to-weight 1.15) and a climb: the allocation clips; the integrators
    stay within their limits and do not grow while clipped, and the climb ends without
    overshoot (measured without anti-windup: 10 cm)."""
    weak = dataclasses.replace(VEHICLE, rotor_thrust_max_n=2.25)
    params = dataclasses.replace(PARAMS, vehicle=weak)
    log = fly(CascadedPIDController([params]), [dataclasses.replace(CALM, vehicle=weak)],
              Hover((0.3, 0.0, 2.0)), 6.0)
    saturated = log["saturated"][:, 0]
    assert saturated.mean() > 0.2
    integral = log["integral"][:, 0]
    assert np.all(np.abs(integral) <= np.array(PARAMS.velocity_integrator_limit))
    grows = np.abs(integral[1:]) > np.abs(integral[:-1]) + 1e-12
    assert not np.any(grows & saturated[:-1, None])
    assert log["error"][:, 0, 2].max() < 0.02


def make_inputs(b: int, position=(0.0, 0.0, 1.0), reference=(0.0, 0.0, 1.0)):
    state = VehicleState(np.tile(position, (b, 1)).astype(float), np.zeros((b, 3)),
                         np.tile([1.0, 0.0, 0.0, 0.0], (b, 1)), np.zeros((b, 3)))
    ref = ReferenceSample(np.tile(reference, (b, 1)).astype(float), np.zeros((b, 3)),
                          np.zeros((b, 3)), np.zeros(b), np.zeros(b))
    return state, ref


def test_position_error_tilts_towards_the_reference() -> None:
    """Reference 0.1 m ahead in +x, then +y: pitch up (θ > 0 accelerates +x under Eq. (6)) and
    roll negative (φ < 0 accelerates +y); thrust ≈ hover."""
    for reference, axis, sign in (((0.1, 0.0, 1.0), 1, 1.0), ((0.0, 0.1, 1.0), 0, -1.0)):
        state, ref = make_inputs(1, reference=reference)
        out = CascadedPIDController([PARAMS]).update(0.0, state, ref)
        assert sign * out.euler_reference_rad[0, axis] > 0.05
        assert out.thrust_n[0] == pytest.approx(VEHICLE.hover_thrust_n, rel=0.02)
        np.testing.assert_array_equal(out.disturbance_estimate, 0.0)
        np.testing.assert_array_equal(out.slack, 0.0)
    # The reported surface is v − v_sp = ė + K_p e, the ASMC's S = ė + K e.
    np.testing.assert_allclose(out.sliding_surface[0, :3], [0.0, PARAMS.position_gain[1] * -0.1,
                                                            0.0])


STATE_FIELDS = ("position_m", "velocity_mps", "orientation_wxyz", "angular_velocity_radps")
REFERENCE_FIELDS = ("position_m", "velocity_mps", "acceleration_mps2", "yaw_rad",
                    "yaw_rate_radps")


@pytest.mark.parametrize("bad", [math.nan, math.inf, -1e300])
@pytest.mark.parametrize("where", [("state", f) for f in STATE_FIELDS]
                         + [("reference", f) for f in REFERENCE_FIELDS])
def test_invalid_input_gives_finite_guarded_output_for_that_flight_only(where, bad) -> None:
    kind, name = where
    good = CascadedPIDController([PARAMS] * 3)
    faulty = CascadedPIDController([PARAMS] * 3)
    for k in range(3):
        state, ref = make_inputs(3, position=(0.05, -0.02, 0.9))
        expected = good.update(0.01 * k, state, ref)
        array = getattr(state if kind == "state" else ref, name)
        if array.ndim == 1:
            array[1] = bad
        else:
            array[1, 0] = bad
        out = faulty.update(0.01 * k, state, ref)
    for field in dataclasses.fields(out):
        value = getattr(out, field.name)
        assert np.all(np.isfinite(value)), field.name
        np.testing.assert_array_equal(value[[0, 2]], getattr(expected, field.name)[[0, 2]])
    assert out.guarded.tolist() == [False, True, False]
    if kind == "state":
        assert out.thrust_n[1] == pytest.approx(VEHICLE.hover_thrust_n)
        np.testing.assert_array_equal(out.torque_nm[1], 0.0)
        np.testing.assert_array_equal(faulty.integral[1], 0.0)


def test_inputs_of_the_wrong_batch_size_are_refused() -> None:
    """The compiled law indexes without bounds checks: a wrong shape is a ValueError."""
    state, ref = make_inputs(2)
    with pytest.raises(ValueError):
        CascadedPIDController([PARAMS] * 3).update(0.0, state, ref)
    state.orientation_wxyz = np.zeros((2, 3))
    with pytest.raises(ValueError):
        CascadedPIDController([PARAMS] * 2).update(0.0, state, ref)


def test_time_base_guards() -> None:
    """First call, a repeated or backwards stamp, a non-finite stamp: no integration; a stall
    integrates at most max_dt_s."""
    state, ref = make_inputs(1, reference=(0.0, 0.0, 1.1))
    c = CascadedPIDController([PARAMS])
    for t in (0.0, 0.0, -1.0, math.nan):
        c.update(t, state, ref)
        np.testing.assert_array_equal(c.integral, 0.0)
    c.update(0.01, state, ref)  # dt from the last finite stamp (−1 s): a stall
    stalled = c.integral.copy()
    d = CascadedPIDController([PARAMS])
    d.update(0.0, state, ref)
    d.update(PARAMS.max_dt_s, state, ref)
    np.testing.assert_allclose(stalled, d.integral)
    c.reset()
    np.testing.assert_array_equal(c.integral, 0.0)


def test_batch_gives_the_same_result_per_flight_as_alone() -> None:
    params = [PARAMS, dataclasses.replace(PARAMS, velocity_p=(4.0, 4.0, 8.0)),
              dataclasses.replace(PARAMS, vehicle=dataclasses.replace(VEHICLE, mass_kg=0.9))]
    plants = [CALM, dataclasses.replace(CALM, initial_position_m=(0.2, 0.0, 1.0)), CALM]
    traj = Hover((0.0, 0.3, 1.2), 0.3)
    together = fly(CascadedPIDController(params), plants, traj, 1.0)
    for i in range(3):
        alone = fly(CascadedPIDController([params[i]]), [plants[i]], traj, 1.0, seeds=[i])
        for key, value in alone.items():
            np.testing.assert_array_equal(value[:, 0], together[key][:, i])
