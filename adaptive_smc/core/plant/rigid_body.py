"""6-DOF rigid-body quadrotor with first-order motors, integrated by fixed-step RK4.

State per flight, a row of ``(B, 17)`` (world ENU, body FLU):

==========  =====  ==============================================
columns     unit   meaning
==========  =====  ==============================================
0:3         m      position p (world)
3:6         m/s    velocity v (world)
6:10        –      attitude quaternion q = [w, x, y, z], world←body
10:13       rad/s  body angular velocity ω (FLU)
13:17       N      rotor thrusts F_1..F_4 out of ground effect (motor state)
==========  =====  ==============================================

Equations (Newton–Euler; e.g. R. Mahony, V. Kumar, P. Corke, "Multirotor aerial vehicles",
IEEE RAM 19(3), 2012, Eq. (2)–(4)):

    ṗ = v
    m v̇ = R e_z Σ_i g_i F_i + F_ext − m g e_z
    q̇ = ½ q ⊗ [0, ω]
    J ω̇ = τ(g ∘ F) + τ_ext − ω × J ω        (gyroscopic term kept)
    Ḟ_i = (sat(F_i,cmd) − F_i) / τ_m          (first-order motor lag, thrust limits)

``g_i`` are the per-rotor aerodynamic thrust gains (ground and wall effect) and ``F_ext``,
``τ_ext`` the external force (world) and moment (body), passed as accelerations ``F_ext/m`` and
``J⁻¹τ_ext``: the caller evaluates them once per step
and holds them over the four RK4 stages (they vary on a scale of centimetres, the step moves the
vehicle by ≈ 1 mm), which keeps the integrator cheap.

The integrator is a compiled kernel (:mod:`adaptive_smc.core.jit`) on one flight's state row;
the vehicle constants it needs are a row of :func:`vehicle_table` (columns ``V_*``).
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import kernel
from ..vehicle import GRAVITY_MPS2, VehicleParams

STATE_SIZE = 17
POS, VEL, QUAT, OMEGA, ROTOR = slice(0, 3), slice(3, 6), slice(6, 10), slice(10, 13), slice(13, 17)

# Columns of vehicle_table: the true vehicle of one flight, as the kernels read it.
V_MASS, V_INERTIA = 0, 1                   # m [kg]; J_x, J_y, J_z [kg·m²] (3)
V_TWO_INV_MASS, V_ARM_OVER_JX, V_ARM_OVER_JY, V_RHO_OVER_JZ = 4, 5, 6, 7
V_GYRO = 8                                 # (J_z − J_y)/J_x, (J_x − J_z)/J_y, (J_y − J_x)/J_z (3)
V_INV_MOTOR_TAU, V_THRUST_MIN, V_THRUST_MAX = 11, 12, 13   # 1/τ_m [1/s]; F limits [N]
V_ROTOR_RADIUS, V_ARM_LENGTH = 14, 15      # R, l [m]
V_ALLOCATION = 16                          # A of [T, τx, τy, τz] = A F, row-major (16)
V_ROTOR_BODY = 32                          # rotor hubs in FLU [m], (4, 3) row-major (12)
VEHICLE_COLUMNS = 44


def vehicle_table(vehicles: list[VehicleParams]) -> np.ndarray:
    """``(B, VEHICLE_COLUMNS)`` per-flight vehicle constants (so flights may differ, e.g. a
    mass error), with the ratios the derivative uses precomputed."""
    t = np.zeros((len(vehicles), VEHICLE_COLUMNS))
    for row, v in zip(t, vehicles):
        jx, jy, jz = v.inertia_kgm2
        allocation = v.allocation_matrix
        row[V_MASS] = v.mass_kg
        row[V_INERTIA:V_INERTIA + 3] = v.inertia_kgm2
        row[V_TWO_INV_MASS] = 2.0 / v.mass_kg
        row[V_ARM_OVER_JX], row[V_ARM_OVER_JY] = v.arm_length_m / jx, v.arm_length_m / jy
        row[V_RHO_OVER_JZ] = allocation[3, 0] / jz
        row[V_GYRO:V_GYRO + 3] = (jz - jy) / jx, (jx - jz) / jy, (jy - jx) / jz
        row[V_INV_MOTOR_TAU] = 1.0 / v.motor_time_constant_s
        row[V_THRUST_MIN], row[V_THRUST_MAX] = v.rotor_thrust_min_n, v.rotor_thrust_max_n
        row[V_ROTOR_RADIUS], row[V_ARM_LENGTH] = v.rotor_radius_m, v.arm_length_m
        row[V_ALLOCATION:V_ALLOCATION + 16] = allocation.ravel()
        row[V_ROTOR_BODY:V_ROTOR_BODY + 12] = v.rotor_positions_body_m.ravel()
    return t


def hover_state(vehicle: np.ndarray, position_m: np.ndarray, yaw_rad: np.ndarray) -> np.ndarray:
    """State ``(B, 17)`` at rest at ``position_m`` (B, 3) with ``yaw_rad`` (B,), rotors at hover
    (``vehicle``: :func:`vehicle_table`)."""
    b = position_m.shape[0]
    y = np.zeros((b, STATE_SIZE))
    y[:, POS] = position_m
    y[:, 6] = np.cos(0.5 * yaw_rad)
    y[:, 9] = np.sin(0.5 * yaw_rad)
    y[:, ROTOR] = vehicle[:, V_MASS, None] * GRAVITY_MPS2 / 4.0
    return y


@kernel
def derivative(y: np.ndarray, rotor_cmd_n: np.ndarray, rotor_gain: np.ndarray,
               external: np.ndarray, vehicle: np.ndarray, dy: np.ndarray) -> None:
    """Time derivative ``dy`` (17,) of one flight's state ``y`` (17,) (module docstring).

    Args:
        y: state row (world ENU, body FLU).
        rotor_cmd_n: (4,) rotor commands [N], already clamped to the thrust limits.
        rotor_gain: (4,) aerodynamic thrust gains g_i.
        external: (6,) ``F_ext/m`` (world, m/s²) then ``J⁻¹τ_ext`` (body, rad/s²).
        vehicle: the flight's row of :func:`vehicle_table`.
        dy: (17,) output.
    """
    w, x, yq, z = y[6], y[7], y[8], y[9]
    p, q, r = y[10], y[11], y[12]
    f1, f2, f3, f4 = (y[13] * rotor_gain[0], y[14] * rotor_gain[1], y[15] * rotor_gain[2],
                      y[16] * rotor_gain[3])
    dy[0], dy[1], dy[2] = y[3], y[4], y[5]
    # Body z axis in the world (third column of R) times T/m, plus external, minus gravity.
    accel = (f1 + f2 + f3 + f4) * vehicle[V_TWO_INV_MASS]
    dy[3] = (x * z + w * yq) * accel + external[0]
    dy[4] = (yq * z - w * x) * accel + external[1]
    dy[5] = ((0.5 - x * x - yq * yq) * accel - GRAVITY_MPS2) + external[2]
    # q̇ = ½ q ⊗ [0, ω].
    dy[6] = -0.5 * (x * p + yq * q + z * r)
    dy[7] = 0.5 * (w * p + yq * r - z * q)
    dy[8] = 0.5 * (w * q + z * p - x * r)
    dy[9] = 0.5 * (w * r + x * q - yq * p)
    # J ω̇ = τ − ω × Jω, per axis: J_x ṗ = l (F2 − F4) − (J_z − J_y) q r, and so on.
    dy[10] = vehicle[V_ARM_OVER_JX] * (f2 - f4) - vehicle[V_GYRO] * q * r + external[3]
    dy[11] = vehicle[V_ARM_OVER_JY] * (f3 - f1) - vehicle[V_GYRO + 1] * r * p + external[4]
    dy[12] = (vehicle[V_RHO_OVER_JZ] * (f1 - f2 + f3 - f4) - vehicle[V_GYRO + 2] * p * q
              + external[5])
    for i in range(4):
        dy[13 + i] = (rotor_cmd_n[i] - y[13 + i]) * vehicle[V_INV_MOTOR_TAU]


@kernel
def rk4_step(y: np.ndarray, dt_s: float, rotor_cmd_n: np.ndarray, rotor_gain: np.ndarray,
             external: np.ndarray, vehicle: np.ndarray, work: np.ndarray) -> None:
    """One classical RK4 step of ``dt_s`` of one flight's state ``y`` (17,), in place; the
    quaternion is renormalised afterwards.

    Rotor commands (4,) are clamped to the thrust limits here, once per step; ``rotor_gain``,
    ``external`` and ``vehicle`` as in :func:`derivative` (held over the four stages).
    ``work`` is (6, 17) scratch.
    """
    k1, k2, k3, k4, stage, cmd = work[0], work[1], work[2], work[3], work[4], work[5, :4]
    for i in range(4):
        cmd[i] = min(max(rotor_cmd_n[i], vehicle[V_THRUST_MIN]), vehicle[V_THRUST_MAX])
    half = 0.5 * dt_s  # the stages written out: a loop over a tuple of them costs 45 % more
    derivative(y, cmd, rotor_gain, external, vehicle, k1)
    for j in range(STATE_SIZE):
        stage[j] = y[j] + half * k1[j]
    derivative(stage, cmd, rotor_gain, external, vehicle, k2)
    for j in range(STATE_SIZE):
        stage[j] = y[j] + half * k2[j]
    derivative(stage, cmd, rotor_gain, external, vehicle, k3)
    for j in range(STATE_SIZE):
        stage[j] = y[j] + dt_s * k3[j]
    derivative(stage, cmd, rotor_gain, external, vehicle, k4)
    sixth = dt_s / 6.0
    for j in range(STATE_SIZE):
        y[j] = y[j] + sixth * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j])
    norm = math.sqrt(y[6] * y[6] + y[7] * y[7] + y[8] * y[8] + y[9] * y[9])
    for j in range(6, 10):
        y[j] = y[j] / norm
