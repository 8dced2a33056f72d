"""Vehicle and rotor allocation (adaptive_smc.core.vehicle): Eq. (5) and its inverse, clamping,
and the "+" layout's torque signs (brief §3)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from adaptive_smc.core.aerodynamics.ground_effect import GroundEffectParams
from adaptive_smc.core.aerodynamics.turbulence import TurbulenceParams
from adaptive_smc.core.plant.rigid_body import OMEGA, ROTOR
from adaptive_smc.core.plant.simulator import BatchPlant, PlantParams
from adaptive_smc.core.vehicle import (
    VehicleParams,
    allocate,
    rotor_thrusts_from_wrench,
    wrench_components,
    wrench_from_rotor_thrusts,
)

VEHICLE = VehicleParams()
HOVER_ROTOR_N = VEHICLE.hover_thrust_n / 4.0

wrench_st = st.tuples(st.floats(-50.0, 50.0), st.floats(-5.0, 5.0), st.floats(-5.0, 5.0),
                      st.floats(-1.0, 1.0))
vehicle_st = st.builds(VehicleParams, mass_kg=st.floats(0.2, 5.0),
                       arm_length_m=st.floats(0.05, 1.0),
                       moment_ratio_m=st.floats(0.001, 0.1))


@given(wrench_st, vehicle_st)
def test_wrench_to_rotors_to_wrench_round_trip(wrench: tuple[float, ...],
                                               vehicle: VehicleParams) -> None:
    w = np.array(wrench)
    rotors = rotor_thrusts_from_wrench(vehicle, w[0], w[1:])
    np.testing.assert_allclose(wrench_from_rotor_thrusts(vehicle, rotors), w, atol=1e-9)


@given(st.tuples(*[st.floats(0.0, 10.0)] * 4))
def test_rotors_to_wrench_to_rotors_round_trip(rotors: tuple[float, ...]) -> None:
    f = np.array(rotors)
    w = wrench_from_rotor_thrusts(VEHICLE, f)
    np.testing.assert_allclose(rotor_thrusts_from_wrench(VEHICLE, w[0], w[1:]), f, atol=1e-9)


@given(st.tuples(*[st.floats(0.0, 10.0)] * 4), vehicle_st)
def test_compiled_wrench_components_are_the_allocation_matrix(rotors: tuple[float, ...],
                                                              vehicle: VehicleParams) -> None:
    np.testing.assert_allclose(
        wrench_components(vehicle.arm_length_m, vehicle.moment_ratio_m, *rotors),
        vehicle.allocation_matrix @ np.array(rotors), rtol=1e-12, atol=1e-12)


def test_closed_form_inverse_equals_matrix_inverse() -> None:
    rng = np.random.default_rng(3)
    w = rng.normal(size=(20, 4))
    expected = np.linalg.solve(VEHICLE.allocation_matrix, w.T).T
    np.testing.assert_allclose(rotor_thrusts_from_wrench(VEHICLE, w[:, 0], w[:, 1:]), expected,
                               atol=1e-12)


def test_allocate_within_limits_is_exact_and_unsaturated() -> None:
    torque = np.array([0.05, -0.03, 0.01])
    out = allocate(VEHICLE, np.array(VEHICLE.hover_thrust_n), torque)
    assert not out.saturated
    np.testing.assert_allclose(out.wrench_achieved, [VEHICLE.hover_thrust_n, *torque], atol=1e-12)


@given(wrench_st)
def test_allocate_clamps_reports_and_stays_consistent(wrench: tuple[float, ...]) -> None:
    w = np.array(wrench)
    out = allocate(VEHICLE, w[0], w[1:])
    raw = rotor_thrusts_from_wrench(VEHICLE, w[0], w[1:])
    outside = np.any((raw < VEHICLE.rotor_thrust_min_n - 1e-9)
                     | (raw > VEHICLE.rotor_thrust_max_n + 1e-9))
    assert bool(out.saturated) == bool(outside)
    assert np.all(out.rotor_thrust_n >= VEHICLE.rotor_thrust_min_n)
    assert np.all(out.rotor_thrust_n <= VEHICLE.rotor_thrust_max_n)
    np.testing.assert_allclose(out.wrench_achieved,
                               VEHICLE.allocation_matrix @ out.rotor_thrust_n, atol=1e-12)
    if not out.saturated:
        np.testing.assert_allclose(out.wrench_achieved, w, atol=1e-9)


def test_allocate_batched_saturation_is_per_row() -> None:
    thrust = np.array([VEHICLE.hover_thrust_n, 100.0, 0.0])
    torque = np.zeros((3, 3))
    out = allocate(VEHICLE, thrust, torque)
    assert out.saturated.tolist() == [False, True, False]
    assert out.wrench_achieved[1, 0] == pytest.approx(4 * VEHICLE.rotor_thrust_max_n)


def test_rotor_positions_give_the_allocations_torque_rows() -> None:
    """τ = Σ r_i × (F_i e_z): the allocation's roll and pitch rows follow from the hub positions."""
    rotors = np.array([0.3, 1.1, 2.0, 0.7])
    forces = np.zeros((4, 3))
    forces[:, 2] = rotors
    torque = np.cross(VEHICLE.rotor_positions_body_m, forces).sum(axis=0)
    np.testing.assert_allclose(wrench_from_rotor_thrusts(VEHICLE, rotors)[1:3], torque[:2],
                               atol=1e-12)


def single_rotor_increase(rotors: list[int], delta: float = 0.1) -> np.ndarray:
    """Hover thrusts with ``delta`` added on the given rotors (1-based)."""
    f = np.full(4, HOVER_ROTOR_N)
    for i in rotors:
        f[i - 1] += delta
    return f


# (rotors made stronger, wrench component that must turn positive, Eq. (5))
LAYOUT = [([2], 1, "roll"), ([3], 2, "pitch"), ([1, 3], 3, "yaw")]


@pytest.mark.parametrize("rotors,axis,name", LAYOUT, ids=[c[2] for c in LAYOUT])
def test_layout_signs_in_the_allocation(rotors: list[int], axis: int, name: str) -> None:
    w = wrench_from_rotor_thrusts(VEHICLE, single_rotor_increase(rotors))
    assert w[axis] > 0.0, name
    others = [a for a in (1, 2, 3) if a != axis]
    if name != "yaw":  # one rotor more also changes the yaw reaction; roll/pitch must not leak
        others.remove(3)
    np.testing.assert_allclose(w[others], 0.0, atol=1e-12)


@pytest.mark.parametrize("rotors,axis,name", LAYOUT, ids=[c[2] for c in LAYOUT])
def test_layout_signs_in_the_truth_plant(rotors: list[int], axis: int, name: str) -> None:
    """The plant's own rigid-body equations turn the same rotors into the same rotation."""
    params = PlantParams(ground_effect=GroundEffectParams(model="none"),
                         turbulence=TurbulenceParams(enabled=False))
    plant = BatchPlant([params], [0])
    f = single_rotor_increase(rotors)
    plant.state[:, ROTOR] = f
    plant.set_rotor_command(f[None, :])
    for _ in range(5):
        plant.step()
    assert plant.state[0, OMEGA][axis - 1] > 0.0, name
