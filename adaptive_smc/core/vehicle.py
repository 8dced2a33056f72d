"""Vehicle parameters and the rotor allocation of the paper's Eq. (5).

Rotor layout (brief §3, paper Fig. 1 and Eq. (5)): "+" configuration, arm length ``l``;
rotor 1 at +x, 2 at +y, 3 at −x, 4 at −y (body FLU). Rotors 1 and 3 produce a +z (yaw-left)
reaction torque, 2 and 4 a −z one. With rotor thrusts ``F_i`` [N] the body wrench is

    T   = F1 + F2 + F3 + F4                 (collective thrust, N, along body +z)
    τ_x = l (F2 − F4)                        (roll,  Eq. (5) u2 · J_x)
    τ_y = l (F3 − F1)                        (pitch, Eq. (5) u3 · J_y)
    τ_z = ρ (F1 − F2 + F3 − F4)              (yaw,   Eq. (5) u4 · J_z)

Default parameters are those of the paper's vehicle where it states them (m = 0.8 kg,
l = 0.25 m, §IV.A) and otherwise chosen for a vehicle of that size, with sources:

* inertia J = diag(0.010, 0.010, 0.018) kg·m²: Bouabdallah's OS4 (0.65 kg, l = 0.23 m;
  J = diag(7.5e-3, 7.5e-3, 1.3e-2), S. Bouabdallah, PhD thesis, EPFL 2007, Table 2.4) scaled by
  m·l² (×1.45) and rounded — most of the inertia sits in the motors at the arm ends;
* rotor radius R = 0.127 m (10-inch propellers, usual for 0.8 kg at l = 0.25 m);
* force-to-moment ratio ρ = 0.0165 m: ρ = C_P D / (2π C_T) with C_T ≈ 0.11, C_P ≈ 0.045 for an
  APC 10×4.7 propeller at hover speeds (J. B. Brandt, M. S. Selig, "Propeller performance data
  at low Reynolds numbers", AIAA 2011-1255, UIUC Propeller Data Site);
* per-rotor thrust 0 … 4.5 N (thrust-to-weight 2.3, typical of such a vehicle);
* first-order motor time constant τ_m = 0.03 s (20–50 ms is the usual range for small
  brushless motors with fixed-pitch propellers, e.g. M. Bangura, R. Mahony, ACRA 2012).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .jit import kernel

GRAVITY_MPS2 = 9.80665
"""Standard gravity g [m/s²]."""


@dataclass(frozen=True)
class VehicleParams:
    """Rigid-body and rotor parameters of a "+" quadrotor (SI units).

    Attributes:
        mass_kg: total mass m [kg] (paper: 0.8).
        arm_length_m: rotor arm l [m] (paper: 0.25).
        inertia_kgm2: principal moments (J_x, J_y, J_z) [kg·m²].
        moment_ratio_m: force-to-moment ratio ρ [m] (Eq. (2), (5)).
        rotor_radius_m: propeller radius R [m] (ground/wall-effect models).
        rotor_thrust_min_n: lower thrust limit per rotor [N] (≥ 0: fixed-pitch rotors
            cannot push).
        rotor_thrust_max_n: upper thrust limit per rotor [N].
        motor_time_constant_s: first-order motor lag τ_m [s].
    """

    mass_kg: float = 0.8
    arm_length_m: float = 0.25
    inertia_kgm2: tuple[float, float, float] = (0.010, 0.010, 0.018)
    moment_ratio_m: float = 0.0165
    rotor_radius_m: float = 0.127
    rotor_thrust_min_n: float = 0.0
    rotor_thrust_max_n: float = 4.5
    motor_time_constant_s: float = 0.03

    @property
    def hover_thrust_n(self) -> float:
        """Collective thrust that balances gravity [N]."""
        return self.mass_kg * GRAVITY_MPS2

    @property
    def rotor_positions_body_m(self) -> np.ndarray:
        """(4, 3) rotor hub positions in FLU, rotors 1–4 at +x, +y, −x, −y."""
        arm = self.arm_length_m
        return np.array([[arm, 0.0, 0.0], [0.0, arm, 0.0], [-arm, 0.0, 0.0], [0.0, -arm, 0.0]])

    @property
    def allocation_matrix(self) -> np.ndarray:
        """A (4×4) with ``[T, τ_x, τ_y, τ_z] = A @ [F1, F2, F3, F4]`` (Eq. (5) times m, J)."""
        arm, rho = self.arm_length_m, self.moment_ratio_m
        return np.array([
            [1.0, 1.0, 1.0, 1.0],
            [0.0, arm, 0.0, -arm],
            [-arm, 0.0, arm, 0.0],
            [rho, -rho, rho, -rho],
        ])


@dataclass
class Allocation:
    """Result of :func:`allocate`: what was asked, what the rotors can give, and whether it fit.

    Attributes:
        rotor_thrust_n: (..., 4) rotor thrusts after clamping to the limits [N].
        wrench_achieved: (..., 4) ``[T, τ_x, τ_y, τ_z]`` the clamped thrusts produce.
        saturated: (...,) True where any rotor had to be clamped.
    """

    rotor_thrust_n: np.ndarray
    wrench_achieved: np.ndarray
    saturated: np.ndarray


@kernel
def rotor_thrust_components(arm_length_m: float, moment_ratio_m: float, thrust_n, tau_x, tau_y,
                            tau_z) -> tuple:
    """Unclamped inverse of Eq. (5), component-wise: ``(F1, F2, F3, F4)`` [N] for floats or
    arrays of one broadcast shape (a compiled kernel; the vehicle's ``l`` and ``ρ`` first).

    Closed form of ``A⁻¹``: ``F1 = T/4 − τ_y/(2l) + τ_z/(4ρ)``, ``F2 = T/4 + τ_x/(2l) − τ_z/(4ρ)``,
    ``F3 = T/4 + τ_y/(2l) + τ_z/(4ρ)``, ``F4 = T/4 − τ_x/(2l) − τ_z/(4ρ)``.
    """
    quarter = 0.25 * thrust_n
    roll = tau_x / (2.0 * arm_length_m)
    pitch = tau_y / (2.0 * arm_length_m)
    yaw = tau_z / (4.0 * moment_ratio_m)
    return (quarter - pitch + yaw, quarter + roll - yaw, quarter + pitch + yaw,
            quarter - roll - yaw)


@kernel
def wrench_components(arm_length_m: float, moment_ratio_m: float, f1, f2, f3, f4) -> tuple:
    """Eq. (5), component-wise: ``(T, τ_x, τ_y, τ_z)`` [N, N·m] of the rotor thrusts
    ``F1 … F4`` [N] (floats or arrays of one broadcast shape; a compiled kernel, the inverse of
    :func:`rotor_thrust_components`): ``T = ΣF_i``, ``τ_x = l (F2 − F4)``,
    ``τ_y = l (F3 − F1)``, ``τ_z = ρ (F1 − F2 + F3 − F4)``."""
    return (f1 + f2 + f3 + f4, arm_length_m * (f2 - f4), arm_length_m * (f3 - f1),
            moment_ratio_m * (f1 - f2 + f3 - f4))


def rotor_thrusts_from_wrench(vehicle: VehicleParams, thrust_n: np.ndarray,
                              torque_nm: np.ndarray) -> np.ndarray:
    """Unclamped inverse of Eq. (5): rotor thrusts ``(..., 4)`` for ``T`` (...,) and ``τ`` (..., 3)
    (:func:`rotor_thrust_components` on arrays)."""
    torque_nm = np.asarray(torque_nm, dtype=float)
    return np.stack(np.broadcast_arrays(*rotor_thrust_components(
        vehicle.arm_length_m, vehicle.moment_ratio_m, np.asarray(thrust_n, dtype=float),
        torque_nm[..., 0], torque_nm[..., 1], torque_nm[..., 2])), axis=-1)


def wrench_from_rotor_thrusts(vehicle: VehicleParams, rotor_thrust_n: np.ndarray) -> np.ndarray:
    """Eq. (5): ``[T, τ_x, τ_y, τ_z]`` (..., 4) of rotor thrusts (..., 4)."""
    return rotor_thrust_n @ vehicle.allocation_matrix.T


def allocate(vehicle: VehicleParams, thrust_n: np.ndarray, torque_nm: np.ndarray) -> Allocation:
    """Rotor thrusts for a desired wrench, clamped to the rotor limits, saturation reported.

    Clamping is per rotor (the simplest policy an autopilot mixer may use); the wrench that
    is actually produced is returned alongside so callers can see what was lost.
    """
    raw = rotor_thrusts_from_wrench(vehicle, thrust_n, torque_nm)
    clamped = np.clip(raw, vehicle.rotor_thrust_min_n, vehicle.rotor_thrust_max_n)
    saturated = np.any(np.abs(clamped - raw) > 1e-9, axis=-1)
    return Allocation(rotor_thrust_n=clamped,
                      wrench_achieved=wrench_from_rotor_thrusts(vehicle, clamped),
                      saturated=saturated)
