"""PX4-style multicopter attitude and body-rate loops, batched over B flights.

Attitude loop (PX4 ``src/modules/mc_att_control/AttitudeControl/AttitudeControl.cpp``, after
D. Brescianini, M. Hehn, R. D'Andrea, "Nonlinear quadrocopter attitude control", technical
report, ETH Zürich, 2013, §3): the attitude error is split into a *reduced* part — the shortest
rotation that takes the current body z axis onto the desired one (what moves the thrust) —
and the remaining rotation about the desired body z axis (yaw), which is scaled by the yaw
weight ``w ∈ [0, 1]`` so that roll/pitch are corrected first for large errors:

    q_red = shortest(R e_z → R_d e_z) ⊗ q          (tilt-only desired attitude)
    q_mix = q_red⁻¹ ⊗ q_d = [cos(α/2), 0, 0, sin(α/2)]   (rotation α about body z)
    q_w   = q_red ⊗ [cos(w α/2), 0, 0, sin(w α/2)]
    q_e   = q⁻¹ ⊗ q_w (w ≥ 0),   ω_sp = K ∘ 2 vec(q_e) + ψ̇_ff Rᵀ e_z,   clipped per axis

``2 vec(q_e) = 2 sin(θ_e/2) n_e`` is Brescianini's error vector; PX4 divides the yaw gain by the
yaw weight so that the *small-error* yaw gain is ``K_ψ`` (``setProportionalGain``), and so do we.
When the two z axes are opposite (a 180° tilt error) the shortest rotation is undefined and the
full attitude error is used (PX4 does the same).

Rate loop (PX4 ``src/lib/rate_control/rate_control.cpp``): PID on the body-rate error with the
derivative on the measurement (no derivative kick when the setpoint steps),

    α_cmd = K_P ∘ (ω_sp − ω) + I − K_D ∘ ω̇,      τ = J ∘ α_cmd,

ω̇ the backward difference of successive measured rates. Anti-windup (K. J. Åström,
T. Hägglund, *Advanced PID Control*, ISA 2006, §3.5 "integrator windup": clamping and
conditional integration): the integrator is clamped to ±``rate_integrator_limit``; while the
previous allocation saturated, each axis may only integrate towards zero (freeze unless
unwinding) — PX4 does the same per axis and sign from the allocator's saturation flags; our
allocation reports one flag per flight. As in PX4, the integration gain fades with the rate
error, ``max(0, 1 − (e/400°/s)²)``, so a large transient does not wind the integrator up.

Units and the mapping to PX4's parameters. PX4's rate loop outputs a *normalised* torque
(±1 ≈ the largest torque the mixer can give about that axis, τ_max), so its gains are in
"actuator per rad/s". Ours output an angular acceleration that is multiplied by the model
inertia J, so the gains are physical — ``rate_p`` [1/s], ``rate_i`` [1/s²], ``rate_d`` [–],
``rate_integrator_limit`` [rad/s²] — and transfer between vehicles with their control
bandwidth rather than with their actuator authority. Approximately
``K_ours = K_PX4 · τ_max / J``. For the default vehicle (l = 0.25 m, F_max = 4.5 N,
ρ = 0.0165 m, J = (0.01, 0.01, 0.018) kg·m²) τ_max/J ≈ 112 rad/s² (roll, pitch: l F_max / J_x)
and ≈ 8.3 rad/s² (yaw: 2 ρ F_max / J_z), so PX4's defaults MC_ROLLRATE_P = 0.15,
MC_ROLLRATE_I = 0.2, MC_ROLLRATE_D = 0.003, MC_RR_INT_LIM = 0.3 correspond to ≈ 17 1/s,
22 1/s², 0.34, 34 rad/s². The attitude gains (MC_ROLL_P, MC_PITCH_P, MC_YAW_P [1/s]), the yaw
weight (MC_YAW_WEIGHT) and the rate limits (MC_ROLLRATE_MAX, … in °/s in PX4) are already
physical and map one to one. Our defaults (see :class:`AttitudeRateParams`) were tuned on this
package's plant (motor lag 30 ms, 100 Hz control): see the class docstring.

Frames: quaternions ``[w, x, y, z]`` world (ENU) ← body (FLU); rates and torques body FLU.
Every input component must be finite and within ±:data:`~.asmc.INPUT_BOUND`; a flight whose
input is not gets a zero output, keeps its controller state, and is flagged in
:attr:`AttitudeRateController.attitude_invalid` / :attr:`AttitudeRateController.rate_invalid`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..rotations import quat_multiply, quat_to_matrix
from ..vehicle import VehicleParams
from .asmc import INPUT_BOUND

INTEGRATOR_FADE_RATE_RADPS = math.radians(400.0)
"""Rate error at which the integration gain has faded to zero (PX4 rate_control.cpp) [rad/s]."""

MAX_INTEGRATION_STEP_S = 0.05
"""Longest step the rate integrator integrates (a stalled input does not wind it up) [s]."""

_CONJUGATE = np.array([1.0, -1.0, -1.0, -1.0])
_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


@dataclass(frozen=True)
class AttitudeRateParams:
    """Gains and limits of the attitude and rate loops for one vehicle (axes roll, pitch, yaw).

    Defaults, tuned on the simulated plant (default :class:`~adaptive_smc.core.vehicle.
    VehicleParams`, 30 ms motors, 100 Hz odometry and control, no transport delay):

    * rate loop roll/pitch: ``rate_p`` = 25 1/s, ``rate_d`` = 0.15 — with J ω̇ = τ and the
      first-order motor the closed rate loop is ``K_P/(τ_m s² + (1 + K_D) s + K_P)``, here
      ω_n ≈ 29 rad/s, ζ ≈ 0.66 (PX4's 0.15 and 0.003 scaled by τ_max/J ≈ 112 would give 17 and
      0.34: measured on this plant, P = 18 lets a 20° step overshoot by 2.4° with the attitude
      gain below, P = 25 by 0.2°); ``rate_i`` = 30 1/s² (zero at 1.2 rad/s, PX4's I/P is
      1.3 1/s); integrator limit 30 rad/s² (≈ 0.3 N·m, PX4's 0.3 of τ_max);
    * yaw rate: ``rate_p`` = 6 1/s, ``rate_i`` = 4 1/s², no D, limit 4 rad/s² — the yaw
      authority of this vehicle is small (±7 rad/s² at hover thrust) and the per-rotor clamping
      of the allocation would corrupt roll, pitch and thrust when yaw saturates;
    * attitude: ``attitude_gain`` = (8, 8, 2.8) 1/s (PX4 MC_ROLL_P = MC_PITCH_P = 6.5, raised:
      a 20° roll or pitch error settles to < 1° in 0.19 s, overshoot 0.2°; a 20° yaw error in
      0.62 s; MC_YAW_P = 2.8), yaw weight 0.4
      (MC_YAW_WEIGHT), rate limits 220, 220, 200 °/s (MC_ROLLRATE_MAX, MC_PITCHRATE_MAX,
      MC_YAWRATE_MAX).

    Attributes:
        attitude_gain: attitude P per axis [1/s] (PX4 MC_ROLL_P, MC_PITCH_P, MC_YAW_P).
        yaw_weight: priority of the yaw error against roll/pitch, 0…1 (PX4 MC_YAW_WEIGHT).
        max_rate_radps: body-rate setpoint limits [rad/s] (PX4 MC_*RATE_MAX).
        rate_p: angular acceleration per rate error [1/s] (PX4 MC_*RATE_P · τ_max/J).
        rate_i: integral gain [1/s²] (PX4 MC_*RATE_I · τ_max/J).
        rate_d: angular acceleration per measured angular acceleration [–]
            (PX4 MC_*RATE_D · τ_max/J).
        rate_integrator_limit: bound on the integral term [rad/s²] (PX4 MC_*R_INT_LIM · τ_max/J).
    """

    attitude_gain: tuple[float, float, float] = (8.0, 8.0, 2.8)
    yaw_weight: float = 0.4
    max_rate_radps: tuple[float, float, float] = (math.radians(220.0), math.radians(220.0),
                                                  math.radians(200.0))
    rate_p: tuple[float, float, float] = (25.0, 25.0, 6.0)
    rate_i: tuple[float, float, float] = (30.0, 30.0, 4.0)
    rate_d: tuple[float, float, float] = (0.15, 0.15, 0.0)
    rate_integrator_limit: tuple[float, float, float] = (30.0, 30.0, 4.0)


def _valid_rows(*arrays: np.ndarray) -> np.ndarray:
    """(B,) True where every component of every (B, k) array is finite and ≤ INPUT_BOUND."""
    ok = np.ones(arrays[0].shape[0], dtype=bool)
    for a in arrays:
        ok &= (np.abs(a) <= INPUT_BOUND).all(axis=1)  # False for NaN too
    return ok


def _unit(q: np.ndarray, ok: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit quaternions (identity where invalid or zero) and the mask without the zero ones.
    Scaled by the largest component first, so any finite quaternion normalises."""
    q = np.where(ok[:, None], q, _IDENTITY)
    scale = np.max(np.abs(q), axis=1, keepdims=True)
    ok = ok & (scale[:, 0] > 0.0)
    q = np.where(ok[:, None], q / np.where(ok[:, None], scale, 1.0), _IDENTITY)
    return q / np.linalg.norm(q, axis=1, keepdims=True), ok


def _canonical(q: np.ndarray) -> np.ndarray:
    """q or −q (the same rotation), whichever has its first non-negligible component positive:
    w ≥ 0, and a deterministic axis for a 180° rotation (w = 0) as in PX4's
    ``matrix::Quaternion::canonical``."""
    first = np.argmax(np.abs(q) > 1e-12, axis=1)
    sign = np.where(q[np.arange(q.shape[0]), first] < 0.0, -1.0, 1.0)
    return q * sign[:, None]


def _shortest_rotation(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Quaternion of the shortest rotation taking unit vector a onto b (B, 3), and a (B,) mask
    of where it is defined (not where a = −b)."""
    q = np.concatenate([1.0 + np.sum(a * b, axis=1, keepdims=True), np.cross(a, b)], axis=1)
    norm = np.linalg.norm(q, axis=1, keepdims=True)
    defined = norm[:, 0] > 1e-6
    return q / np.where(defined[:, None], norm, 1.0), defined


class AttitudeRateController:
    """PX4's mc_att_control + mc_rate_control for B vehicles, torques in N·m (module docstring).

    Args:
        params: one :class:`AttitudeRateParams` per flight (B = ``len(params)``).
        vehicle: the controller's model of each vehicle (its inertia scales the torques).
    """

    def __init__(self, params: list[AttitudeRateParams], vehicle: list[VehicleParams]) -> None:
        if not params or len(params) != len(vehicle):
            raise ValueError("AttitudeRateController: need one vehicle per parameter set "
                             "and at least one")
        for p in params:
            if not 0.0 <= p.yaw_weight <= 1.0:
                raise ValueError(f"yaw_weight: {p.yaw_weight}; allowed: 0 … 1")
        def rows(name: str) -> np.ndarray:
            return np.array([getattr(p, name) for p in params], dtype=float)
        self.params = params
        self._yaw_weight = rows("yaw_weight")[:, None]
        gain = rows("attitude_gain")
        # PX4 AttitudeControl::setProportionalGain: K_ψ / w keeps the small-error yaw gain K_ψ.
        gain[:, 2] /= np.where(self._yaw_weight[:, 0] > 1e-4, self._yaw_weight[:, 0], 1.0)
        self._attitude_gain = gain
        self._max_rate = rows("max_rate_radps")
        self._kp, self._ki, self._kd = rows("rate_p"), rows("rate_i"), rows("rate_d")
        self._int_limit = rows("rate_integrator_limit")
        self._inertia = np.array([v.inertia_kgm2 for v in vehicle], dtype=float)
        b = len(params)
        self.integral = np.zeros((b, 3))
        """Integral term I [rad/s²] (B, 3)."""
        self._last_rate: np.ndarray | None = None
        self.rate_setpoint = np.zeros((b, 3))
        """The last body-rate setpoint of :meth:`attitude_to_rate` [rad/s] (B, 3)."""
        self.attitude_invalid = np.zeros(b, dtype=bool)
        """(B,) True where the last :meth:`attitude_to_rate` input was invalid (output zeroed)."""
        self.rate_invalid = np.zeros(b, dtype=bool)
        """(B,) True where the last :meth:`rate_to_torque` input was invalid (output zeroed)."""

    @property
    def size(self) -> int:
        """Number of vehicles B."""
        return len(self.params)

    def reset(self) -> None:
        """Zero the integrators and forget the previous rate (start of a new flight)."""
        self.integral[:] = 0.0
        self.rate_setpoint[:] = 0.0
        self._last_rate = None
        self.attitude_invalid[:] = False
        self.rate_invalid[:] = False

    def attitude_to_rate(self, orientation_wxyz: np.ndarray, attitude_reference_wxyz: np.ndarray,
                         yaw_rate_ff_radps: np.ndarray | None = None) -> np.ndarray:
        """Body-rate setpoint (B, 3) [rad/s] FLU from attitude q and reference q_d (B, 4),
        world←body, plus an optional world-z yaw-rate feed-forward (B,) [rad/s]."""
        q, q_d = np.asarray(orientation_wxyz, float), np.asarray(attitude_reference_wxyz, float)
        ff = (np.zeros(q.shape[0]) if yaw_rate_ff_radps is None
              else np.asarray(yaw_rate_ff_radps, float))
        ok = _valid_rows(q, q_d, ff[:, None])
        q, ok = _unit(q, ok)
        q_d, ok = _unit(q_d, ok)
        r = quat_to_matrix(q)
        z, z_d = r[:, :, 2], quat_to_matrix(q_d)[:, :, 2]
        tilt, defined = _shortest_rotation(z, z_d)
        q_red = np.where(defined[:, None], quat_multiply(tilt, q), q_d)
        q_mix = _canonical(quat_multiply(q_red * _CONJUGATE, q_d))
        half = self._yaw_weight * np.arcsin(np.clip(q_mix[:, 3:4], -1.0, 1.0))
        yaw_part = np.concatenate([np.cos(half), np.zeros_like(half), np.zeros_like(half),
                                   np.sin(half)], axis=1)
        q_e = _canonical(quat_multiply(q * _CONJUGATE, quat_multiply(q_red, yaw_part)))
        rate = self._attitude_gain * 2.0 * q_e[:, 1:]
        rate += r[:, 2, :] * np.where(ok, ff, 0.0)[:, None]  # Rᵀ e_z: world z in body axes
        rate = np.clip(rate, -self._max_rate, self._max_rate)
        self.attitude_invalid = ~ok
        self.rate_setpoint = np.where(ok[:, None], rate, 0.0)
        return self.rate_setpoint.copy()

    def rate_to_torque(self, dt_s: float, angular_velocity_radps: np.ndarray,
                       rate_setpoint_radps: np.ndarray,
                       saturated: np.ndarray | None = None) -> np.ndarray:
        """Body torque (B, 3) [N·m] FLU for measured rates and setpoints (B, 3) [rad/s].

        Args:
            dt_s: time since the previous call [s]; the derivative and the integrator are
                skipped when it is not positive and finite; integration uses at most
                :data:`MAX_INTEGRATION_STEP_S`.
            saturated: (B,) True where the previous allocation clipped a rotor: those
                integrators may only unwind (anti-windup).
        """
        omega = np.asarray(angular_velocity_radps, float)
        setpoint = np.asarray(rate_setpoint_radps, float)
        ok = _valid_rows(omega, setpoint)
        omega = np.where(ok[:, None], omega, 0.0)
        error = np.where(ok[:, None], setpoint, 0.0) - omega
        step_ok = math.isfinite(dt_s) and dt_s > 0.0
        if step_ok and self._last_rate is not None:
            accel = (omega - self._last_rate) / dt_s
        else:
            accel = np.zeros_like(omega)
        command = self._kp * error + self.integral - self._kd * accel
        torque = np.where(ok[:, None], self._inertia * command, 0.0)

        if step_ok:
            fade = np.maximum(0.0, 1.0 - (error / INTEGRATOR_FADE_RATE_RADPS) ** 2)
            grown = self.integral + fade * self._ki * error * min(dt_s, MAX_INTEGRATION_STEP_S)
            grown = np.clip(grown, -self._int_limit, self._int_limit)
            hold = ~ok[:, None]
            if saturated is not None:
                # Conditional integration: while saturated, only moves towards zero are allowed.
                winding = np.abs(grown) > np.abs(self.integral)
                hold = hold | (np.asarray(saturated, bool)[:, None] & winding)
            self.integral = np.where(hold, self.integral, grown)
        self._last_rate = (omega if self._last_rate is None
                           else np.where(ok[:, None], omega, self._last_rate))
        self.rate_invalid = ~ok
        return torque

    def update(self, dt_s: float, orientation_wxyz: np.ndarray,
               angular_velocity_radps: np.ndarray, attitude_reference_wxyz: np.ndarray,
               yaw_rate_ff_radps: np.ndarray | None = None,
               saturated: np.ndarray | None = None) -> np.ndarray:
        """Both loops: torque (B, 3) [N·m] FLU; zero for a flight with any invalid input (its
        rate-loop state is then left as it was)."""
        rate_sp = self.attitude_to_rate(orientation_wxyz, attitude_reference_wxyz,
                                        yaw_rate_ff_radps)
        rate_sp[self.attitude_invalid] = np.nan  # the rate loop then skips those flights
        return self.rate_to_torque(dt_s, angular_velocity_radps, rate_sp, saturated)
