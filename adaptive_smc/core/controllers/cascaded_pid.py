"""PX4-style cascaded PID baseline: position P → velocity PID → thrust vector → attitude → rates.

The structure of PX4's multicopter position controller (``src/modules/mc_pos_control/
PositionControl/PositionControl.cpp``, see also the PX4 user guide "Controller Diagrams",
multicopter position controller) with its attitude and rate loops (:mod:`.attitude_rate`):

1. position P with velocity feed-forward: ``v_sp = v_r + K_p (p_r − p)``, the horizontal part
   limited in norm, the vertical part to ``[−v_down, v_up]`` (MPC_XY_VEL_MAX,
   MPC_Z_VEL_MAX_UP/DN);
2. velocity PID with acceleration feed-forward, derivative on the measured velocity through a
   first-order low-pass (MPC_VELD_LP): ``a_sp = a_r + K_v (v_sp − v) + I − K_d v̇_f``, the
   horizontal part limited in norm, the vertical part to ``[−a_down, a_up]`` (as
   MPC_ACC_HOR_MAX, MPC_ACC_UP_MAX, MPC_ACC_DOWN_MAX — which in PX4 limit the setpoint
   generator; here they limit the command directly, since the reference comes from outside);
3. thrust vector ``m (a_sp + g e_z)`` with the tilt limit (MPC_TILTMAX_AIR, vertical priority)
   → attitude reference (body z along it, heading ψ_r) and collective thrust (its projection
   on the current body z), by the helpers shared with the cascaded ASMC
   (:mod:`.thrust_vector`);
4. attitude and rate loops → body torques (:class:`~.attitude_rate.AttitudeRateController`),
   yaw-rate feed-forward ψ̇_r;
5. allocation to rotor thrusts with per-rotor clamping (as :func:`~adaptive_smc.core.vehicle.
   allocate`, the inverse of Eq. (5)).

Anti-windup of the velocity integrator (K. J. Åström, T. Hägglund, *Advanced PID Control*,
ISA 2006, §3.5): clamping to ±``velocity_integrator_limit`` (PX4 clamps the vertical one to
±g) and conditional integration — an axis does not integrate while the acceleration that the
thrust vector actually asks for falls short of the command in the direction the error pushes
(acceleration or tilt limit; PX4: vertical "stop integrating" and horizontal tracking
anti-windup), nor, while the previous allocation clipped a rotor, away from zero.

Units: PX4's position gains are already physical — MPC_XY_P, MPC_Z_P [1/s];
MPC_XY_VEL_P_ACC, MPC_Z_VEL_P_ACC [m/s² per m/s = 1/s]; MPC_*_VEL_I_ACC [1/s²];
MPC_*_VEL_D_ACC [m/s² per m/s² = –] — so they map one to one on ours (the ``_ACC`` variants;
PX4 then divides by the hover thrust to get normalised thrust, we multiply by the model mass).

Defaults (:class:`CascadedPIDParams`): PX4's defaults (MPC_XY_P 0.95, MPC_Z_P 1.0,
MPC_XY_VEL_P_ACC 1.8, MPC_XY_VEL_I_ACC 0.4, MPC_XY_VEL_D_ACC 0.2, MPC_Z_VEL_P_ACC 4.0,
MPC_Z_VEL_I_ACC 2.0, MPC_Z_VEL_D_ACC 0) are tuned for outdoor GPS flight of larger vehicles;
with Vicon odometry this small vehicle affords the bandwidth of the cascaded SMC it is
compared with, so the gains are raised to give the same closed-loop bandwidth (see
:class:`CascadedPIDParams` for the numbers and the measurements). The limits are PX4's
defaults.

Outputs: ``disturbance_estimate`` is zero (no estimator); ``sliding_surface`` holds the errors
the loops act on, in the sign convention of the ASMC's S = ė + K e: ``v − v_sp`` (world,
m/s — which *is* ``ė + K_p e`` with ``e = p − p_r`` while the velocity limit is inactive)
and ``ω − ω_sp`` (body, rad/s); ``slack`` is zero; ``saturated`` comes from the allocation;
``guarded`` flags the tilt limit and invalid input. A vehicle whose state is not finite (or
beyond ±:data:`~.asmc.INPUT_BOUND`) gets hover thrust and zero torque and no integration; an
invalid reference is replaced by "hold the current position, heading 0".

Compiled (:mod:`adaptive_smc.core.jit`): the law is written once, for one vehicle
(:func:`cascaded_pid_step`), and looped over the B vehicles by one kernel per step that
updates the controller's state arrays in place; :meth:`CascadedPIDController.update` only
prepares the arrays and returns views of the kernel's output.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..jit import kernel
from ..rotations import quaternion_from_euler
from ..vehicle import GRAVITY_MPS2, VehicleParams, rotor_thrust_components
from .asmc import INPUT_BOUND, within_bound
from .attitude_rate import (
    AttitudeRateController,
    AttitudeRateParams,
    attitude_rate_step,
    float_array,
)
from .interface import ControlOutput, ReferenceSample, VehicleState
from .thrust_vector import specific_thrust, thrust_and_attitude


@dataclass(frozen=True)
class CascadedPIDParams:
    """Gains and limits of the cascaded PID for one vehicle; vectors are x, y, z (world ENU).

    Where the defaults come from. Position P and velocity P together are a PD on acceleration,
    ``a = K_v ė_r + K_v K_p e_r`` (``e_r = p_r − p``). The non-adaptive cascaded SMC it is
    compared with is, inside its boundary layer, the PD ``(K + C1 + C2/Φ) ė_r +
    K (C1 + C2/Φ) e_r`` — x, y: 5.7 and 7.3; z: 10 and 16 (``ControllerParams`` defaults). So
    z: K_v = 10, K_p = 1.6 (the same PD); x, y: K_v = 5, K_p = 1.5 (7.5; a little less
    derivative, as the horizontal loop acts through the attitude loop's lag). PX4's defaults
    (K_p 0.95/1.0, K_v 1.8/4.0) are 2–4× softer: they are tuned for GPS-grade velocity. The
    integral gains keep PX4's ratio to K_v (MPC_XY_VEL_I_ACC/MPC_XY_VEL_P_ACC = 0.22,
    MPC_Z_VEL_I_ACC/MPC_Z_VEL_P_ACC = 0.5): 1.5 and 4 [1/s²]; the vertical integral is bounded
    by g as in PX4, the horizontal ones by 2 m/s² (a 0.16 kg·g side force on this vehicle).
    No velocity D: the velocity is a finite difference of Vicon positions; PX4's
    MPC_XY_VEL_D_ACC = 0.2 was measured to change nothing (case 1 plant, 3 flights × 30 s:
    x 1-norm 0.0064 vs 0.0062 m). The limits are PX4's defaults (MPC_XY_VEL_MAX 12 m/s,
    MPC_Z_VEL_MAX_UP 3, MPC_Z_VEL_MAX_DN 1.5, MPC_ACC_HOR_MAX 5 m/s², MPC_ACC_UP_MAX 4,
    MPC_ACC_DOWN_MAX 3, MPC_TILTMAX_AIR 45°, MPC_VELD_LP 5 Hz).

    Measured on this package's plant (no turbulence, from hover): a 0.5 m / −0.3 m / 0.5 m
    step settles within 2 % in 1.9 s (x, y) and 2.4 s (z) with < 1 % overshoot (the cascaded
    SMC: 2.8 s, 2.2 s, 1 %); a 30° heading step reaches 30° at 1 s and stays within 1° after
    1.9 s (the yaw-rate integrator's slow tail: it dips to 28.8° first). Case 1 (open space,
    periodic dip, 12 flights × 80 s), mean error 1-norm x / y / z: 0.0065 / 0.0065 /
    0.0160 m, against 0.0074 / 0.0071 / 0.0256 m for the non-adaptive cascaded SMC — the
    integral removes most of the ground-effect error at the dips. Higher gains lower these
    further (in a sweep, K_p = 2.5, K_v = 14 in z halved the z error); the defaults match the
    SMC's bandwidth rather than maximise it.

    Attributes:
        vehicle: the controller's *model* of the vehicle (mass, inertia, allocation).
        position_gain: K_p [1/s] (MPC_XY_P, MPC_Z_P).
        velocity_p: K_v [1/s] (MPC_XY_VEL_P_ACC, MPC_Z_VEL_P_ACC).
        velocity_i: K_i [1/s²] (MPC_XY_VEL_I_ACC, MPC_Z_VEL_I_ACC).
        velocity_d: K_d [–] (MPC_XY_VEL_D_ACC, MPC_Z_VEL_D_ACC).
        velocity_integrator_limit: bound on the integral term [m/s²].
        velocity_derivative_cutoff_hz: low-pass on the velocity derivative [Hz] (MPC_VELD_LP).
        max_velocity_horizontal_mps, max_velocity_up_mps, max_velocity_down_mps: limits on the
            velocity setpoint [m/s] (MPC_XY_VEL_MAX, MPC_Z_VEL_MAX_UP, MPC_Z_VEL_MAX_DN).
        max_acceleration_horizontal_mps2, max_acceleration_up_mps2,
        max_acceleration_down_mps2: limits on the acceleration command [m/s²]
            (MPC_ACC_HOR_MAX, MPC_ACC_UP_MAX, MPC_ACC_DOWN_MAX).
        max_tilt_rad: tilt limit of the thrust vector [rad] (MPC_TILTMAX_AIR).
        attitude: attitude and rate loops.
        max_dt_s: longest step the velocity integrator integrates (guards a stalled input) [s].
    """

    vehicle: VehicleParams = field(default_factory=VehicleParams)
    position_gain: tuple[float, float, float] = (1.5, 1.5, 1.6)
    velocity_p: tuple[float, float, float] = (5.0, 5.0, 10.0)
    velocity_i: tuple[float, float, float] = (1.5, 1.5, 4.0)
    velocity_d: tuple[float, float, float] = (0.0, 0.0, 0.0)
    velocity_integrator_limit: tuple[float, float, float] = (2.0, 2.0, GRAVITY_MPS2)
    velocity_derivative_cutoff_hz: float = 5.0
    max_velocity_horizontal_mps: float = 12.0
    max_velocity_up_mps: float = 3.0
    max_velocity_down_mps: float = 1.5
    max_acceleration_horizontal_mps2: float = 5.0
    max_acceleration_up_mps2: float = 4.0
    max_acceleration_down_mps2: float = 3.0
    max_tilt_rad: float = math.radians(45.0)
    attitude: AttitudeRateParams = field(default_factory=AttitudeRateParams)
    max_dt_s: float = 0.05


# Columns of one vehicle's row in CascadedPIDController.gain_rows (each axis triple x, y, z;
# each limit triple horizontal, up, down — the order _limit_box reads).
POSITION_GAIN = 0
VELOCITY_P = 3
VELOCITY_I = 6
VELOCITY_D = 9
VELOCITY_INTEGRATOR_LIMIT = 12
DERIVATIVE_TIME_CONSTANT = 15  # 1/(2π f_c) of the velocity-derivative low-pass [s]
MAX_VELOCITY = 16
MAX_ACCELERATION = 19
MAX_TILT = 22
MAX_DT = 23
MASS = 24  # the model's mass [kg]
MAX_SPECIFIC_THRUST = 25  # 4 F_max / m [m/s²]
ARM_LENGTH = 26
MOMENT_RATIO = 27
ROTOR_THRUST_MIN = 28
ROTOR_THRUST_MAX = 29
GAIN_COLUMNS = 30

# Columns of the per-step output array; the ControlOutput fields are views into it.
THRUST = 0
TORQUE = 1
ROTOR_THRUST = 4
ATTITUDE_REFERENCE = 8
EULER_REFERENCE = 12
SLIDING_SURFACE = 15
DISTURBANCE_ESTIMATE = 21  # always zero
SLACK = 27  # always zero
OUTPUT_COLUMNS = 29
SATURATED, GUARDED = 0, 1  # columns of the per-step flags
# The ControlOutput fields as views (indices built once: slicing is the wrapper's main cost).
_THRUST_N, _TORQUE_NM = np.s_[:, THRUST], np.s_[:, TORQUE:TORQUE + 3]
_ROTOR_THRUST_N = np.s_[:, ROTOR_THRUST:ROTOR_THRUST + 4]
_ATTITUDE_REFERENCE = np.s_[:, ATTITUDE_REFERENCE:ATTITUDE_REFERENCE + 4]
_EULER_REFERENCE = np.s_[:, EULER_REFERENCE:EULER_REFERENCE + 3]
_DISTURBANCE_ESTIMATE = np.s_[:, DISTURBANCE_ESTIMATE:DISTURBANCE_ESTIMATE + 6]
_SLIDING_SURFACE = np.s_[:, SLIDING_SURFACE:SLIDING_SURFACE + 6]
_SLACK = np.s_[:, SLACK:SLACK + 2]
_SATURATED, _GUARDED = np.s_[:, SATURATED], np.s_[:, GUARDED]

_ZERO = (0.0, 0.0, 0.0)
_IDENTITY = (1.0, 0.0, 0.0, 0.0)


def gain_rows(params: list[CascadedPIDParams]) -> np.ndarray:
    """The (B, :data:`GAIN_COLUMNS`) parameter rows the compiled law reads (column constants
    above), one per flight."""
    rows = np.empty((len(params), GAIN_COLUMNS))
    for row, p in zip(rows, params):
        v = p.vehicle
        for column, value in (
                (POSITION_GAIN, p.position_gain), (VELOCITY_P, p.velocity_p),
                (VELOCITY_I, p.velocity_i), (VELOCITY_D, p.velocity_d),
                (VELOCITY_INTEGRATOR_LIMIT, p.velocity_integrator_limit),
                (MAX_VELOCITY, (p.max_velocity_horizontal_mps, p.max_velocity_up_mps,
                                p.max_velocity_down_mps)),
                (MAX_ACCELERATION, (p.max_acceleration_horizontal_mps2,
                                    p.max_acceleration_up_mps2, p.max_acceleration_down_mps2))):
            row[column:column + 3] = value
        row[DERIVATIVE_TIME_CONSTANT] = 1.0 / (2.0 * math.pi * p.velocity_derivative_cutoff_hz)
        row[MAX_TILT], row[MAX_DT] = p.max_tilt_rad, p.max_dt_s
        row[MASS], row[MAX_SPECIFIC_THRUST] = v.mass_kg, 4.0 * v.rotor_thrust_max_n / v.mass_kg
        row[ARM_LENGTH], row[MOMENT_RATIO] = v.arm_length_m, v.moment_ratio_m
        row[ROTOR_THRUST_MIN], row[ROTOR_THRUST_MAX] = v.rotor_thrust_min_n, v.rotor_thrust_max_n
    return rows


# --- compiled law, one vehicle --------------------------------------------------------------

@kernel
def _limit_box(v: tuple, gains: np.ndarray, column: int) -> tuple[float, float, float]:
    """``v`` with its horizontal part scaled to norm ≤ ``gains[column]`` and its vertical
    part clipped to ``[−gains[column + 2], gains[column + 1]]``."""
    horizontal, up, down = gains[column], gains[column + 1], gains[column + 2]
    scale = min(1.0, horizontal / max(math.sqrt(v[0] * v[0] + v[1] * v[1]), 1e-12))
    return v[0] * scale, v[1] * scale, min(max(v[2], -down), up)


@kernel
def cascaded_pid_step(gains: np.ndarray, attitude_gains: np.ndarray, dt_s: float,
                      started: bool, rate_started: bool, position: tuple, velocity: tuple,
                      orientation: tuple, omega: tuple, ref_position: tuple,
                      ref_velocity: tuple, ref_acceleration: tuple, yaw_ref: float,
                      yaw_rate_ref: float, integral: np.ndarray, accel_filtered: np.ndarray,
                      last_velocity: np.ndarray, was_saturated: bool,
                      attitude_integral: np.ndarray, last_rate: np.ndarray,
                      rate_setpoint: np.ndarray, out: np.ndarray) -> tuple:
    """The cascaded PID for one vehicle (module docstring).

    Writes the vehicle's row ``out`` (:data:`OUTPUT_COLUMNS`, zero-initialised) and updates
    its velocity-loop state (``integral``, ``accel_filtered``, ``last_velocity``) and
    attitude/rate-loop state (:func:`~.attitude_rate.attitude_rate_step`) in place.

    Args:
        gains, attitude_gains: the vehicle's rows of :func:`gain_rows` and
            :func:`~.attitude_rate.gain_rows`.
        dt_s: time since the previous step [s] (no filter or integrator step unless > 0).
        started, rate_started: a previous step left ``last_velocity`` / ``last_rate``.
        was_saturated: the previous allocation clipped a rotor.

    Returns:
        ``(saturated, guarded, attitude_ok, rate_ok)``.
    """
    x_ok = (within_bound(position) and within_bound(velocity) and within_bound(orientation)
            and within_bound(omega) and max(abs(orientation[0]), abs(orientation[1]),
                                            abs(orientation[2]), abs(orientation[3])) > 0.0)
    r_ok = (within_bound(ref_position) and within_bound(ref_velocity)
            and within_bound(ref_acceleration) and abs(yaw_ref) <= INPUT_BOUND
            and abs(yaw_rate_ref) <= INPUT_BOUND)
    # An invalid reference: hold the current position, heading 0; an invalid state: at rest at
    # the reference position (hover thrust, zero torque, no integration).
    if not r_ok:
        ref_position = position if x_ok else _ZERO
        ref_velocity = ref_acceleration = _ZERO
        yaw_ref = yaw_rate_ref = 0.0
    if not x_ok:
        position, velocity, orientation, omega = ref_position, _ZERO, _IDENTITY, _ZERO

    step = math.isfinite(dt_s) and dt_s > 0.0
    if step and started and x_ok:
        # Derivative on the measurement, first-order low-pass (PX4 MPC_VELD_LP).
        alpha = dt_s / (dt_s + gains[DERIVATIVE_TIME_CONSTANT])
        for j in range(3):
            raw = (velocity[j] - last_velocity[j]) / dt_s
            accel_filtered[j] = accel_filtered[j] + alpha * (raw - accel_filtered[j])
    if x_ok or not started:
        for j in range(3):
            last_velocity[j] = velocity[j]

    v_sp = _limit_box((ref_velocity[0] + gains[POSITION_GAIN] * (ref_position[0] - position[0]),
                       ref_velocity[1] + gains[POSITION_GAIN + 1] * (ref_position[1]
                                                                     - position[1]),
                       ref_velocity[2] + gains[POSITION_GAIN + 2] * (ref_position[2]
                                                                     - position[2])),
                      gains, MAX_VELOCITY)
    error = (v_sp[0] - velocity[0], v_sp[1] - velocity[1], v_sp[2] - velocity[2])
    a_cmd = (ref_acceleration[0] + gains[VELOCITY_P] * error[0] + integral[0]
             - gains[VELOCITY_D] * accel_filtered[0],
             ref_acceleration[1] + gains[VELOCITY_P + 1] * error[1] + integral[1]
             - gains[VELOCITY_D + 1] * accel_filtered[1],
             ref_acceleration[2] + gains[VELOCITY_P + 2] * error[2] + integral[2]
             - gains[VELOCITY_D + 2] * accel_filtered[2])
    a = _limit_box(a_cmd, gains, MAX_ACCELERATION)
    f_x, f_y, f_z, tilt_limited = specific_thrust(a[0], a[1], a[2], gains[MAX_TILT])
    u1, roll_ref, pitch_ref, yaw_out = thrust_and_attitude(
        f_x, f_y, f_z, yaw_ref, orientation[0], orientation[1], orientation[2], orientation[3],
        gains[MAX_SPECIFIC_THRUST])

    if step and x_ok:
        asked = (f_x, f_y, f_z - GRAVITY_MPS2)
        dt_int = min(dt_s, gains[MAX_DT])
        for j in range(3):
            limit = gains[VELOCITY_INTEGRATOR_LIMIT + j]
            grown = min(max(integral[j] + gains[VELOCITY_I + j] * error[j] * dt_int, -limit),
                        limit)
            # Conditional integration: not while the error pushes into a limit, and (after a
            # clipped allocation) not away from zero.
            shortfall = a_cmd[j] - asked[j]  # non-zero where a limit acted (beyond rounding)
            into_limit = abs(shortfall) > 1e-9 and error[j] * shortfall > 0.0
            winding = was_saturated and abs(grown) > abs(integral[j])
            if not (into_limit or winding):
                integral[j] = grown

    thrust = gains[MASS] * (u1 if x_ok else GRAVITY_MPS2)
    q_ref = quaternion_from_euler(roll_ref, pitch_ref, yaw_out)
    torque = out[TORQUE:TORQUE + 3]
    attitude_ok, rate_ok = attitude_rate_step(
        attitude_gains, dt_s, rate_started, x_ok, orientation, omega, q_ref, yaw_rate_ref,
        was_saturated, attitude_integral, last_rate, rate_setpoint, torque)
    # Allocation with per-rotor clamping (as vehicle.allocate).
    rotors = rotor_thrust_components(gains[ARM_LENGTH], gains[MOMENT_RATIO], thrust, torque[0],
                                     torque[1], torque[2])
    saturated = False
    for j in range(4):
        clamped = min(max(rotors[j], gains[ROTOR_THRUST_MIN]), gains[ROTOR_THRUST_MAX])
        saturated = saturated or abs(clamped - rotors[j]) > 1e-9
        out[ROTOR_THRUST + j] = clamped

    out[THRUST] = thrust
    for j in range(4):
        out[ATTITUDE_REFERENCE + j] = q_ref[j]
    euler_ref = (roll_ref, pitch_ref, yaw_out)
    for j in range(3):
        out[EULER_REFERENCE + j] = euler_ref[j]
    if x_ok:
        for j in range(3):
            out[SLIDING_SURFACE + j] = velocity[j] - v_sp[j]
            out[SLIDING_SURFACE + 3 + j] = omega[j] - rate_setpoint[j]
    return saturated, tilt_limited or not x_ok or not r_ok, attitude_ok, rate_ok


@kernel
def _vec3(row: np.ndarray) -> tuple[float, float, float]:
    return row[0], row[1], row[2]


@kernel
def _cascaded_pid(gains: np.ndarray, attitude_gains: np.ndarray, dt_s: float,
                  started: np.ndarray, rate_started: np.ndarray, position: np.ndarray,
                  velocity: np.ndarray, orientation: np.ndarray, omega: np.ndarray,
                  ref_position: np.ndarray, ref_velocity: np.ndarray,
                  ref_acceleration: np.ndarray, yaw_ref: np.ndarray, yaw_rate_ref: np.ndarray,
                  integral: np.ndarray, accel_filtered: np.ndarray, last_velocity: np.ndarray,
                  saturated: np.ndarray, attitude_integral: np.ndarray, last_rate: np.ndarray,
                  rate_setpoint: np.ndarray, attitude_invalid: np.ndarray,
                  rate_invalid: np.ndarray, out: np.ndarray, flags: np.ndarray) -> None:
    """:func:`cascaded_pid_step` for the B vehicles (rows)."""
    b = gains.shape[0]
    if not (position.shape == velocity.shape == omega.shape == ref_position.shape
            == ref_velocity.shape == ref_acceleration.shape == (b, 3)
            and orientation.shape == (b, 4) and yaw_ref.shape == yaw_rate_ref.shape == (b,)):
        raise ValueError("CascadedPIDController.update: (B, 3) vectors, (B, 4) quaternions "
                         "and (B,) yaw references expected")
    for i in range(b):
        q = orientation[i]
        saturated[i], flags[i, GUARDED], attitude_ok, rate_ok = cascaded_pid_step(
            gains[i], attitude_gains[i], dt_s, started[0], rate_started[0], _vec3(position[i]),
            _vec3(velocity[i]), (q[0], q[1], q[2], q[3]), _vec3(omega[i]),
            _vec3(ref_position[i]), _vec3(ref_velocity[i]), _vec3(ref_acceleration[i]),
            yaw_ref[i], yaw_rate_ref[i], integral[i], accel_filtered[i], last_velocity[i],
            saturated[i], attitude_integral[i], last_rate[i], rate_setpoint[i], out[i])
        flags[i, SATURATED] = saturated[i]
        attitude_invalid[i], rate_invalid[i] = not attitude_ok, not rate_ok
    started[0] = rate_started[0] = True


class CascadedPIDController:
    """The cascaded PID for B vehicles (one parameter set each). Implements
    :class:`~.interface.Controller`; see the module docstring for the law.

    :meth:`update` is a thin wrapper over the compiled kernel, which updates the state arrays
    (:attr:`integral`, the filter, the attitude/rate loops' in :attr:`attitude`) in place."""

    def __init__(self, params: list[CascadedPIDParams]) -> None:
        if not params:
            raise ValueError("CascadedPIDController: need at least one parameter set")
        self.params = params
        self.gain_rows = gain_rows(params)
        """(B, :data:`GAIN_COLUMNS`) gains, limits and vehicle model the kernel reads."""
        self.attitude = AttitudeRateController([p.attitude for p in params],
                                               [p.vehicle for p in params])
        b = len(params)
        self.integral = np.zeros((b, 3))
        """Velocity-loop integral term I [m/s²] (B, 3), world ENU."""
        self._accel_filtered = np.zeros((b, 3))
        self._last_velocity = np.zeros((b, 3))
        self._started = np.zeros(1, dtype=bool)  # _last_velocity holds a previous step's
        self._last_t: float | None = None
        self._saturated = np.zeros(b, dtype=bool)
        # Compile the kernel (or load it from the cache) now rather than in the first control
        # step, which a real-time loop must not wait for.
        zero = np.zeros((b, 3))
        self.update(0.0, VehicleState(zero, zero, np.tile([1.0, 0.0, 0.0, 0.0], (b, 1)), zero),
                    ReferenceSample(zero, zero, zero, np.zeros(b), np.zeros(b)))
        self.reset()

    @property
    def size(self) -> int:
        """Number of vehicles B."""
        return len(self.params)

    def reset(self) -> None:
        """Zero the integrators and filters and forget the time base (a new flight)."""
        for state in (self.integral, self._accel_filtered, self._last_velocity, self._started,
                      self._saturated):
            state[:] = 0
        self._last_t = None
        self.attitude.reset()

    def update(self, t_s: float, state: VehicleState, reference: ReferenceSample) -> ControlOutput:
        """One control step at time ``t_s`` [s] (see the module docstring)."""
        dt = 0.0  # first call, or a non-finite stamp (which does not become the time base)
        if math.isfinite(t_s):
            dt = 0.0 if self._last_t is None else t_s - self._last_t
            self._last_t = t_s
        b = self.size
        out = np.zeros((b, OUTPUT_COLUMNS))
        flags = np.empty((b, 2), dtype=bool)
        att = self.attitude
        _cascaded_pid(self.gain_rows, att.gain_rows, float(dt), self._started, att.started,
                      float_array(state.position_m), float_array(state.velocity_mps),
                      float_array(state.orientation_wxyz),
                      float_array(state.angular_velocity_radps),
                      float_array(reference.position_m), float_array(reference.velocity_mps),
                      float_array(reference.acceleration_mps2), float_array(reference.yaw_rad),
                      float_array(reference.yaw_rate_radps), self.integral,
                      self._accel_filtered, self._last_velocity, self._saturated, att.integral,
                      att.last_rate, att.rate_setpoint, att.attitude_invalid, att.rate_invalid,
                      out, flags)
        return ControlOutput(  # positional: a third of the keyword call's cost
            out[_THRUST_N],
            out[_TORQUE_NM],
            out[_ROTOR_THRUST_N],
            out[_ATTITUDE_REFERENCE],
            out[_EULER_REFERENCE],
            out[_DISTURBANCE_ESTIMATE],
            out[_SLIDING_SURFACE],
            out[_SLACK],
            flags[_SATURATED],
            flags[_GUARDED])
