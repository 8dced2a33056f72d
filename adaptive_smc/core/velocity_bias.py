"""A velocity consistent with the position it comes with: the estimate's velocity bias removed.

An autopilot's estimate (ArduPilot EKF3, PX4 EKF2 on GPS) reports a velocity that is not the
derivative of the position it reports, in the mean: its velocity state carries what the IMU
bias leaves after integration, and each GPS position fusion pulls the position back without
taking that out of the velocity. Measured in the 1-m hold on SITL: PX4 v1.15.4 reports a mean
velocity of (3.0, 3.6, −6.3) mm/s while its position moves (0.0, −0.5, −0.1) mm/s;
ArduCopter 4.7-dev's EKF3 (−17.1, +16.8) mm/s north / east in its own log (XKF1) while its
position moved < 0.05 mm/s and its simulated GPS read 3 mm/s (docs/mavlink.md).

The sliding surface S = ė + Λ e (paper Eq. (13)) takes ė from that velocity, and the
adaptation integrates S (the bias neuron, Eq. (24)), so at equilibrium Λ e balances the bias:
a steady position error e = −v_b / Λ the controller measures and never removes (ArduCopter on
GPS: 11 mm per axis, S ≈ 6·10⁻³ all through the hold). No law can fix that from inside: the two
measurements disagree, and only the position is what the flight is judged by.

This observer takes the velocity's slow part from the position — a complementary filter
(e.g. Higgins 1975, "A comparison of complementary and Kalman filtering", IEEE TAES 11(3)):

    b̂ ← b̂ + (Δt/τ) · ((v − Δp/Δt) − b̂),        v_c = v − b̂

so above 1/τ the reported velocity passes unchanged (its low noise and lag are kept) and below
it the velocity integrates to the position. For a consistent velocity (the plant's Vicon,
motion capture) b̂ is zero-mean noise: τ 2 s and 100 Hz Vicon noise of 0.5 mm leave it within
≈ 1 mm/s. A gap longer than ``max_gap_s`` (odometry outage, restarted clock) restarts the
differencing but keeps b̂ (a bias changes slowly), and so does a step whose Δp/Δt disagrees
with the velocity by more than ``max_disagreement_mps``: an estimator's position reset (PX4
SIH on GPS: 40 m in one sample when EKF2 took its first fix), not motion — one such sample
would otherwise put b̂ tens of m/s off for seconds. Pure NumPy, batched (B, 3), world ENU.
"""

from __future__ import annotations

import numpy as np


class VelocityBiasObserver:
    """See the module docstring.

    Args:
        time_constant_s: τ [s] (> 0).
        max_gap_s: samples further apart restart the differencing [s].
        max_disagreement_mps: a step with |v − Δp/Δt| above this on any axis is a position
            reset and restarts the differencing [m/s].
    """

    def __init__(self, time_constant_s: float, max_gap_s: float = 0.5,
                 max_disagreement_mps: float = 1.0) -> None:
        if not time_constant_s > 0.0:
            raise ValueError(f"time_constant_s: {time_constant_s}; must be > 0 [s]")
        self.time_constant_s = float(time_constant_s)
        self.max_gap_s = float(max_gap_s)
        self.max_disagreement_mps = float(max_disagreement_mps)
        self.resets = 0
        """Steps taken as position resets (their differencing skipped)."""
        self.bias_mps: np.ndarray | None = None
        self._last: tuple[float, np.ndarray] | None = None

    def reset(self) -> None:
        """Forget the bias and the last sample."""
        self.bias_mps, self._last = None, None

    def update(self, t_s: float, position_m: np.ndarray, velocity_mps: np.ndarray
               ) -> np.ndarray:
        """The corrected velocity v − b̂ for one sample (``position_m``, ``velocity_mps``:
        (B, 3) world [m], [m/s]; ``t_s`` [s])."""
        position = np.asarray(position_m, dtype=float)
        velocity = np.asarray(velocity_mps, dtype=float)
        if self.bias_mps is None:
            self.bias_mps = np.zeros_like(velocity)
        last, self._last = self._last, (t_s, position.copy())
        if last is not None and 0.0 < t_s - last[0] <= self.max_gap_s:
            dt = t_s - last[0]
            disagreement = velocity - (position - last[1]) / dt
            if np.abs(disagreement).max() > self.max_disagreement_mps:
                self.resets += 1
            else:
                self.bias_mps += min(1.0, dt / self.time_constant_s) * (disagreement
                                                                          - self.bias_mps)
        return velocity - self.bias_mps
