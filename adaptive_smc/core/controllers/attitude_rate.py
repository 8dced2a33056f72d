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

Compiled (:mod:`adaptive_smc.core.jit`): the law is written once, for one vehicle —
:func:`attitude_law`, :func:`rate_law` and both in :func:`attitude_rate_step`, which the
cascaded PID's kernel calls too — and looped over the B vehicles by kernels that update the
controller's state arrays in place; the class methods only prepare the arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..jit import kernel
from ..rotations import quaternion_product
from ..vehicle import VehicleParams
from .asmc import INPUT_BOUND, within_bound

INTEGRATOR_FADE_RATE_RADPS = math.radians(400.0)
"""Rate error at which the integration gain has faded to zero (PX4 rate_control.cpp) [rad/s]."""

MAX_INTEGRATION_STEP_S = 0.05
"""Longest step the rate integrator integrates (a stalled input does not wind it up) [s]."""

# Columns of one vehicle's row in AttitudeRateController.gain_rows (each axis triple x, y, z).
ATTITUDE_GAIN = 0  # attitude P [1/s], the yaw gain already divided by the yaw weight
YAW_WEIGHT = 3
MAX_RATE = 4
RATE_P = 7
RATE_I = 10
RATE_D = 13
RATE_INTEGRATOR_LIMIT = 16
INERTIA = 19  # the model's (J_x, J_y, J_z) [kg·m²]
GAIN_COLUMNS = 22

_IDENTITY = (1.0, 0.0, 0.0, 0.0)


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


def gain_rows(params: list[AttitudeRateParams], vehicles: list[VehicleParams]) -> np.ndarray:
    """The (B, :data:`GAIN_COLUMNS`) parameter rows the compiled loops read (column constants
    above), one per flight."""
    rows = np.empty((len(params), GAIN_COLUMNS))
    for row, p, vehicle in zip(rows, params, vehicles):
        if not 0.0 <= p.yaw_weight <= 1.0:
            raise ValueError(f"yaw_weight: {p.yaw_weight}; allowed: 0 … 1")
        row[ATTITUDE_GAIN:ATTITUDE_GAIN + 3] = p.attitude_gain
        # PX4 AttitudeControl::setProportionalGain: K_ψ / w keeps the small-error yaw gain K_ψ.
        row[ATTITUDE_GAIN + 2] /= p.yaw_weight if p.yaw_weight > 1e-4 else 1.0
        row[YAW_WEIGHT] = p.yaw_weight
        for column, value in ((MAX_RATE, p.max_rate_radps), (RATE_P, p.rate_p),
                              (RATE_I, p.rate_i), (RATE_D, p.rate_d),
                              (RATE_INTEGRATOR_LIMIT, p.rate_integrator_limit),
                              (INERTIA, vehicle.inertia_kgm2)):
            row[column:column + 3] = value
    return rows


# --- compiled law, one vehicle (tuples in, state rows updated in place) --------------------

@kernel
def quat_multiply(p: tuple, q: tuple) -> tuple[float, float, float, float]:
    """Hamilton product ``p ⊗ q`` of quaternions given as tuples ``(w, x, y, z)``."""
    return quaternion_product(p[0], p[1], p[2], p[3], q[0], q[1], q[2], q[3])


@kernel
def _conjugate(q: tuple) -> tuple[float, float, float, float]:
    return q[0], -q[1], -q[2], -q[3]


@kernel
def _unit(q: tuple) -> tuple[bool, tuple]:
    """(ok, unit quaternion): scaled by the largest component first, so any finite quaternion
    normalises; the zero quaternion is not ok (identity)."""
    scale = max(abs(q[0]), abs(q[1]), abs(q[2]), abs(q[3]))
    if not scale > 0.0:
        return False, _IDENTITY
    w, x, y, z = q[0] / scale, q[1] / scale, q[2] / scale, q[3] / scale
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    return True, (w / norm, x / norm, y / norm, z / norm)


@kernel
def _canonical(q: tuple) -> tuple[float, float, float, float]:
    """q or −q (the same rotation), whichever has its first non-negligible component positive:
    w ≥ 0, and a deterministic axis for a 180° rotation (w = 0) as in PX4's
    ``matrix::Quaternion::canonical``."""
    lead = q[0]
    for c in q:
        if abs(c) > 1e-12:
            lead = c
            break
    return (-q[0], -q[1], -q[2], -q[3]) if lead < 0.0 else q


@kernel
def _shortest_rotation(a: tuple, b: tuple) -> tuple[bool, tuple]:
    """(defined, quaternion of the shortest rotation taking unit vector a onto b); not
    defined where a = −b."""
    q = (1.0 + (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]), a[1] * b[2] - a[2] * b[1],
         a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if not norm > 1e-6:
        return False, q
    return True, (q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm)


@kernel
def _body_z_in_world(q: tuple) -> tuple[float, float, float]:
    """R e_z, the third column of R(q)."""
    w, x, y, z = q
    return 2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)


@kernel
def _world_z_in_body(q: tuple) -> tuple[float, float, float]:
    """Rᵀ e_z, the third row of R(q)."""
    w, x, y, z = q
    return 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)


@kernel
def attitude_law(gains: np.ndarray, valid: bool, orientation: tuple, reference: tuple,
                 yaw_rate_ff: float, rate: np.ndarray) -> bool:
    """Attitude loop of one vehicle (module docstring): writes the body-rate setpoint ``rate``
    (3,) [rad/s] and returns True, or zeroes it and returns False when ``valid`` is False or an
    input is invalid.

    Args:
        gains: the vehicle's row of :func:`gain_rows`.
        valid: the caller's verdict on inputs it checked itself.
        orientation, reference: q and q_d ``(w, x, y, z)`` world←body (any scale).
        yaw_rate_ff: world-z yaw-rate feed-forward [rad/s].
    """
    q_ok, q = _unit(orientation)
    q_d_ok, q_d = _unit(reference)
    if not (valid and within_bound(orientation) and within_bound(reference)
            and abs(yaw_rate_ff) <= INPUT_BOUND and q_ok and q_d_ok):
        rate[:] = 0.0
        return False
    defined, tilt = _shortest_rotation(_body_z_in_world(q), _body_z_in_world(q_d))
    q_red = quat_multiply(tilt, q) if defined else q_d
    q_mix = _canonical(quat_multiply(_conjugate(q_red), q_d))
    half = gains[YAW_WEIGHT] * math.asin(min(max(q_mix[3], -1.0), 1.0))
    q_w = quat_multiply(q_red, (math.cos(half), 0.0, 0.0, math.sin(half)))
    q_e = _canonical(quat_multiply(_conjugate(q), q_w))
    world_z = _world_z_in_body(q)
    for j in range(3):
        limit = gains[MAX_RATE + j]
        value = gains[ATTITUDE_GAIN + j] * 2.0 * q_e[1 + j] + world_z[j] * yaw_rate_ff
        rate[j] = min(max(value, -limit), limit)
    return True


@kernel
def rate_law(gains: np.ndarray, dt_s: float, started: bool, valid: bool, omega: tuple,
             setpoint: tuple, saturated: bool, integral: np.ndarray, last_rate: np.ndarray,
             torque: np.ndarray) -> bool:
    """Rate loop of one vehicle (module docstring): writes ``torque`` (3,) [N·m] and updates
    its ``integral`` and ``last_rate`` (3,) in place; returns False (zero torque, integral
    kept) when ``valid`` is False or an input is invalid.

    Args:
        dt_s: time since the previous step [s]; no derivative and no integration unless
            positive and finite; integration uses at most :data:`MAX_INTEGRATION_STEP_S`.
        started: ``last_rate`` holds a previous measurement (not the first step).
        saturated: the previous allocation clipped a rotor: the integrator may only unwind.
    """
    ok = valid and within_bound(omega) and within_bound(setpoint)
    step = math.isfinite(dt_s) and dt_s > 0.0
    for j in range(3):
        measured = omega[j] if ok else 0.0
        error = (setpoint[j] if ok else 0.0) - measured
        accel = (measured - last_rate[j]) / dt_s if step and started else 0.0
        command = gains[RATE_P + j] * error + integral[j] - gains[RATE_D + j] * accel
        torque[j] = gains[INERTIA + j] * command if ok else 0.0
        if step:
            ratio = error / INTEGRATOR_FADE_RATE_RADPS
            fade = max(0.0, 1.0 - ratio * ratio)
            limit = gains[RATE_INTEGRATOR_LIMIT + j]
            grown = integral[j] + fade * gains[RATE_I + j] * error * min(dt_s,
                                                                        MAX_INTEGRATION_STEP_S)
            grown = min(max(grown, -limit), limit)
            # Conditional integration: while saturated, only moves towards zero are allowed.
            if ok and not (saturated and abs(grown) > abs(integral[j])):
                integral[j] = grown
        if ok or not started:
            last_rate[j] = measured
    return ok


@kernel
def attitude_rate_step(gains: np.ndarray, dt_s: float, started: bool, valid: bool,
                       orientation: tuple, omega: tuple, reference: tuple, yaw_rate_ff: float,
                       saturated: bool, integral: np.ndarray, last_rate: np.ndarray,
                       rate_setpoint: np.ndarray, torque: np.ndarray) -> tuple[bool, bool]:
    """Both loops of one vehicle (:func:`attitude_law`, then :func:`rate_law` on its setpoint,
    skipped — zero torque, state kept — when the attitude input is invalid); returns whether
    the attitude and the rate inputs were valid."""
    attitude_ok = attitude_law(gains, valid, orientation, reference, yaw_rate_ff,
                               rate_setpoint)
    setpoint = (rate_setpoint[0], rate_setpoint[1], rate_setpoint[2])
    rate_ok = rate_law(gains, dt_s, started, attitude_ok, omega, setpoint, saturated, integral,
                       last_rate, torque)
    return attitude_ok, rate_ok


# --- compiled batch loops (B vehicles; the controller's arrays updated in place) -----------

@kernel
def _vec3(row: np.ndarray) -> tuple[float, float, float]:
    return row[0], row[1], row[2]


@kernel
def _quat(row: np.ndarray) -> tuple[float, float, float, float]:
    return row[0], row[1], row[2], row[3]


@kernel
def _attitude_rates(gains: np.ndarray, orientation: np.ndarray, reference: np.ndarray,
                    yaw_rate_ff: np.ndarray, rate_setpoint: np.ndarray,
                    invalid: np.ndarray) -> None:
    b = gains.shape[0]
    if not (orientation.shape == (b, 4) and reference.shape == (b, 4)
            and yaw_rate_ff.shape == (b,)):
        raise ValueError("attitude_to_rate: (B, 4), (B, 4), (B,) expected")
    for i in range(b):
        invalid[i] = not attitude_law(gains[i], True, _quat(orientation[i]), _quat(reference[i]),
                                      yaw_rate_ff[i], rate_setpoint[i])


@kernel
def _rate_torques(gains: np.ndarray, dt_s: float, started: np.ndarray, omega: np.ndarray,
                  setpoint: np.ndarray, saturated: np.ndarray, integral: np.ndarray,
                  last_rate: np.ndarray, invalid: np.ndarray, torque: np.ndarray) -> None:
    b = gains.shape[0]
    if not (omega.shape == (b, 3) and setpoint.shape == (b, 3) and saturated.shape == (b,)):
        raise ValueError("rate_to_torque: (B, 3), (B, 3), (B,) expected")
    for i in range(b):
        invalid[i] = not rate_law(gains[i], dt_s, started[0], True, _vec3(omega[i]),
                                  _vec3(setpoint[i]), saturated[i], integral[i], last_rate[i],
                                  torque[i])
    started[0] = True


@kernel
def _attitude_rate_steps(gains: np.ndarray, dt_s: float, started: np.ndarray,
                         orientation: np.ndarray, omega: np.ndarray, reference: np.ndarray,
                         yaw_rate_ff: np.ndarray, saturated: np.ndarray, integral: np.ndarray,
                         last_rate: np.ndarray, rate_setpoint: np.ndarray,
                         attitude_invalid: np.ndarray, rate_invalid: np.ndarray,
                         torque: np.ndarray) -> None:
    b = gains.shape[0]
    if not (orientation.shape == (b, 4) and omega.shape == (b, 3) and reference.shape == (b, 4)
            and yaw_rate_ff.shape == (b,) and saturated.shape == (b,)):
        raise ValueError("AttitudeRateController.update: (B, 4), (B, 3), (B, 4), (B,), (B,) "
                         "expected")
    for i in range(b):
        attitude_ok, rate_ok = attitude_rate_step(
            gains[i], dt_s, started[0], True, _quat(orientation[i]), _vec3(omega[i]),
            _quat(reference[i]), yaw_rate_ff[i], saturated[i], integral[i], last_rate[i],
            rate_setpoint[i], torque[i])
        attitude_invalid[i], rate_invalid[i] = not attitude_ok, not rate_ok
    started[0] = True


def float_array(a: np.ndarray) -> np.ndarray:
    """``a`` as float64 (no copy when it is one): what the kernels are compiled for."""
    return np.asarray(a, dtype=np.float64)


class AttitudeRateController:
    """PX4's mc_att_control + mc_rate_control for B vehicles, torques in N·m (module docstring).

    The methods are thin wrappers over the compiled kernels, which update the state arrays
    below in place (``reset`` zeroes them in place too).

    Args:
        params: one :class:`AttitudeRateParams` per flight (B = ``len(params)``).
        vehicle: the controller's model of each vehicle (its inertia scales the torques).
    """

    def __init__(self, params: list[AttitudeRateParams], vehicle: list[VehicleParams]) -> None:
        if not params or len(params) != len(vehicle):
            raise ValueError("AttitudeRateController: need one vehicle per parameter set "
                             "and at least one")
        self.params = params
        self.gain_rows = gain_rows(params, vehicle)
        """(B, :data:`GAIN_COLUMNS`) gains, limits and inertia the kernels read."""
        b = len(params)
        self.integral = np.zeros((b, 3))
        """Integral term I [rad/s²] (B, 3)."""
        self.last_rate = np.zeros((b, 3))
        """The previous measured body rate [rad/s] (B, 3), once :attr:`started`."""
        self.started = np.zeros(1, dtype=bool)
        """(1,) True once the rate loop has run since the last reset (the derivative then has
        a previous rate)."""
        self.rate_setpoint = np.zeros((b, 3))
        """The last body-rate setpoint of :meth:`attitude_to_rate` [rad/s] (B, 3)."""
        self.attitude_invalid = np.zeros(b, dtype=bool)
        """(B,) True where the last :meth:`attitude_to_rate` input was invalid (output zeroed)."""
        self.rate_invalid = np.zeros(b, dtype=bool)
        """(B,) True where the last :meth:`rate_to_torque` input was invalid (output zeroed)."""
        self._no_feed_forward = np.zeros(b)
        self._not_saturated = np.zeros(b, dtype=bool)
        # Compile the kernels (or load them from the cache) now rather than in the first
        # control step, which a real-time loop (vehicle double, MAVLink bridge) must not wait for.
        level, still = np.tile([1.0, 0.0, 0.0, 0.0], (b, 1)), np.zeros((b, 3))
        self.update(0.0, level, still, level)
        self.rate_to_torque(0.0, still, self.attitude_to_rate(level, level))
        self.reset()

    @property
    def size(self) -> int:
        """Number of vehicles B."""
        return len(self.params)

    def reset(self) -> None:
        """Zero the integrators and forget the previous rate (start of a new flight)."""
        for state in (self.integral, self.last_rate, self.started, self.rate_setpoint,
                      self.attitude_invalid, self.rate_invalid):
            state[:] = 0

    def _feed_forward(self, yaw_rate_ff_radps: np.ndarray | None) -> np.ndarray:
        if yaw_rate_ff_radps is None:
            return self._no_feed_forward
        return float_array(yaw_rate_ff_radps)

    def _saturation(self, saturated: np.ndarray | None) -> np.ndarray:
        return self._not_saturated if saturated is None else np.asarray(saturated, dtype=bool)

    def attitude_to_rate(self, orientation_wxyz: np.ndarray, attitude_reference_wxyz: np.ndarray,
                         yaw_rate_ff_radps: np.ndarray | None = None) -> np.ndarray:
        """Body-rate setpoint (B, 3) [rad/s] FLU from attitude q and reference q_d (B, 4),
        world←body, plus an optional world-z yaw-rate feed-forward (B,) [rad/s]."""
        _attitude_rates(self.gain_rows, float_array(orientation_wxyz),
                        float_array(attitude_reference_wxyz), self._feed_forward(yaw_rate_ff_radps),
                        self.rate_setpoint, self.attitude_invalid)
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
        torque = np.empty((self.size, 3))
        _rate_torques(self.gain_rows, float(dt_s), self.started,
                      float_array(angular_velocity_radps), float_array(rate_setpoint_radps),
                      self._saturation(saturated), self.integral, self.last_rate,
                      self.rate_invalid, torque)
        return torque

    def update(self, dt_s: float, orientation_wxyz: np.ndarray,
               angular_velocity_radps: np.ndarray, attitude_reference_wxyz: np.ndarray,
               yaw_rate_ff_radps: np.ndarray | None = None,
               saturated: np.ndarray | None = None) -> np.ndarray:
        """Both loops: torque (B, 3) [N·m] FLU; zero for a flight with any invalid input (its
        rate-loop state is then left as it was)."""
        torque = np.empty((self.size, 3))
        _attitude_rate_steps(self.gain_rows, float(dt_s), self.started,
                             float_array(orientation_wxyz), float_array(angular_velocity_radps),
                             float_array(attitude_reference_wxyz),
                             self._feed_forward(yaw_rate_ff_radps), self._saturation(saturated),
                             self.integral, self.last_rate, self.rate_setpoint,
                             self.attitude_invalid, self.rate_invalid, torque)
        return torque
