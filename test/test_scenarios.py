"""What the controller comparison's scenarios are made of: the odometry dropout model, ground
contact on landing gear, crash causes, the new trajectories, and the scenario table itself."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from adaptive_smc.core.aerodynamics.ground_effect import GroundEffectParams
from adaptive_smc.core.aerodynamics.turbulence import TurbulenceParams
from adaptive_smc.core.aerodynamics.wall_effect import WallParams
from adaptive_smc.core.controllers.asmc import ControllerParams
from adaptive_smc.core.plant.ground_contact import GroundContactParams
from adaptive_smc.core.plant.rigid_body import QUAT, ROTOR, VEL
from adaptive_smc.core.plant.sensors import DropoutSchedule, SensorParams
from adaptive_smc.core.plant.simulator import BatchPlant, PlantParams
from adaptive_smc.core.rotations import quat_multiply
from adaptive_smc.core.trajectories import (
    AlongWall,
    Hover,
    Lissajous,
    PeriodicDip,
    Step,
    TakeoffLanding,
)
from adaptive_smc.core.vehicle import VehicleParams
from adaptive_smc.sim.batch import FlightSpec, simulate_batch
from adaptive_smc.sim.scenarios import (
    ADDED_LATENCY_S,
    DROPOUTS,
    MASS_FACTORS,
    WALL_GAPS_M,
    longest_outage_s,
    scenarios,
    wall_x_for_gap_m,
)

VEHICLE = VehicleParams()
QUIET = PlantParams(ground_effect=GroundEffectParams(model="none"),
                    turbulence=TurbulenceParams(enabled=False), drag_nspm=(0.0, 0.0, 0.0),
                    sensor=SensorParams(position_noise_m=0.0, attitude_noise_rad=0.0,
                                        gyro_noise_radps=0.0))
GEAR = GroundContactParams(enabled=True, gear_height_m=0.1)


# --------------------------------------------------------------------------- dropouts


def lost_series(params: SensorParams, n: int) -> np.ndarray:
    schedule = DropoutSchedule(params)
    return np.array([schedule.lost() for _ in range(n)])


def burst_lengths(lost: np.ndarray) -> np.ndarray:
    edges = np.diff(np.concatenate([[0], lost.astype(int), [0]]))
    return np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)


@pytest.mark.parametrize(("rate_hz", "mean_s"), [(2.0, 0.05), (1.0, 0.1), (5.0, 0.02)])
def test_dropout_fraction_and_burst_length_match_the_parameters(rate_hz: float,
                                                                mean_s: float) -> None:
    params = SensorParams(dropout_rate_hz=rate_hz, dropout_mean_s=mean_s, dropout_seed=3)
    lost = lost_series(params, 200_000)  # 2000 s at 100 Hz
    expected = DropoutSchedule(params).lost_fraction
    assert expected == pytest.approx(rate_hz * mean_s / (1 + rate_hz * mean_s), rel=0.06)
    assert lost.mean() == pytest.approx(expected, rel=0.1)
    assert burst_lengths(lost).mean() / params.rate_hz == pytest.approx(mean_s, rel=0.1)


def test_dropouts_are_off_by_default_and_the_first_sample_always_arrives() -> None:
    assert not lost_series(SensorParams(), 1000).any()
    always = SensorParams(dropout_rate_hz=1000.0, dropout_mean_s=10.0)  # lost ~ all the time
    lost = lost_series(always, 100)
    assert not lost[0] and lost[1:].all()


def test_dropout_schedule_depends_on_its_seed_only() -> None:
    params = SensorParams(dropout_rate_hz=2.0, dropout_mean_s=0.05, dropout_seed=1)
    a, b = lost_series(params, 5000), lost_series(params, 5000)
    c = lost_series(dataclasses.replace(params, dropout_seed=2), 5000)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_longest_outage_is_the_longest_lost_run() -> None:
    params = SensorParams(dropout_rate_hz=1.0, dropout_mean_s=0.1, dropout_seed=4)
    lost = lost_series(params, 3000)
    assert longest_outage_s(params, 30.0) == burst_lengths(lost).max() / params.rate_hz


def hover_flight(sensor: SensorParams, seed: int = 0, name: str = "f") -> FlightSpec:
    plant = dataclasses.replace(PlantParams(), sensor=sensor, initial_position_m=(0, 0, 1.0))
    return FlightSpec(name, "dropouts", seed, plant, ControllerParams(formulation="cascaded"),
                      Hover())


def test_lost_samples_get_no_controller_step_and_the_command_is_held() -> None:
    sensor = SensorParams(dropout_rate_hz=3.0, dropout_mean_s=0.05, dropout_seed=7)
    record = simulate_batch([hover_flight(sensor)], 3.0).records[0]
    lost = lost_series(sensor, len(record))
    assert 0.05 < lost.mean() < 0.3
    wrench = np.concatenate([record.series["force_body_n"], record.series["torque_body_nm"],
                             record.series["sliding_surface"]], axis=1)
    held = np.all(wrench[1:] == wrench[:-1], axis=1)
    np.testing.assert_array_equal(held, lost[1:])  # a new command exactly when one arrived
    assert record.meta["odometry_lost_fraction"] == pytest.approx(lost.mean())


def test_a_batch_shares_one_dropout_schedule() -> None:
    sensor = SensorParams(dropout_rate_hz=2.0, dropout_mean_s=0.05)
    other = dataclasses.replace(sensor, dropout_seed=1)
    with pytest.raises(ValueError, match="dropout"):
        simulate_batch([hover_flight(sensor), hover_flight(other)], 0.1)


# --------------------------------------------------------------------------- ground contact


def plant_at(z_m: float, rotor_n: float, vz_mps: float = 0.0, contact=GEAR) -> BatchPlant:
    plant = BatchPlant([dataclasses.replace(QUIET, ground_contact=contact,
                                            initial_position_m=(0.0, 0.0, z_m))], [0])
    plant.state[:, VEL] = (0.0, 0.0, vz_mps)
    plant.state[:, ROTOR] = rotor_n
    plant.set_rotor_command(np.full((1, 4), rotor_n))
    return plant


def run(plant: BatchPlant, duration_s: float) -> BatchPlant:
    for _ in range(round(duration_s / plant.dt_s)):
        plant.step()
    return plant


def test_vehicle_stands_on_its_gear_without_crashing() -> None:
    plant = run(plant_at(0.1, rotor_n=0.5), 1.0)
    assert plant.standing[0] and not plant.crashed[0]
    assert plant.state[0, 2] == pytest.approx(0.1)
    np.testing.assert_allclose(plant.state[0, VEL], 0.0)


def test_gentle_touchdown_stands_and_a_fall_is_a_hard_landing() -> None:
    gentle = run(plant_at(0.15, rotor_n=0.9 * VEHICLE.hover_thrust_n / 4, vz_mps=-0.5), 0.5)
    assert gentle.standing[0] and not gentle.crashed[0]
    fall = run(plant_at(1.0, rotor_n=0.0), 1.0)  # ≈ 4 m/s at the ground
    assert fall.crashed[0] and fall.crash_cause[0] == "ground"


def test_tilted_touchdown_is_a_crash() -> None:
    plant = plant_at(0.12, rotor_n=0.5, vz_mps=-0.2)
    plant.state[0, QUAT] = (np.cos(0.35), np.sin(0.35), 0.0, 0.0)  # 0.7 rad of roll
    run(plant, 0.2)
    assert plant.crashed[0] and plant.crash_cause[0] == "ground"


def test_standing_vehicle_lifts_off_when_thrust_exceeds_weight() -> None:
    plant = run(plant_at(0.1, rotor_n=0.5), 0.2)
    plant.set_rotor_command(np.full((1, 4), 1.2 * VEHICLE.hover_thrust_n / 4))
    run(plant, 1.0)
    assert not plant.standing[0] and plant.state[0, 2] > 0.3


def test_standing_keeps_the_heading_and_levels_the_vehicle() -> None:
    plant = plant_at(0.11, rotor_n=0.5)
    yaw, roll = 0.8, 0.1
    qz = np.array([np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)])
    qx = np.array([np.cos(roll / 2), np.sin(roll / 2), 0, 0])
    plant.state[0, QUAT] = quat_multiply(qz, qx)
    run(plant, 0.3)
    np.testing.assert_allclose(plant.state[0, QUAT], qz, atol=1e-12)


def test_without_gear_any_ground_contact_is_a_ground_crash() -> None:
    plant = run(plant_at(0.1, rotor_n=0.5, contact=GroundContactParams()), 0.5)
    assert plant.crashed[0] and plant.crash_cause[0] == "ground" and not plant.standing[0]


def test_crash_into_the_wall_names_the_wall() -> None:
    wall = WallParams(enabled=True, point_m=(0.5, 0.0), normal=(-1.0, 0.0))
    params = dataclasses.replace(QUIET, wall=wall, initial_position_m=(0.0, 0.0, 1.0),
                                 constant_force_world_n=(2.0, 0.0, 0.0))
    plant = BatchPlant([params], [0])
    run(plant, 1.5)
    assert plant.crashed[0] and plant.crash_cause[0] == "wall"
    assert plant.state[0, 0] + VEHICLE.arm_length_m > 0.5 - VEHICLE.rotor_radius_m


# --------------------------------------------------------------------------- trajectories


TRAJECTORIES = [PeriodicDip(), Hover(), Step(), Lissajous(), TakeoffLanding(), AlongWall(),
                AlongWall(wall_point_m=(0.0, 2.0), wall_normal=(0.0, -1.0))]


@pytest.mark.parametrize("trajectory", TRAJECTORIES, ids=lambda t: type(t).__name__)
def test_velocity_and_acceleration_are_the_derivatives(trajectory) -> None:
    t = np.linspace(0.0, 40.0, 40001)
    track = trajectory.sample(t)
    dt = t[1] - t[0]
    np.testing.assert_allclose(np.gradient(track.position_m, dt, axis=0)[1:-1],
                               track.velocity_mps[1:-1], atol=2e-3)
    np.testing.assert_allclose(np.gradient(track.velocity_mps, dt, axis=0)[1:-1],
                               track.acceleration_mps2[1:-1], atol=2e-2)


def test_takeoff_landing_phases() -> None:
    ref = TakeoffLanding()
    t = np.array([0.0, ref.start_s, ref.start_s + ref.climb_s + 1.0, ref.touchdown_s,
                  ref.touchdown_s + 3.0])
    z = ref.sample(t).position_m[:, 2]
    np.testing.assert_allclose(z, [ref.ground_z_m, ref.ground_z_m, ref.hover_z_m,
                                   ref.ground_z_m, ref.ground_z_m], atol=1e-12)
    assert np.all(ref.sample(t).velocity_mps[[0, 3, 4]] == 0.0)


def test_along_wall_stays_in_its_distance_band_and_moves_along_the_wall() -> None:
    ref = AlongWall(wall_point_m=(0.0, 2.0), wall_normal=(0.0, -1.0))
    p = ref.sample(np.linspace(0.0, 40.0, 4001)).position_m
    distance = 2.0 - p[:, 1]  # wall y = 2, free space at y < 2
    assert distance.min() == pytest.approx(ref.distance_m - ref.distance_amplitude_m, abs=1e-3)
    assert distance.max() == pytest.approx(ref.distance_m + ref.distance_amplitude_m, abs=1e-3)
    assert np.ptp(p[:, 0]) == pytest.approx(2 * ref.along_amplitude_m, abs=1e-3)  # along x
    assert p[:, 2].min() == pytest.approx(ref.height_m - ref.height_amplitude_m, abs=1e-3)


# --------------------------------------------------------------------------- the scenarios


def test_every_scenario_starts_at_its_reference_and_names_are_unique() -> None:
    table = scenarios()
    assert len(table) >= 14 and all(name == s.name for name, s in table.items())
    for scenario in table.values():
        start = scenario.trajectory.sample(np.zeros(1)).position_m[0]
        np.testing.assert_allclose(scenario.plant.initial_position_m, start, atol=1e-12,
                                   err_msg=scenario.name)


def test_wall_sweep_gaps_masses_and_sensing() -> None:
    table = scenarios()
    for gap in WALL_GAPS_M:
        s = table[f"wall-hover-{gap:.2f}"]
        tip_x = s.plant.initial_position_m[0] + VEHICLE.arm_length_m + VEHICLE.rotor_radius_m
        assert s.plant.wall.point_m[0] - tip_x == pytest.approx(gap)
        assert s.plant.wall.point_m[0] == wall_x_for_gap_m(gap, s.plant)
    nominal = table["wall-dip"].plant
    for factor in MASS_FACTORS:
        s = table[f"mass-{factor:.1f}"]
        assert s.plant.vehicle.mass_kg == pytest.approx(factor * nominal.vehicle.mass_kg)
        assert s.plant.wall == nominal.wall and s.trajectory == table["wall-dip"].trajectory
    assert table["vicon-latency"].plant.sensor.delay_s == pytest.approx(
        nominal.sensor.delay_s + ADDED_LATENCY_S)
    for name, (rate_hz, mean_s) in DROPOUTS.items():
        sensor = table[name].plant.sensor
        assert (sensor.dropout_rate_hz, sensor.dropout_mean_s) == (rate_hz, mean_s)
    landing = table["takeoff-landing"]
    assert landing.plant.ground_contact.enabled
    assert landing.duration_s > landing.trajectory.touchdown_s


def test_hover_sweep_wall_model_saturates_below_its_min_distance() -> None:
    """At a 0.15-m tip gap the hub is closer than the wall model's min_distance: the model is
    evaluated at that distance (as documented in the scenarios module)."""
    s = scenarios()["wall-hover-0.15"]
    hub = s.plant.wall.point_m[0] - (s.plant.initial_position_m[0] + VEHICLE.arm_length_m)
    assert hub < s.plant.wall.min_distance_m

