"""Truth plant (adaptive_smc.core.plant): sign conventions (ENU/FLU, Eq. (6)–(8)), ground and wall
effect, RK4 accuracy, external forces, crashes, determinism and batch independence."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from adaptive_smc.core.aerodynamics.ground_effect import GroundEffectParams, ground_effect_gain
from adaptive_smc.core.aerodynamics.turbulence import GustParams, TurbulenceParams
from adaptive_smc.core.aerodynamics.wall_effect import WallParams
from adaptive_smc.core.controllers.asmc import ControllerParams
from adaptive_smc.core.noise import CHUNK
from adaptive_smc.core.plant.rigid_body import OMEGA, QUAT, ROTOR, VEL
from adaptive_smc.core.plant.sensors import SensorParams
from adaptive_smc.core.plant.simulator import BatchPlant, PlantParams
from adaptive_smc.core.rotations import euler_zyx_to_quat, quat_to_matrix
from adaptive_smc.core.trajectories import PeriodicDip
from adaptive_smc.core.vehicle import GRAVITY_MPS2, VehicleParams
from adaptive_smc.sim.batch import FlightSpec, simulate_batch

VEHICLE = VehicleParams()
QUIET = PlantParams(ground_effect=GroundEffectParams(model="none"),
                    turbulence=TurbulenceParams(enabled=False),
                    wall=WallParams(enabled=False),
                    drag_nspm=(0.0, 0.0, 0.0),
                    sensor=SensorParams(position_noise_m=0.0, attitude_noise_rad=0.0,
                                        gyro_noise_radps=0.0))
"""Every disturbance off: the rigid body of Eq. (6)–(11) alone."""


def quiet(**changes) -> PlantParams:
    return dataclasses.replace(QUIET, **changes)


def plant_with(params: PlantParams | list[PlantParams], seeds: list[int] | None = None,
               euler: tuple[float, float, float] | None = None,
               rotor_n: np.ndarray | float | None = None) -> BatchPlant:
    """A plant, optionally re-posed at ``euler`` and with rotors (state and command) at
    ``rotor_n`` so no motor lag is involved."""
    plist = params if isinstance(params, list) else [params]
    plant = BatchPlant(plist, seeds or list(range(len(plist))))
    if euler is not None:
        plant.state[:, QUAT] = euler_zyx_to_quat(np.array(euler))
    if rotor_n is not None:
        rotors = np.broadcast_to(rotor_n, (plant.size, 4)).astype(float)
        plant.state[:, ROTOR] = rotors
        plant.set_rotor_command(rotors)
    plant.refresh_environment()  # re-evaluate after re-posing
    return plant


def mean_acceleration(plant: BatchPlant, duration_s: float) -> np.ndarray:
    """(B, 3) average acceleration over ``duration_s`` of open-loop flight."""
    v0 = plant.state[:, VEL].copy()
    steps = round(duration_s / plant.dt_s)
    for _ in range(steps):
        plant.step()
    return (plant.state[:, VEL] - v0) / (steps * plant.dt_s)


def test_level_hover_thrust_holds_altitude() -> None:
    plant = plant_with(QUIET, rotor_n=VEHICLE.hover_thrust_n / 4)
    np.testing.assert_allclose(mean_acceleration(plant, 0.5), 0.0, atol=1e-9)
    assert plant.state[0, 2] == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("euler,direction", [
    ((0.0, 0.2, 0.0), (1.0, 0.0)),      # +pitch (nose down in FLU) → +x
    ((0.2, 0.0, 0.0), (0.0, -1.0)),     # +roll → −y
    ((0.0, 0.2, math.pi / 2), (0.0, 1.0)),  # +pitch facing north (ψ = 90°) → +y
], ids=["pitch", "roll", "pitch-yaw90"])
def test_tilt_with_hover_compensating_thrust_accelerates_horizontally(
        euler: tuple[float, float, float], direction: tuple[float, float]) -> None:
    tilt = math.acos(math.cos(euler[0]) * math.cos(euler[1]))
    thrust = VEHICLE.hover_thrust_n / math.cos(tilt)
    acc = mean_acceleration(plant_with(QUIET, euler=euler, rotor_n=thrust / 4), 0.2)[0]
    expected = GRAVITY_MPS2 * math.tan(tilt) * np.array(direction)
    np.testing.assert_allclose(acc[:2], expected, atol=1e-6)
    assert acc[2] == pytest.approx(0.0, abs=1e-6)


def test_free_fall_with_zero_thrust() -> None:
    acc = mean_acceleration(plant_with(QUIET, rotor_n=0.0), 0.2)[0]
    np.testing.assert_allclose(acc, [0.0, 0.0, -GRAVITY_MPS2], atol=1e-9)


def gains(params: GroundEffectParams, heights_m: list[float]) -> np.ndarray:
    """The compiled ground-effect law of ``VEHICLE``'s rotors at each height."""
    return np.array([ground_effect_gain(params.model_index, h, VEHICLE.rotor_radius_m,
                                        VEHICLE.arm_length_m, params.body_coefficient,
                                        params.max_gain, params.min_height_m)
                     for h in heights_m])


@pytest.mark.parametrize("model,expected,tol", [("sanchez_cuevas", 1.21, 0.02),
                                                ("cheeseman_bennett", 1.026, 0.002)])
def test_ground_effect_gain_at_20cm(model: str, expected: float, tol: float) -> None:
    params = GroundEffectParams(model=model)
    gain = gains(params, [0.2])[0]
    assert gain == pytest.approx(expected, abs=tol)
    # The plant sees the same gain: the extra lift at hover thrust, as an acceleration.
    plant = plant_with(quiet(ground_effect=params, initial_position_m=(0.0, 0.0, 0.2)))
    assert plant.true_disturbance[0, 2] / GRAVITY_MPS2 + 1.0 == pytest.approx(gain, rel=1e-9)
    assert mean_acceleration(plant, 0.01)[0, 2] > 0.0


def test_ground_effect_fades_with_height() -> None:
    heights = [0.15, 0.2, 0.3, 0.5, 1.0, 3.0]
    for model in ("sanchez_cuevas", "cheeseman_bennett"):
        gain = gains(GroundEffectParams(model=model), heights)
        assert np.all(np.diff(gain) < 0.0), model
        assert gain[-1] == pytest.approx(1.0, abs=0.01)
    assert np.all(gains(GroundEffectParams(model="none"), heights) == 1.0)


def test_unknown_ground_effect_model_is_refused() -> None:
    with pytest.raises(ValueError, match=r"ground_effect\.model"):
        BatchPlant([quiet(ground_effect=GroundEffectParams(model="bogus"))], [0])


@pytest.mark.parametrize("point,normal", [((0.8, 0.0), (-1.0, 0.0)), ((0.0, -0.8), (0.0, 1.0))],
                         ids=["wall+x", "wall-y"])
def test_wall_suction_points_to_the_wall_and_grows_closer(
        point: tuple[float, float], normal: tuple[float, float]) -> None:
    wall = WallParams(enabled=True, point_m=point, normal=normal)
    toward = -np.array(normal)
    offsets = [-0.6, -0.4, -0.2, 0.0]  # along the wall direction: distance shrinks
    params = [quiet(wall=wall, initial_position_m=(*(toward * d), 1.0)) for d in offsets]
    plant = plant_with(params)
    pull = plant.true_disturbance[:, :2] @ toward
    assert np.all(pull > 0.0)
    assert np.all(np.diff(pull) > 0.0)
    sideways = plant.true_disturbance[:, :2] @ np.array([-toward[1], toward[0]])
    np.testing.assert_allclose(sideways, 0.0, atol=1e-12)
    assert np.all(mean_acceleration(plant, 0.05)[:, :2] @ toward > 0.0)


def test_rk4_torque_free_spin_conserves_angular_momentum() -> None:
    params = quiet(vehicle=VehicleParams(inertia_kgm2=(0.010, 0.014, 0.018)),
                   initial_position_m=(0.0, 0.0, 100.0))
    plant = plant_with(params, euler=(0.3, -0.2, 0.5), rotor_n=0.0)
    plant.state[:, OMEGA] = [2.0, 0.3, 1.0]  # near the stable major axis, but tumbling
    inertia = np.array(params.vehicle.inertia_kgm2)

    def momentum_world() -> np.ndarray:
        return quat_to_matrix(plant.state[0, QUAT]) @ (inertia * plant.state[0, OMEGA])

    start = momentum_world()
    for _ in range(round(1.0 / plant.dt_s)):
        plant.step()
    assert not plant.crashed[0]
    assert np.linalg.norm(momentum_world()) == pytest.approx(np.linalg.norm(start), rel=1e-6)
    np.testing.assert_allclose(momentum_world(), start, atol=1e-6 * np.linalg.norm(start))
    assert not np.allclose(plant.state[0, OMEGA], [2.0, 0.3, 1.0], atol=1e-3)  # it did tumble


def test_constant_force_appears_in_true_disturbance() -> None:
    force = (0.4, -0.2, 0.16)
    plant = plant_with(quiet(constant_force_world_n=force))
    expected = np.array(force) / VEHICLE.mass_kg
    np.testing.assert_allclose(plant.true_disturbance[0, :3], expected, atol=1e-12)
    np.testing.assert_allclose(plant.true_disturbance[0, 3:], 0.0, atol=1e-12)
    np.testing.assert_allclose(mean_acceleration(plant, 0.1)[0], expected, atol=1e-6)


def test_crash_flag_when_flying_into_the_ground() -> None:
    plant = plant_with(quiet(initial_position_m=(0.0, 0.0, 0.3)), rotor_n=0.0)
    for _ in range(round(0.15 / plant.dt_s)):
        plant.step()
    assert not plant.crashed[0]
    for _ in range(round(0.3 / plant.dt_s)):
        plant.step()
    assert plant.crashed[0]
    frozen = plant.state.copy()
    plant.step()
    np.testing.assert_array_equal(plant.state, frozen)
    np.testing.assert_array_equal(plant.state[0, VEL], 0.0)


def test_a_diverged_state_is_a_non_finite_crash_of_that_flight_only() -> None:
    plant = plant_with([QUIET, QUIET], rotor_n=VEHICLE.hover_thrust_n / 4)
    plant.state[0, OMEGA] = (np.inf, 0.0, 0.0)
    plant.step()
    assert plant.crashed.tolist() == [True, False]
    assert plant.crash_cause.tolist() == ["non-finite", ""]
    np.testing.assert_array_equal(plant.state[0, VEL], 0.0)
    assert np.all(np.isfinite(plant.state[1]))


def run_noisy(seeds: list[int], steps: int = 300) -> tuple[np.ndarray, np.ndarray]:
    """Open-loop flight with every random process on (turbulence, gusts, sensor noise)."""
    params = dataclasses.replace(PlantParams(), gusts=dataclasses.replace(
        PlantParams().gusts, enabled=True), initial_position_m=(0.0, 0.0, 0.3))
    plant = BatchPlant([params] * len(seeds), seeds)
    positions = []
    for k in range(steps):
        plant.step()
        if k % 5 == 0:
            positions.append(plant.measure().position_m)
    return plant.state.copy(), np.array(positions)


def test_same_seeds_give_bit_identical_states() -> None:
    state_a, odom_a = run_noisy([3, 4])
    state_b, odom_b = run_noisy([3, 4])
    np.testing.assert_array_equal(state_a, state_b)
    np.testing.assert_array_equal(odom_a, odom_b)
    state_c, _ = run_noisy([3, 9])
    assert np.array_equal(state_c[0], state_a[0])
    assert not np.array_equal(state_c[1], state_a[1])


def test_open_loop_flight_does_not_depend_on_its_batch() -> None:
    alone_state, alone_odom = run_noisy([5])
    batch_state, batch_odom = run_noisy([1, 2, 3, 4, 5])
    np.testing.assert_array_equal(batch_state[4], alone_state[0])
    np.testing.assert_array_equal(batch_odom[:, 4], alone_odom[:, 0])


@pytest.fixture(scope="module")
def closed_loop() -> dict[str, list]:
    """2 s closed-loop flights of the paper's case 3 setting (wall, turbulence, adaptive):
    seed 5 alone (B = 1: the simulator uses the array path even then), with seed 4 and with
    seeds 1..4."""
    plant = PlantParams(wall=WallParams(enabled=True), initial_position_m=(0.0, 0.0, 0.25))

    def fly(seeds: list[int]) -> list:
        specs = [FlightSpec(name=f"f{s}", case="c", seed=s, plant=plant,
                            controller=ControllerParams(adaptive=True), trajectory=PeriodicDip())
                 for s in seeds]
        return simulate_batch(specs, 2.0).records

    return {"alone": fly([5]), "pair": fly([4, 5]), "five": fly([1, 2, 3, 4, 5])}


def test_closed_loop_flight_does_not_depend_on_its_batch(closed_loop: dict[str, list]) -> None:
    five, pair, alone = closed_loop["five"][4], closed_loop["pair"][1], closed_loop["alone"][0]
    assert five.series.keys() == alone.series.keys()
    for key, series in five.series.items():
        np.testing.assert_array_equal(pair.series[key], series, err_msg=key)
        np.testing.assert_allclose(alone.series[key], series, rtol=1e-9, atol=1e-12,
                                   err_msg=key)
    assert not np.allclose(closed_loop["five"][0].series["position_m"], five.series["position_m"])


def test_closed_loop_flight_alone_is_bit_identical_to_batched(
        closed_loop: dict[str, list]) -> None:
    five, alone = closed_loop["five"][4], closed_loop["alone"][0]
    for key, series in alone.series.items():
        np.testing.assert_array_equal(five.series[key], series, err_msg=key)


def test_ground_height_shifts_the_ground_effect_once() -> None:
    """Regression: the ground plane's height was subtracted twice (simulator and law). A raised
    ground must give the gain of the same clearance over a ground at 0."""
    def truth_z(ground_m: float, z_m: float) -> float:
        params = PlantParams(ground_effect=GroundEffectParams(ground_height_m=ground_m),
                             turbulence=TurbulenceParams(enabled=False),
                             initial_position_m=(0.0, 0.0, z_m))
        return float(BatchPlant([params], [0]).true_disturbance[0, 2])

    assert truth_z(0.0, 0.25) > 1.0  # ≈ +15 % of the hover thrust, in m/s²
    assert truth_z(0.5, 0.75) == pytest.approx(truth_z(0.0, 0.25), rel=1e-12)


@pytest.mark.parametrize("runs", [[CHUNK + 188], [3, CHUNK - 3, 1, 250], [1] * 40 + [CHUNK]])
def test_many_steps_at_once_are_bit_identical_to_single_steps(runs: list[int]) -> None:
    """``step(n)`` (one kernel call per stretch of the noise chunks, as the headless loop takes
    the steps between two samples) equals ``n`` single steps exactly, across chunk refills
    (every ``CHUNK`` samples), in turbulence with a wall and ground effect, and with a changing
    command."""
    params = PlantParams(turbulence=TurbulenceParams(), gusts=GustParams(enabled=True),
                         wall=WallParams(enabled=True, point_m=(0.5, 0.0)))
    many, single = (BatchPlant([params, params], [3, 4]) for _ in range(2))
    for k, n in enumerate(runs):
        command = np.full((2, 4), 4.0 + 0.01 * k)
        many.set_rotor_command(command)
        single.set_rotor_command(command)
        many.step(n)
        for _ in range(n):
            single.step()
        assert many.steps == single.steps
        np.testing.assert_array_equal(many.state, single.state)
        np.testing.assert_array_equal(many.true_disturbance, single.true_disturbance)


@settings(max_examples=30, deadline=None)
@given(chunk=st.integers(1, 700), takes=st.lists(st.integers(1, 300), min_size=1, max_size=8))
def test_a_noise_stream_draws_the_same_series_whatever_its_chunk_size(chunk: int,
                                                                      takes: list[int]) -> None:
    """The chunk size is speed only: any chunking and any consumption pattern hand out the
    series that one draw of the whole length gives (what makes ``CHUNK`` free to change), and
    streams drawn together are each their own generator's series."""
    from adaptive_smc.core.noise import NormalStream, stream_rng

    stream = NormalStream([7, 8], {"gusts": 3, "turbulence": 2}, chunk=chunk)
    got = []
    for take in takes:
        while take > 0:
            run = min(take, stream.available())
            k = stream.consume(run)
            got.append(stream.buffer[:, k:k + run])
            take -= run
    series = np.concatenate(got, axis=1)
    for flight, seed in enumerate((7, 8)):  # each stream its own generator, side by side
        for name, columns in (("gusts", slice(0, 3)), ("turbulence", slice(3, 5))):
            whole = stream_rng(seed, name).standard_normal((series.shape[1], columns.stop
                                                            - columns.start))
            np.testing.assert_array_equal(series[flight, :, columns], whole)


def test_a_stream_switched_off_reads_zeros_and_leaves_the_others_unchanged() -> None:
    """A flight whose gusts are off draws no gust noise; its turbulence series and the other
    flight's streams are those of the stream with everything on."""
    from adaptive_smc.core.noise import NormalStream

    widths = {"turbulence": 6, "gusts": 3}
    every = NormalStream([1, 2], widths, chunk=16)
    some = NormalStream([1, 2], widths, chunk=16, active=np.array([[True, False], [True, True]]))
    for _ in range(40):  # across refills
        a, b = every.draw(), some.draw()
        np.testing.assert_array_equal(b[0, 6:], 0.0)
        np.testing.assert_array_equal(b[0, :6], a[0, :6])
        np.testing.assert_array_equal(b[1], a[1])


def test_a_new_plant_has_every_kernel_its_steps_and_samples_call() -> None:
    """``BatchPlant`` loads its kernels when built, with the argument layouts the physics steps
    and odometry samples then pass (a sample of the noise buffer is a strided view for more
    than one flight): the first samples and steps add no compiled signature (in a new process,
    so that no earlier test has loaded one)."""
    import subprocess
    import sys

    probe = ("from adaptive_smc.core.plant import sensors, simulator\n"
             "from adaptive_smc.core.plant.simulator import BatchPlant, PlantParams\n"
             "kernels = [sensors.measure_odometry, sensors.report_velocity, "
             "sensors.rotate_vectors, simulator.step_flights, simulator.hold_command]\n"
             "plant = BatchPlant([PlantParams()] * 3, [0, 1, 2])\n"
             "before = [len(k.signatures) for k in kernels]\n"
             "for _ in range(3):\n"
             "    plant.measure()\n"
             "    plant.set_rotor_command(plant.rotor_command_n)\n"
             "    plant.step(5)\n"
             "print([k.__name__ for k, n in zip(kernels, before) if len(k.signatures) != n])\n")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         timeout=300, check=True).stdout.strip()
    assert out == "[]", f"compiled at first use: {out}"


def test_a_noise_stream_refuses_to_hand_out_more_than_its_chunk_holds() -> None:
    from adaptive_smc.core.noise import NormalStream

    stream = NormalStream([1], {"turbulence": 6}, chunk=8)
    assert stream.available() == 8
    assert stream.consume(5) == 0 and stream.consume(3) == 5
    assert stream.available() == 8  # refilled
    with pytest.raises(ValueError, match="count 9 outside 1…8"):
        stream.consume(9)


def test_a_vehicle_standing_on_its_gear_does_not_slide_under_ground_turbulence() -> None:
    """The firmware-physics server found it: standing (motors off) with turbulence on, the
    vehicle crept ≈ 0.2 mm/s sideways — each step's horizontal force moved it before the
    contact zeroed its velocity — 9 mm over a SITL boot on the ground."""
    from adaptive_smc.core.plant.ground_contact import GroundContactParams

    gear = GroundContactParams(enabled=True)
    params = PlantParams(ground_contact=gear, initial_position_m=(0.0, 0.0, gear.gear_height_m),
                         turbulence=TurbulenceParams(enabled=True), physics_rate_hz=1200.0)
    plant = BatchPlant([params], [4])
    plant.state[:, ROTOR] = 0.0
    plant.set_rotor_command(np.zeros((1, 4)))
    plant.standing[:] = True
    plant.refresh_environment()
    start = plant.state[0, :3].copy()
    plant.step(6000)  # 5 s
    assert plant.standing[0] and not plant.crashed[0]
    np.testing.assert_array_equal(plant.state[0, :2], start[:2])
    assert plant.state[0, 2] == pytest.approx(gear.gear_height_m)
