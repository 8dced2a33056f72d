"""The simulated autopilot's onboard control: a :class:`FlightTarget` → four rotor thrusts [N].

Per physics step, on the *true* state (the double's estimator is perfect; frames ENU/FLU):

* attitude and body rates: PX4's attitude P + rate PID,
  :class:`~adaptive_smc.core.controllers.attitude_rate.AttitudeRateController` (its default
  gains), with the target's body rates added to the attitude loop's rate setpoint as a
  feed-forward (ArduPilot's ``input_quaternion(q, ang_vel)``), or flown alone in rate mode.
  The attitude loop runs at :data:`ATTITUDE_LOOP_HZ` (PX4's ``mc_att_control`` runs at the
  attitude estimate's rate, typically 250 Hz), the rate loop at every physics step;
* collective thrust, *thrust semantics*: the normalised throttle through the simulated
  propulsion's :class:`~.thrust_model.ThrustModel` (:func:`.params.thrust_model`);
* collective thrust, *climb-rate semantics* (ArduPilot's climb-rate mode, hold and land): the
  z cascade of ArduPilot's ``AC_PosControl`` — an altitude target integrated from the climb
  rate (``set_pos_target_U_from_climb_rate``), altitude P ``PSC_POSZ_P`` = 1 1/s, vertical
  velocity P ``PSC_VELZ_P`` = 5 1/s plus an integrator (2 1/s², ±2 m/s²; assumed — ArduPilot
  integrates the acceleration error instead), and thrust ``m (g + a) / (cos φ cos θ)`` with the
  true mass (ArduPilot learns the hover throttle, ``MOT_THST_HOVER``);
* allocation to the rotors by :func:`~adaptive_smc.core.vehicle.allocate` (per-rotor clamping);
  its saturation flag freezes the rate integrators at the next step (anti-windup).

On the ground (armed, not taken off) :meth:`OnboardController.ground` resets every integrator
and target each step, as ArduCopter's ``make_safe_ground_handling`` does.
"""

from __future__ import annotations

import numpy as np

from ...core.controllers.attitude_rate import AttitudeRateController, AttitudeRateParams
from ...core.plant.rigid_body import OMEGA, POS, QUAT, VEL
from ...core.vehicle import GRAVITY_MPS2, VehicleParams, allocate
from ..thrust_model import ThrustModel
from .setpoint import FlightTarget

ALTITUDE_P = 1.0
"""Altitude error → climb rate [1/s] (ArduPilot ``PSC_POSZ_P``)."""
CLIMB_RATE_P = 5.0
"""Climb-rate error → vertical acceleration [1/s] (ArduPilot ``PSC_VELZ_P``)."""
CLIMB_RATE_I = 2.0
"""Integral of the climb-rate error [1/s²] (assumed)."""
CLIMB_INTEGRATOR_LIMIT_MPS2 = 2.0
"""Bound of that integral [m/s²] (assumed)."""
ATTITUDE_LOOP_HZ = 250.0
"""Rate of the attitude loop [Hz]; its rate setpoint is held in between."""
MIN_TILT_COS = 0.5
"""Tilt compensation ``1 / (cos φ cos θ)`` is limited to 2 (60° of tilt)."""


class OnboardController:
    """Attitude, rate and vertical loops of one simulated vehicle (module docstring).

    Args:
        vehicle: the true vehicle (mass, inertia, allocation).
        propulsion: the simulated throttle → thrust map.
        attitude: gains of the attitude and rate loops.
    """

    def __init__(self, vehicle: VehicleParams, propulsion: ThrustModel,
                 attitude: AttitudeRateParams | None = None) -> None:
        self.vehicle = vehicle
        self.propulsion = propulsion
        self._attitude = AttitudeRateController([attitude or AttitudeRateParams()], [vehicle])
        self._altitude_target_m: float | None = None
        self._climb_integral = 0.0
        self._saturated = np.zeros(1, dtype=bool)
        self._rate_sp: np.ndarray | None = None
        self._since_attitude_s = 0.0
        self.thrust_n = 0.0
        """Collective thrust asked at the last step [N] (before the rotor limits)."""

    def ground(self) -> np.ndarray:
        """On the ground: reset every loop; no thrust (4,) [N]."""
        self._attitude.reset()
        self._altitude_target_m = None
        self._climb_integral = 0.0
        self._saturated[:] = False
        self._rate_sp = None
        self.thrust_n = 0.0
        return np.zeros(4)

    def _climb_thrust_n(self, state: np.ndarray, climb_rate_mps: float, dt_s: float,
                        tilt_cos: float) -> float:
        z, vz = float(state[POS][2]), float(state[VEL][2])
        if self._altitude_target_m is None:  # entering climb-rate control: hold from here
            self._altitude_target_m = z
            self._climb_integral = 0.0
        self._altitude_target_m += climb_rate_mps * dt_s
        rate_error = climb_rate_mps + ALTITUDE_P * (self._altitude_target_m - z) - vz
        self._climb_integral = float(np.clip(self._climb_integral + CLIMB_RATE_I * rate_error
                                             * dt_s, -CLIMB_INTEGRATOR_LIMIT_MPS2,
                                             CLIMB_INTEGRATOR_LIMIT_MPS2))
        accel = CLIMB_RATE_P * rate_error + self._climb_integral
        thrust = self.vehicle.mass_kg * (GRAVITY_MPS2 + accel) / max(tilt_cos, MIN_TILT_COS)
        return float(np.clip(thrust, 0.0, self.propulsion.available_thrust_n()))

    def _rate_setpoint(self, state: np.ndarray, target: FlightTarget, dt_s: float) -> np.ndarray:
        """Body-rate setpoint (1, 3) [rad/s]: the target's rates, or the attitude loop's
        (recomputed at :data:`ATTITUDE_LOOP_HZ`) plus the target's feed-forward."""
        if target.attitude_wxyz is None:
            self._rate_sp = None
            return target.body_rates_radps[None, :]
        self._since_attitude_s += dt_s
        if self._rate_sp is None or self._since_attitude_s >= 1.0 / ATTITUDE_LOOP_HZ - 1e-9:
            self._rate_sp = self._attitude.attitude_to_rate(state[None, QUAT],
                                                            target.attitude_wxyz[None, :])
            self._since_attitude_s = 0.0
        return self._rate_sp + target.body_rates_radps[None, :]

    def rotor_thrusts(self, state: np.ndarray, target: FlightTarget, dt_s: float) -> np.ndarray:
        """Rotor thrust commands (4,) [N] that fly ``target`` from the true ``state`` (17,)."""
        rate_sp = self._rate_setpoint(state, target, dt_s)
        torque = self._attitude.rate_to_torque(dt_s, state[None, OMEGA], rate_sp,
                                               self._saturated)
        if target.throttle is None:
            _, x, y, _ = state[QUAT]
            tilt_cos = 1.0 - 2.0 * (x * x + y * y)  # R[2, 2] = cos φ cos θ
            thrust = self._climb_thrust_n(state, target.climb_rate_mps, dt_s, tilt_cos)
        else:
            self._altitude_target_m = None
            thrust = self.propulsion.thrust_from_throttle(target.throttle)
        self.thrust_n = thrust
        alloc = allocate(self.vehicle, np.array([thrust]), torque)
        self._saturated = alloc.saturated
        return alloc.rotor_thrust_n[0]
