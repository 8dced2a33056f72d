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
5. allocation to rotor thrusts with per-rotor clamping (:func:`~adaptive_smc.core.vehicle.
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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..numeric import BATCH
from ..rotations import quaternion_from_euler_ops
from ..vehicle import GRAVITY_MPS2, VehicleParams, allocate
from .asmc import INPUT_BOUND
from .attitude_rate import AttitudeRateController, AttitudeRateParams
from .interface import ControlOutput, ReferenceSample, VehicleState
from .thrust_vector import attitude_and_thrust, limit_tilt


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


_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def _limit_horizontal(x: np.ndarray, y: np.ndarray, limit: np.ndarray) -> tuple:
    """(x, y) scaled so that its norm is at most ``limit`` (all (B,))."""
    norm = np.sqrt(x * x + y * y)
    scale = np.minimum(1.0, limit / np.maximum(norm, 1e-12))
    return x * scale, y * scale


class CascadedPIDController:
    """The cascaded PID for B vehicles (one parameter set each). Implements
    :class:`~.interface.Controller`; see the module docstring for the law."""

    def __init__(self, params: list[CascadedPIDParams]) -> None:
        if not params:
            raise ValueError("CascadedPIDController: need at least one parameter set")
        def rows(name: str) -> np.ndarray:
            return np.array([getattr(p, name) for p in params], dtype=float)
        self.params = params
        self._kp, self._kv = rows("position_gain"), rows("velocity_p")
        self._ki, self._kd = rows("velocity_i"), rows("velocity_d")
        self._int_limit = rows("velocity_integrator_limit")
        self._cutoff_hz = rows("velocity_derivative_cutoff_hz")[:, None]
        self._vel_xy, self._vel_up, self._vel_down = (
            rows(n) for n in ("max_velocity_horizontal_mps", "max_velocity_up_mps",
                              "max_velocity_down_mps"))
        self._acc_xy, self._acc_up, self._acc_down = (
            rows(n) for n in ("max_acceleration_horizontal_mps2", "max_acceleration_up_mps2",
                              "max_acceleration_down_mps2"))
        self._max_tilt = rows("max_tilt_rad")
        self._max_dt = rows("max_dt_s")
        vehicles = [p.vehicle for p in params]
        self._mass = np.array([v.mass_kg for v in vehicles])
        self._u1_max = np.array([4.0 * v.rotor_thrust_max_n / v.mass_kg for v in vehicles])
        # Flights sharing a vehicle model are allocated together.
        self._allocation_groups = [(v, np.array([w == v for w in vehicles]))
                                   for v in dict.fromkeys(vehicles)]
        self.attitude = AttitudeRateController([p.attitude for p in params], vehicles)
        b = len(params)
        self.integral = np.zeros((b, 3))
        """Velocity-loop integral term I [m/s²] (B, 3), world ENU."""
        self._accel_filtered = np.zeros((b, 3))
        self._last_velocity: np.ndarray | None = None
        self._last_t: float | None = None
        self._saturated = np.zeros(b, dtype=bool)

    @property
    def size(self) -> int:
        """Number of vehicles B."""
        return len(self.params)

    def reset(self) -> None:
        """Zero the integrators and filters and forget the time base (a new flight)."""
        self.integral[:] = 0.0
        self._accel_filtered[:] = 0.0
        self._last_velocity = None
        self._last_t = None
        self._saturated[:] = False
        self.attitude.reset()

    def _inputs(self, state: VehicleState, reference: ReferenceSample) -> tuple:
        """State, reference and the (B,) masks of valid state / valid reference.

        An invalid state is replaced by "at rest at the reference position" (so the
        translational loop asks for hover), an invalid reference by "hold the current position,
        heading 0" — the substitutes the ASMC uses."""
        p, v = np.asarray(state.position_m, float), np.asarray(state.velocity_mps, float)
        q = np.asarray(state.orientation_wxyz, float)
        omega = np.asarray(state.angular_velocity_radps, float)
        ref = [np.asarray(a, float) for a in (reference.position_m, reference.velocity_mps,
                                              reference.acceleration_mps2)]
        yaw = np.asarray(reference.yaw_rad, float)
        yaw_rate = np.asarray(reference.yaw_rate_radps, float)
        def ok(*arrays: np.ndarray) -> np.ndarray:
            return np.all([(np.abs(a) <= INPUT_BOUND).all(axis=1) for a in arrays], axis=0)
        x_ok = ok(p, v, q, omega) & (np.abs(q).max(axis=1) > 0.0)
        r_ok = ok(*ref, yaw[:, None], yaw_rate[:, None])
        hold = np.where(x_ok[:, None], p, 0.0)
        ref = [np.where(r_ok[:, None], ref[0], hold)] + [np.where(r_ok[:, None], a, 0.0)
                                                         for a in ref[1:]]
        yaw, yaw_rate = np.where(r_ok, yaw, 0.0), np.where(r_ok, yaw_rate, 0.0)
        p = np.where(x_ok[:, None], p, ref[0])
        v = np.where(x_ok[:, None], v, 0.0)
        q = np.where(x_ok[:, None], q, _IDENTITY)
        omega = np.where(x_ok[:, None], omega, 0.0)
        return (p, v, q, omega), (*ref, yaw, yaw_rate), x_ok, r_ok

    def update(self, t_s: float, state: VehicleState, reference: ReferenceSample) -> ControlOutput:
        """One control step at time ``t_s`` [s] (see the module docstring)."""
        (p, v, q, omega), (p_r, v_r, a_r, yaw_r, yaw_rate_r), x_ok, r_ok = self._inputs(
            state, reference)
        dt = 0.0  # first call, or a non-finite stamp (which does not become the time base)
        if math.isfinite(t_s):
            dt = 0.0 if self._last_t is None else t_s - self._last_t
            self._last_t = t_s
        step = math.isfinite(dt) and dt > 0.0
        if step and self._last_velocity is not None:
            # Derivative on the measurement, first-order low-pass (PX4 MPC_VELD_LP).
            raw = (v - self._last_velocity) / dt
            alpha = dt / (dt + 1.0 / (2.0 * math.pi * self._cutoff_hz))
            filtered = self._accel_filtered + alpha * (raw - self._accel_filtered)
            self._accel_filtered = np.where(x_ok[:, None], filtered, self._accel_filtered)
        self._last_velocity = (v if self._last_velocity is None
                               else np.where(x_ok[:, None], v, self._last_velocity))

        v_sp = v_r + self._kp * (p_r - p)
        v_sp[:, 0], v_sp[:, 1] = _limit_horizontal(v_sp[:, 0], v_sp[:, 1], self._vel_xy)
        v_sp[:, 2] = np.clip(v_sp[:, 2], -self._vel_down, self._vel_up)
        error = v_sp - v
        a_cmd = a_r + self._kv * error + self.integral - self._kd * self._accel_filtered
        a = a_cmd.copy()
        a[:, 0], a[:, 1] = _limit_horizontal(a[:, 0], a[:, 1], self._acc_xy)
        a[:, 2] = np.clip(a[:, 2], -self._acc_down, self._acc_up)
        f_x, f_y, f_z, tilt_limited = limit_tilt(BATCH, a[:, 0], a[:, 1], a[:, 2],
                                                 self._max_tilt)
        u1, euler_ref = attitude_and_thrust(BATCH, f_x, f_y, f_z, yaw_r, list(q.T), self._u1_max)

        if step:
            asked = np.stack([f_x, f_y, f_z - GRAVITY_MPS2], axis=1)
            dt_int = np.minimum(dt, self._max_dt)[:, None]
            grown = np.clip(self.integral + self._ki * error * dt_int,
                            -self._int_limit, self._int_limit)
            # Conditional integration: not while the error pushes into a limit, and (after a
            # clipped allocation) not away from zero.
            shortfall = a_cmd - asked  # non-zero where a limit acted (beyond rounding)
            into_limit = (np.abs(shortfall) > 1e-9) & (error * shortfall > 0.0)
            winding = self._saturated[:, None] & (np.abs(grown) > np.abs(self.integral))
            hold = into_limit | winding | ~x_ok[:, None]
            self.integral = np.where(hold, self.integral, grown)

        thrust = self._mass * np.where(x_ok, u1, GRAVITY_MPS2)
        attitude_ref = np.stack(quaternion_from_euler_ops(BATCH, *euler_ref), axis=1)
        q_in = np.where(x_ok[:, None], q, np.nan)  # the attitude loop zeroes those torques
        torque = self.attitude.update(dt, q_in, omega, attitude_ref, yaw_rate_r,
                                      self._saturated)
        rotors = np.empty((self.size, 4))
        saturated = np.zeros(self.size, dtype=bool)
        for vehicle, members in self._allocation_groups:
            allocation = allocate(vehicle, thrust[members], torque[members])
            rotors[members] = allocation.rotor_thrust_n
            saturated[members] = allocation.saturated
        self._saturated = saturated

        b = self.size
        surface = np.concatenate([v - v_sp, omega - self.attitude.rate_setpoint], axis=1)
        return ControlOutput(
            thrust_n=thrust,
            torque_nm=torque,
            rotor_thrust_n=rotors,
            attitude_reference_wxyz=attitude_ref,
            euler_reference_rad=np.stack(euler_ref, axis=1),
            disturbance_estimate=np.zeros((b, 6)),
            sliding_surface=np.where(x_ok[:, None], surface, 0.0),
            slack=np.zeros((b, 2)),
            saturated=saturated.copy(),
            guarded=tilt_limited | ~x_ok | ~r_ok,
        )
