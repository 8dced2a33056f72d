"""Turbulence near walls and the ground, and wind gusts: seeded Ornstein–Uhlenbeck processes.

Both are first-order Gauss–Markov (Ornstein–Uhlenbeck) processes, discretised exactly:
``x_{k+1} = a x_k + √(1 − a²) ξ_k``, ``a = exp(−Δt/τ)``, unit stationary variance, then scaled.

* **Turbulence** (force and moment, 6 components): the paper attributes the near-wall errors to
  "the random nature of the turbulence" created by the downwash reflected by the wall and the
  ground (§IV.B, Fig. 2). Its intensity rises near the wall and the ground:
  ``σ(t) = σ_0 + σ_wall · Σ_i p_i + σ_ground · (ḡ − 1)`` with ``p_i`` the wall proximities
  (:mod:`.wall_effect`) and ``ḡ`` the mean ground-effect gain (:mod:`.ground_effect`), per
  component in m/s² (force/mass) and rad/s² (moment/inertia). The coefficients are assumed and
  calibrated (``docs/models.md``, "Calibration").
* **Gusts** (wind velocity, 3 components): the first-order Dryden longitudinal filter
  ``H(s) = σ √(2L/πV) / (1 + (L/V) s)`` (MIL-F-8785C, 1980) is an OU process with time constant
  ``τ = L/V``; the same form is used for every axis, on top of a mean wind.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..jit import kernel


@dataclass(frozen=True)
class TurbulenceParams:
    """Turbulence intensity law (per-axis σ in m/s² for x, y, z and rad/s² for roll, pitch, yaw).

    Attributes:
        enabled: switch.
        correlation_time_s: OU time constant τ [s].
        base_intensity: σ_0 (6,), present everywhere (room air, own-wake recirculation).
        wall_intensity: σ_wall (6,), multiplied by Σ p_i.
        ground_intensity: σ_ground (6,), multiplied by (mean ground-effect gain − 1).
    """

    enabled: bool = True
    correlation_time_s: float = 0.5
    base_intensity: tuple[float, ...] = (0.05, 0.05, 0.05, 0.3, 0.3, 0.05)
    wall_intensity: tuple[float, ...] = (1.5, 1.5, 0.9, 6.0, 6.0, 0.75)
    ground_intensity: tuple[float, ...] = (1.0, 1.0, 1.0, 4.0, 4.0, 0.5)


@dataclass(frozen=True)
class GustParams:
    """Wind: mean plus Dryden-like OU gusts (world ENU).

    Attributes:
        enabled: switch.
        mean_wind_mps: (3,) mean wind velocity [m/s].
        intensity_mps: (3,) gust standard deviation σ [m/s].
        correlation_time_s: τ = L/V [s].
    """

    enabled: bool = False
    mean_wind_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    intensity_mps: tuple[float, float, float] = (0.5, 0.5, 0.2)
    correlation_time_s: float = 2.0


def ornstein_uhlenbeck_coefficients(correlation_time_s: np.ndarray,
                                    dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """``(a, b)`` of the exact discretisation, ``a = exp(−Δt/τ)``, ``b = √(1 − a²)``, per
    element of ``correlation_time_s`` [s]."""
    a = np.exp(-dt_s / np.asarray(correlation_time_s, dtype=float))
    return a, np.sqrt(1.0 - a ** 2)


@kernel
def ornstein_uhlenbeck_step(value: float, a: float, b: float, xi: float) -> float:
    """One step ``x_{k+1} = a x_k + b ξ_k`` of a unit-variance OU process (ξ standard
    normal; :func:`ornstein_uhlenbeck_coefficients`); start it at a standard-normal draw."""
    return a * value + b * xi


@kernel
def turbulence_intensity(base_intensity: float, wall_intensity: float,
                         ground_intensity: float, wall_proximity_sum: float,
                         mean_ground_gain: float) -> float:
    """``σ = σ_0 + σ_wall Σ_i p_i + σ_ground (ḡ − 1)`` of one component (module docstring)."""
    return (base_intensity + wall_intensity * wall_proximity_sum
            + ground_intensity * (mean_ground_gain - 1.0))
