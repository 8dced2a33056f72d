"""Velocity and angular rate from motion-capture poses alone: two α–β trackers.

ROS 2 motion-capture drivers (vrpn_mocap, motion_capture_tracking, the Vicon bridges) publish
``geometry_msgs/PoseStamped``; the paper computed the translational velocities from the Vicon
positions (§IV.A). :class:`PoseTwistEstimator` turns a stream of poses into the twist the
controller needs, for B vehicles at once:

* **position** — per world axis the steady-state Kalman filter of a constant-velocity model
  with white-noise acceleration, i.e. an α–β tracker whose gains follow from the *tracking
  index* λ = σ_a T² / σ_p (P. R. Kalata, "The tracking index: a generalized parameter for α-β
  and α-β-γ target trackers", IEEE Trans. Aerosp. Electron. Syst. 20(2), 174–182, 1984):
  r = (4 + λ − √(8λ + λ²)) / 4, α = 1 − r², β = 2(2 − α) − 4√(1 − α);
  predict p⁻ = p + v T, innovation ν = z − p⁻, p = p⁻ + α ν, v = v + (β / T) ν;
* **attitude** — the same tracker on SO(3), multiplicative: predict q⁻ = q ⊗ Exp(ω T),
  innovation ν = Log(q⁻⁻¹ ⊗ z) (body frame), q = q⁻ ⊗ Exp(α ν), ω = ω + (β / T) ν — the
  angular rate in the body frame (FLU), as a gyro reports it.

Both trackers are unbiased on a constant velocity (rate); an acceleration leaves a lag, whose
measured equivalent delay is in docs/ros.md ("Motion-capture input").
A gap longer than ``max_gap_s`` restarts a vehicle's trackers from its next pose (velocity
and rate zero, as at the first pose): a difference across a dropout would be a spike.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .rotations import (
    quat_multiply,
    quat_normalize,
    quat_to_matrix,
    quat_to_rotvec,
    small_rotation_quat,
)


@dataclass(frozen=True)
class PoseTwistParams:
    """Noise model behind the gains (and the gap rule).

    Attributes:
        position_noise_m: σ_p of the measured position [m] (Vicon: 0.5 mm).
        acceleration_noise_mps2: σ_a, the white-noise acceleration of the vehicle [m/s²].
        attitude_noise_rad: σ of the measured attitude per axis [rad].
        angular_acceleration_noise_radps2: σ of the white-noise angular acceleration [rad/s²].
        max_gap_s: a longer gap between poses restarts the trackers [s].
    """

    position_noise_m: float = 0.0005
    acceleration_noise_mps2: float = 3.0
    attitude_noise_rad: float = 0.002
    angular_acceleration_noise_radps2: float = 100.0
    max_gap_s: float = 0.1


def alpha_beta_gains(tracking_index: float) -> tuple[float, float]:
    """(α, β) of the steady-state constant-velocity Kalman filter for tracking index λ
    (Kalata 1984; module docstring)."""
    lam = float(tracking_index)
    r = (4.0 + lam - np.sqrt(8.0 * lam + lam * lam)) / 4.0
    alpha = 1.0 - r * r
    return alpha, 2.0 * (2.0 - alpha) - 4.0 * np.sqrt(1.0 - alpha)


class PoseTwistEstimator:
    """Twist of B vehicles from their poses at a nominal rate (module docstring).

    Args:
        batch: number of vehicles B.
        rate_hz: nominal pose rate [Hz]; the gains are those of T = 1 / rate_hz (the
            prediction uses each sample's actual interval).
        params: noise model.
    """

    def __init__(self, batch: int, rate_hz: float, params: PoseTwistParams | None = None) -> None:
        self.params = params or PoseTwistParams()
        p = self.params
        period = 1.0 / rate_hz
        self.position_gains = alpha_beta_gains(p.acceleration_noise_mps2 * period ** 2
                                               / p.position_noise_m)
        self.attitude_gains = alpha_beta_gains(p.angular_acceleration_noise_radps2 * period ** 2
                                               / p.attitude_noise_rad)
        self._period = period
        self.position_m = np.zeros((batch, 3))
        self.velocity_world_mps = np.zeros((batch, 3))
        self.orientation_wxyz = np.tile([1.0, 0.0, 0.0, 0.0], (batch, 1))
        self.angular_velocity_body_radps = np.zeros((batch, 3))
        self._last_t = np.full(batch, -np.inf)

    def update(self, t_s: np.ndarray | float, position_m: np.ndarray,
               orientation_wxyz: np.ndarray) -> None:
        """Fold in the poses (B, 3) world ENU [m] and (B, 4) world←body measured at ``t_s``
        [s] (one time, or one per vehicle; later than the previous). Read the estimate from
        the attributes (velocity world ENU, angular rate body FLU)."""
        t = np.broadcast_to(np.asarray(t_s, dtype=float), self._last_t.shape)
        dt = t - self._last_t
        restart = ~(dt <= self.params.max_gap_s)  # first pose, or a gap (or inf/nan)
        dt = np.where(restart, self._period, dt)[:, None]
        z_q = quat_normalize(np.asarray(orientation_wxyz, dtype=float))
        z_p = np.asarray(position_m, dtype=float)
        a_p, b_p = self.position_gains
        predicted = self.position_m + self.velocity_world_mps * dt
        innovation = z_p - predicted
        self.position_m = predicted + a_p * innovation
        self.velocity_world_mps = self.velocity_world_mps + (b_p / self._period) * innovation
        a_q, b_q = self.attitude_gains
        q_pred = quat_multiply(self.orientation_wxyz,
                               small_rotation_quat(self.angular_velocity_body_radps * dt))
        conj = q_pred * np.array([1.0, -1.0, -1.0, -1.0])
        nu = quat_to_rotvec(quat_multiply(conj, z_q))
        self.orientation_wxyz = quat_normalize(quat_multiply(q_pred,
                                                             small_rotation_quat(a_q * nu)))
        self.angular_velocity_body_radps = (self.angular_velocity_body_radps
                                            + (b_q / self._period) * nu)
        self.position_m[restart] = z_p[restart]
        self.velocity_world_mps[restart] = 0.0
        self.orientation_wxyz[restart] = z_q[restart]
        self.angular_velocity_body_radps[restart] = 0.0
        self._last_t = t.copy()

    def velocity_body_mps(self) -> np.ndarray:
        """The velocity estimate in the body frame (B, 3): Rᵀ v, R of the measured attitude
        tracked (the nav_msgs twist convention)."""
        r = quat_to_matrix(self.orientation_wxyz)
        return np.einsum("bji,bj->bi", r, self.velocity_world_mps)
