"""The ASMC (adaptive_smc.core.controllers.asmc) against the paper's equations and the brief's
corrections (§4): the 6×6 G(x) inverse, graceful handling of extreme inputs alone (B = 1) and
in a batch (B > 1), the tilt reference (fix 2) and closed-loop convergence, the boundary
layer, and the adaptation switch."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from adaptive_smc.core.aerodynamics.ground_effect import GroundEffectParams
from adaptive_smc.core.aerodynamics.turbulence import TurbulenceParams
from adaptive_smc.core.controllers.asmc import (
    FORMULATIONS,
    AdaptiveSlidingModeController,
    ControllerParams,
    tilt_reference,
)
from adaptive_smc.core.controllers.interface import ControlOutput, ReferenceSample, VehicleState
from adaptive_smc.core.plant.sensors import SensorParams
from adaptive_smc.core.plant.simulator import PlantParams
from adaptive_smc.core.rotations import euler_zyx_to_quat
from adaptive_smc.core.trajectories import Hover
from adaptive_smc.core.vehicle import GRAVITY_MPS2, allocate
from adaptive_smc.sim.batch import FlightSpec, simulate_batch

PARAMS = ControllerParams()
VEHICLE = PARAMS.vehicle
U1_MAX = 4.0 * VEHICLE.rotor_thrust_max_n / VEHICLE.mass_kg
STATE_FIELDS = ("position_m", "velocity_mps", "orientation_wxyz", "angular_velocity_radps")
REFERENCE_FIELDS = ("position_m", "velocity_mps", "acceleration_mps2", "yaw_rad",
                    "yaw_rate_radps")
HOVER_POINT = (0.0, 0.0, 1.0)


# --- helpers ---------------------------------------------------------------------------------

def make_controller(formulation: str = "paper", b: int = 1, **changes) -> \
        AdaptiveSlidingModeController:
    params = dataclasses.replace(PARAMS, formulation=formulation, **changes)
    return AdaptiveSlidingModeController([params] * b)


def make_state(position, velocity, euler, omega) -> VehicleState:
    """Batched state from (B, 3) rows (or single rows); attitude as ZYX Euler angles."""
    def rows(a) -> np.ndarray:
        return np.atleast_2d(np.asarray(a, dtype=float)).copy()
    return VehicleState(rows(position), rows(velocity), euler_zyx_to_quat(rows(euler)),
                        rows(omega))


def make_reference(b: int = 1, position=HOVER_POINT, velocity=(0.0, 0.0, 0.0),
                   acceleration=(0.0, 0.0, 0.0), yaw: float = 0.0,
                   yaw_rate: float = 0.0) -> ReferenceSample:
    def tile(v) -> np.ndarray:
        return np.tile(np.asarray(v, dtype=float), (b, 1))
    return ReferenceSample(tile(position), tile(velocity), tile(acceleration),
                           np.full(b, float(yaw)), np.full(b, float(yaw_rate)))


def hover_state(b: int = 1, offset: dict[str, tuple[int, float]] | None = None) -> VehicleState:
    """At rest at HOVER_POINT, level; ``offset`` = {field: (component, delta)}."""
    state = make_state(np.tile(HOVER_POINT, (b, 1)), np.zeros((b, 3)), np.zeros((b, 3)),
                       np.zeros((b, 3)))
    euler = np.zeros((b, 3))
    for name, (i, delta) in (offset or {}).items():
        if name == "euler":
            euler[:, i] += delta
        else:
            getattr(state, name)[:, i] += delta
    state.orientation_wxyz = euler_zyx_to_quat(euler)
    return state


def row(sample, i: int, fields: tuple[str, ...]):
    """Row ``i`` of a batched VehicleState/ReferenceSample, as a batch of one."""
    return type(sample)(*(getattr(sample, f)[i:i + 1].copy() for f in fields))


def two_steps(controller: AdaptiveSlidingModeController, state: VehicleState,
              reference: ReferenceSample) -> ControlOutput:
    """Two updates 10 ms apart (the second one adapts), the second's output."""
    controller.update(0.0, state, reference)
    return controller.update(0.01, state, reference)


def output_arrays(out: ControlOutput) -> dict[str, np.ndarray]:
    return {k: np.asarray(v, dtype=float) for k, v in dataclasses.asdict(out).items()}


def assert_all_finite(out: ControlOutput) -> None:
    for name, value in output_arrays(out).items():
        assert np.all(np.isfinite(value)), f"ControlOutput.{name} not finite: {value}"


def euler_rates(euler: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """ZYX Euler rates: ω = W(φ, θ) η̇ solved for η̇ (independent of the package)."""
    phi, theta = euler[0], euler[1]
    w = np.array([[1.0, 0.0, -math.sin(theta)],
                  [0.0, math.cos(phi), math.sin(phi) * math.cos(theta)],
                  [0.0, -math.sin(phi), math.cos(phi) * math.cos(theta)]])
    return np.linalg.solve(w, omega)


def paper_G(euler: np.ndarray) -> np.ndarray:
    """The augmented 6×6 G = [g(x), g_s] of Eq. (12)–(14), from Eq. (6)–(11)."""
    phi, theta, psi = euler
    cf, sf, ct, s_t, cp, sp = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                               math.cos(psi), math.sin(psi))
    l = VEHICLE.arm_length_m
    G = np.zeros((6, 6))
    G[:3, 0] = [cf * s_t * cp + sf * sp, cf * s_t * sp - sf * cp, cf * ct]  # Eq. (6)–(8)
    G[3, 1] = l                                                              # Eq. (9)
    G[4, 2] = l                                                              # Eq. (10)
    G[5, 3] = 1.0                                                            # Eq. (11)
    G[0, 4] = G[1, 5] = 1.0                                                  # g_s, Eq. (14)
    return G


def sat(x: np.ndarray) -> np.ndarray:
    return np.clip(x, -1.0, 1.0)


def corrected_eq23_rhs(e: np.ndarray, de: np.ndarray, accel_ref: np.ndarray,
                       estimate: np.ndarray) -> np.ndarray:
    """w = −f − Δ̂ + ẍ_r − K ė − C1 S − C2 sat(S/Φ) of the corrected Eq. (23), f = −g e_z."""
    K, C1, C2, Phi = (np.array(v) for v in (PARAMS.surface_slope, PARAMS.reaching_gain,
                                            PARAMS.switching_gain, PARAMS.boundary_layer))
    S = de + K * e
    w = -estimate + accel_ref - K * de - C1 * S - C2 * sat(S / Phi)
    w[2] += GRAVITY_MPS2
    return w


def applied_U(out: ControlOutput) -> np.ndarray:
    """U = [u1..u6] the controller applied, from Eq. (5): T = m u1, τ_x = J_x l u2, ..."""
    jx, jy, jz = VEHICLE.inertia_kgm2
    l = VEHICLE.arm_length_m
    tau = out.torque_nm[0]
    return np.array([out.thrust_n[0] / VEHICLE.mass_kg, tau[0] / (jx * l), tau[1] / (jy * l),
                     tau[2] / jz, *out.slack[0]])


# --- (a) G(x) and its inverse ----------------------------------------------------------------

small = st.floats(-0.5, 0.5)
vec3 = st.tuples(small, small, small)


@settings(max_examples=80, deadline=None)
@given(euler=st.tuples(st.floats(-1.2, 1.2), st.floats(-1.2, 1.2), st.floats(-3.1, 3.1))
       .filter(lambda a: math.cos(a[0]) * math.cos(a[1]) > 0.3),
       error=vec3, velocity=vec3, omega=vec3, accel_xy=st.tuples(small, small),
       u1_target=st.floats(1.0, 20.0), yaw_ref=st.floats(-0.3, 0.3), yaw_rate=small,
       weights_seed=st.integers(0, 2**16))
def test_paper_inverse_equals_numpy_inverse_of_G(euler, error, velocity, omega, accel_xy,
                                                 u1_target, yaw_ref, yaw_rate,
                                                 weights_seed) -> None:
    euler, omega = np.array(euler), np.array(omega)
    position = np.array(HOVER_POINT) + np.array(error)
    state = make_state(position, velocity, euler, omega)
    controller = make_controller("paper")
    rng = np.random.default_rng(weights_seed)
    controller.weights = rng.normal(scale=0.5, size=controller.weights.shape)
    # Δ̂ depends on the state and the weights only (t stays 0: no adaptation step).
    estimate = controller.update(0.0, state, make_reference()).disturbance_estimate[0]
    # Choose ẍ_r,z so that u1 lands inside the thrust limits (no clipping) at this attitude:
    # w_z = u1 cφcθ.
    K, C1, C2, Phi = (np.array(v)[2] for v in (PARAMS.surface_slope, PARAMS.reaching_gain,
                                               PARAMS.switching_gain, PARAMS.boundary_layer))
    s_z = velocity[2] + K * error[2]
    accel_z = (u1_target * math.cos(euler[0]) * math.cos(euler[1]) - GRAVITY_MPS2
               + K * velocity[2] + C1 * s_z + C2 * float(sat(s_z / Phi)) + estimate[2])
    accel_ref = np.array([*accel_xy, accel_z])
    reference = make_reference(position=HOVER_POINT, acceleration=accel_ref,
                               yaw=yaw_ref, yaw_rate=yaw_rate)
    out = controller.update(0.0, state, reference)

    euler_ref = out.euler_reference_rad[0]
    e_att = euler - euler_ref
    e_att[2] = (e_att[2] + math.pi) % (2 * math.pi) - math.pi
    de_att = euler_rates(euler, omega) - np.array([0.0, 0.0, yaw_rate])
    e = np.concatenate([error, e_att])
    de = np.concatenate([velocity, de_att])
    np.testing.assert_array_equal(out.disturbance_estimate[0], estimate)
    w = corrected_eq23_rhs(e, de, np.concatenate([accel_ref, np.zeros(3)]), estimate)
    U = np.linalg.inv(paper_G(euler)) @ w
    assert U[0] == pytest.approx(u1_target, rel=1e-9)
    np.testing.assert_allclose(applied_U(out), U, rtol=1e-7, atol=1e-7)
    assert not out.guarded[0]


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_rotor_thrusts_are_the_allocation_of_the_wrench(formulation: str) -> None:
    rng = np.random.default_rng(11)
    b = 16
    state = make_state(rng.normal(0, 0.3, (b, 3)) + HOVER_POINT, rng.normal(0, 1.0, (b, 3)),
                       rng.normal(0, 0.4, (b, 3)), rng.normal(0, 2.0, (b, 3)))
    level = hover_state(1)
    for name in STATE_FIELDS:  # row 0: at rest on the reference (no rotor saturates)
        getattr(state, name)[0] = getattr(level, name)[0]
    out = make_controller(formulation, b).update(0.0, state, make_reference(b))
    expected = allocate(VEHICLE, out.thrust_n, out.torque_nm)
    np.testing.assert_allclose(out.rotor_thrust_n, expected.rotor_thrust_n, atol=1e-12)
    np.testing.assert_array_equal(out.saturated, expected.saturated)
    assert out.saturated.any() and not out.saturated.all()  # the sample exercises both


# --- (b) graceful handling, alone (B = 1) and in a batch (B > 1) -----------------------------

finite_big = st.floats(-1e6, 1e6)
NON_FINITE = (math.nan, math.inf, -math.inf)
extreme_state = st.fixed_dictionaries({
    "position": st.tuples(finite_big, finite_big, finite_big),
    "velocity": st.tuples(finite_big, finite_big, finite_big),
    # roll over the full circle (upside-down included), pitch up to ±89°
    "euler": st.tuples(st.floats(-math.pi, math.pi), st.floats(-math.radians(89), math.radians(89)),
                       st.floats(-math.pi, math.pi)),
    "omega": st.tuples(finite_big, finite_big, finite_big),
    # optionally one non-finite entry: (field, component, value)
    "poison": st.one_of(st.none(), st.tuples(st.sampled_from(STATE_FIELDS), st.integers(0, 2),
                                             st.sampled_from(NON_FINITE))),
})


def batch_of(states: list[dict]) -> VehicleState:
    state = make_state([s["position"] for s in states], [s["velocity"] for s in states],
                       [s["euler"] for s in states], [s["omega"] for s in states])
    for i, s in enumerate(states):
        if s["poison"] is not None:
            name, component, value = s["poison"]
            getattr(state, name)[i, component] = value
    return state


@pytest.mark.parametrize("formulation", FORMULATIONS)
@settings(max_examples=40, deadline=None)
@given(states=st.lists(extreme_state, min_size=2, max_size=6))
def test_extreme_states_give_finite_outputs_alone_and_in_a_batch(formulation: str,
                                                          states: list[dict]) -> None:
    b = len(states)
    state = batch_of(states)
    reference = make_reference(b, yaw=0.3, yaw_rate=0.1)
    batch_controller = make_controller(formulation, b)
    batch_out = two_steps(batch_controller, state, reference)
    assert_all_finite(batch_out)
    assert np.all(np.isfinite(batch_controller.weights))
    batch_arrays = output_arrays(batch_out)
    for i, s in enumerate(states):
        single = make_controller(formulation, 1)
        out = two_steps(single, row(state, i, STATE_FIELDS), row(reference, i, REFERENCE_FIELDS))
        assert_all_finite(out)
        assert np.all(np.isfinite(single.weights))
        if s["poison"] is not None:
            assert out.guarded[0] and batch_out.guarded[i], s["poison"]
        for name, value in output_arrays(out).items():
            np.testing.assert_allclose(value[0], batch_arrays[name][i], rtol=1e-9, atol=1e-9,
                                       err_msg=f"{name}, row {i}")
        np.testing.assert_allclose(single.weights[0], batch_controller.weights[i], rtol=1e-9,
                                   atol=1e-9)


@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("b", [1, 3])
def test_non_finite_state_rows_are_guarded_without_touching_other_rows(formulation: str,
                                                                       b: int) -> None:
    state = hover_state(b, {"position_m": (0, 0.1)})
    state.velocity_mps[0, 1] = math.nan
    controller = make_controller(formulation, b)
    out = two_steps(controller, state, make_reference(b))
    assert_all_finite(out)
    assert out.guarded.tolist() == [True] + [False] * (b - 1)
    np.testing.assert_array_equal(controller.weights[0], 0.0)  # no learning from NaN
    if b > 1:
        assert np.any(controller.weights[1:] != 0.0)


@pytest.mark.parametrize("b", [1, 3])
def test_paper_guard_flags_low_tilt_cosine(b: int) -> None:
    """cos φ cos θ below min_tilt_cos (0.2) sets guarded; 0.3 does not."""
    tilts = {math.acos(0.15): True, math.acos(0.3): False, math.pi: True}
    for roll, guarded in tilts.items():
        out = make_controller("paper", b).update(0.0, hover_state(b, {"euler": (0, roll)}),
                                                 make_reference(b))
        assert_all_finite(out)
        assert out.guarded.tolist() == [guarded] * b, roll
        assert out.thrust_n[0] <= 4 * VEHICLE.rotor_thrust_max_n


@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("b", [1, 3])
@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_non_finite_reference_gives_finite_guarded_outputs(formulation: str, b: int) -> None:
    for name in REFERENCE_FIELDS:
        for value in NON_FINITE:
            reference = make_reference(b)
            field = getattr(reference, name)
            if field.ndim == 2:
                field[0, 0] = value
            else:
                field[0] = value
            controller = make_controller(formulation, b)
            out = two_steps(controller, hover_state(b), reference)
            assert_all_finite(out)
            assert np.all(np.isfinite(controller.weights))
            assert out.guarded[0], (name, value)


@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("b", [1, 3])
@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_overflow_scale_finite_states_give_finite_outputs(formulation: str, b: int) -> None:
    for magnitude in (1e200, 1e308):
        state = make_state(np.tile(HOVER_POINT, (b, 1)), np.full((b, 3), magnitude),
                           np.tile([0.1, 0.2, 0.3], (b, 1)), np.full((b, 3), magnitude))
        assert_all_finite(two_steps(make_controller(formulation, b), state, make_reference(b)))


# --- (c) fix 2: the tilt reference -----------------------------------------------------------

def test_positive_x_error_gives_negative_pitch_reference() -> None:
    """x > x_r: desired a_x < 0, so θ_r < 0 at ψ = 0 (the printed Eq. (17) has θ_r > 0)."""
    out = make_controller("paper").update(0.0, hover_state(1, {"position_m": (0, 0.2)}),
                                          make_reference())
    phi_r, theta_r, _ = out.euler_reference_rad[0]
    assert theta_r < 0.0
    assert phi_r == pytest.approx(0.0, abs=1e-12)
    phi_r, theta_r = tilt_reference(-1.0, 0.0, 0.0, 0.5)
    assert theta_r < 0.0 and phi_r == pytest.approx(0.0, abs=1e-15)


def paper_horizontal_accel(phi: float, theta: float, psi: float) -> np.ndarray:
    """Eq. (6)–(7) with u1 = g/(cφcθ) (hover-compensating thrust)."""
    u1 = GRAVITY_MPS2 / (math.cos(phi) * math.cos(theta))
    return u1 * np.array([math.cos(phi) * math.sin(theta) * math.cos(psi)
                          + math.sin(phi) * math.sin(psi),
                          math.cos(phi) * math.sin(theta) * math.sin(psi)
                          - math.sin(phi) * math.cos(psi)])


@pytest.mark.parametrize("yaw_deg", [0.0, 90.0, 180.0, -90.0, 30.0])
def test_tilt_reference_inverts_small_angle_dynamics(yaw_deg: float) -> None:
    psi = math.radians(yaw_deg)
    M = np.array([[math.cos(psi), math.sin(psi)], [math.sin(psi), -math.cos(psi)]])
    for a in ([0.3, 0.0], [0.0, -0.2], [-0.15, 0.25]):
        phi_r, theta_r = tilt_reference(a[0], a[1], psi, 0.5)
        np.testing.assert_allclose(GRAVITY_MPS2 * M @ [theta_r, phi_r], a, atol=1e-12)
        # and the full Eq. (6)–(7) agree to first order in the tilt
        np.testing.assert_allclose(paper_horizontal_accel(phi_r, theta_r, psi), a, rtol=0.02,
                                   atol=2e-3)


def test_tilt_reference_clips() -> None:
    phi_r, theta_r = tilt_reference(100.0, -100.0, 0.0, 0.4)
    assert (phi_r, theta_r) == (0.4, 0.4)
    assert tilt_reference(-100.0, 100.0, 0.0, 0.4) == (-0.4, -0.4)


CLOSED_LOOP_YAWS = (0.0, math.pi / 2, math.pi, -math.pi / 2)


@pytest.fixture(scope="module", params=FORMULATIONS)
def offset_hover_flights(request) -> tuple[str, list]:
    """10 s, disturbances and noise off, starting 0.3 m off in x and y, one flight per yaw."""
    quiet = PlantParams(ground_effect=GroundEffectParams(model="none"),
                        turbulence=TurbulenceParams(enabled=False),
                        sensor=SensorParams(position_noise_m=0.0, attitude_noise_rad=0.0,
                                            gyro_noise_radps=0.0),
                        initial_position_m=(0.3, 0.3, 1.0))
    specs = [FlightSpec(name=f"yaw{math.degrees(yaw):.0f}", case="offset", seed=0,
                        plant=dataclasses.replace(quiet, initial_yaw_rad=yaw),
                        controller=dataclasses.replace(PARAMS, formulation=request.param),
                        trajectory=Hover(position_m=HOVER_POINT, yaw_rad=yaw))
             for yaw in CLOSED_LOOP_YAWS]
    result = simulate_batch(specs, 10.0)
    assert not result.crashed.any()
    return request.param, result.records


def test_closed_loop_converges_from_offset_at_every_yaw(offset_hover_flights) -> None:
    formulation, records = offset_hover_flights
    for record in records:
        error = np.linalg.norm(record.series["position_m"] - record.series["reference_position_m"],
                               axis=1)
        assert error[0] == pytest.approx(0.3 * math.sqrt(2), abs=1e-3)
        assert np.max(error[-50:]) < 0.02, (formulation, record.name, error[-1])
        assert np.max(error) < 0.6, (formulation, record.name)  # no excursion on the way


# --- (d) the boundary layer ------------------------------------------------------------------

CROSSINGS = [("position_m", 2, "thrust_n", None),   # z error → collective thrust
             ("euler", 0, "torque_nm", 0),          # roll error → roll torque
             ("euler", 1, "torque_nm", 1),          # pitch error → pitch torque
             ("euler", 2, "torque_nm", 2)]          # yaw error → yaw torque


@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("name,component,output,index", CROSSINGS,
                         ids=["z-thrust", "roll", "pitch", "yaw"])
def test_command_is_continuous_across_the_sliding_surface(formulation: str, name: str,
                                                          component: int, output: str,
                                                          index: int | None) -> None:
    def command(delta: float) -> tuple[float, float]:
        out = make_controller(formulation).update(
            0.0, hover_state(1, {name: (component, delta)}), make_reference())
        value = getattr(out, output)[0]
        surface_row = 2 if name == "position_m" else 3 + component
        return float(value if index is None else value[index]), \
            float(out.sliding_surface[0, surface_row])

    below, s_below = command(-1e-6)
    above, s_above = command(+1e-6)
    assert s_below < 0.0 < s_above  # S changed sign
    assert below != above
    assert abs(above - below) < 1e-3  # sign(S) would jump by 2 C2 (× m or J): ≥ 0.01


# --- (e) adaptation switch and reset ---------------------------------------------------------

def random_flight_states(n: int, seed: int = 5) -> list[VehicleState]:
    rng = np.random.default_rng(seed)
    return [make_state(rng.normal(0, 0.2, 3) + HOVER_POINT, rng.normal(0, 0.5, 3),
                       rng.normal(0, 0.2, 3), rng.normal(0, 1.0, 3)) for _ in range(n)]


def fly_states(controller: AdaptiveSlidingModeController, states: list[VehicleState]) -> None:
    for k, state in enumerate(states):
        controller.update(0.01 * k, state, make_reference())


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_non_adaptive_never_changes_the_weights(formulation: str) -> None:
    controller = make_controller(formulation, adaptive=False)
    initial = np.random.default_rng(2).normal(scale=0.1, size=controller.weights.shape)
    controller.weights = initial.copy()
    fly_states(controller, random_flight_states(50))
    np.testing.assert_array_equal(controller.weights, initial)
    adaptive = make_controller(formulation, adaptive=True)
    adaptive.weights = initial.copy()
    fly_states(adaptive, random_flight_states(50))
    assert not np.allclose(adaptive.weights, initial)  # the same flight does adapt


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_reset_zeroes_the_weights_and_time_base(formulation: str) -> None:
    controller = make_controller(formulation, b=2)
    states = random_flight_states(20)
    for k, s in enumerate(states):
        controller.update(0.01 * k, VehicleState(*(np.repeat(getattr(s, f), 2, axis=0)
                                                   for f in STATE_FIELDS)), make_reference(2))
    assert np.any(controller.weights != 0.0)
    controller.reset()
    np.testing.assert_array_equal(controller.weights, 0.0)
    # after reset the first update does not integrate the gap since the last flight
    controller.update(100.0, VehicleState(*(np.repeat(getattr(states[0], f), 2, axis=0)
                                            for f in STATE_FIELDS)), make_reference(2))
    np.testing.assert_array_equal(controller.weights, 0.0)


# --- (f) one compiled path: alone = in a batch, inputs read only, shapes checked -------------

@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_a_vehicle_alone_equals_its_row_of_a_batch_with_other_gains(formulation: str) -> None:
    rng = np.random.default_rng(4)
    b = 3
    params = [dataclasses.replace(PARAMS, formulation=formulation,
                                  surface_slope=tuple(np.array(PARAMS.surface_slope) * (1 + i)),
                                  tilt_kp=PARAMS.tilt_kp + i, max_tilt_rad=0.3 + 0.1 * i,
                                  adaptation=dataclasses.replace(PARAMS.adaptation,
                                                                 dead_zone=i == 1))
              for i in range(b)]
    states = [make_state(rng.normal(0, 0.2, (b, 3)) + HOVER_POINT, rng.normal(0, 0.5, (b, 3)),
                         rng.normal(0, 0.2, (b, 3)), rng.normal(0, 1.0, (b, 3)))
              for _ in range(5)]
    reference = make_reference(b, yaw=0.2, yaw_rate=0.1)
    batch = AdaptiveSlidingModeController(params)
    batch_out = [output_arrays(batch.update(0.01 * k, s, reference)) for k, s in enumerate(states)]
    for i in range(b):
        alone = AdaptiveSlidingModeController([params[i]])
        for k, s in enumerate(states):
            out = output_arrays(alone.update(0.01 * k, row(s, i, STATE_FIELDS),
                                             row(reference, i, REFERENCE_FIELDS)))
            for name, value in out.items():
                np.testing.assert_array_equal(value[0], batch_out[k][name][i], err_msg=name)
        np.testing.assert_array_equal(alone.weights[0], batch.weights[i])
    assert len({tuple(o["thrust_n"]) for o in batch_out}) > 1


def test_guarding_does_not_touch_the_callers_arrays() -> None:
    state = hover_state(2)
    state.velocity_mps[0, 1] = math.nan
    reference = make_reference(2)
    reference.yaw_rad[1] = math.inf
    before = [getattr(state, f).copy() for f in STATE_FIELDS]
    before_ref = [getattr(reference, f).copy() for f in REFERENCE_FIELDS]
    out = two_steps(make_controller("paper", 2), state, reference)
    assert out.guarded.tolist() == [True, True]
    for name, value in zip(STATE_FIELDS, before):
        np.testing.assert_array_equal(getattr(state, name), value)
    for name, value in zip(REFERENCE_FIELDS, before_ref):
        np.testing.assert_array_equal(getattr(reference, name), value)


def test_shapes_are_checked() -> None:
    controller = make_controller("paper", 2)
    with pytest.raises(ValueError, match="one row per vehicle"):
        controller.update(0.0, hover_state(1), make_reference(2))
    with pytest.raises(ValueError, match="one row per vehicle"):
        controller.update(0.0, hover_state(2), make_reference(1))
    with pytest.raises(ValueError, match="weights shape"):
        controller.weights = np.zeros((1, 40, 6))
    assigned = np.ones(controller.weights.shape)
    controller.weights = assigned
    two_steps(controller, hover_state(2, {"position_m": (0, 0.1)}), make_reference(2))
    np.testing.assert_array_equal(assigned, 1.0)  # the controller adapts its own copy
