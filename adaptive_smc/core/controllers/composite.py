"""Prediction error of composite adaptation: the measured disturbance, filtered, against Δ̂.

Eq. (24) learns only from the tracking error S. Composite adaptation adds a second source:
the disturbance the dynamics *show*. With the paper's model (12), ``ẍ = f + G u + Δ``, the
measured disturbance is ``Δ = ẍ − f − G u``; differentiating a measured velocity is avoided
by filtering both sides with a low pass ``W(p)`` (J.-J. E. Slotine, W. Li, "Composite
adaptive control of robot manipulators", Automatica 25(4), 1989; Slotine & Li, *Applied
Nonlinear Control*, 1991, §8.8; M. O'Connell et al., "Neural-Fly", Science Robotics 7, 2022,
uses the same filtered prediction error for its learned basis):

* ``W[ẍ]``, the filtered acceleration without differentiating a measurement: the increment
  over dt of the filtered velocity ``W[ẋ]`` (``p W(p)`` is proper);
* ``Δ_f = W[ẍ] − W[a_m]``, ``a_m`` the model acceleration of the command that acted
  (:func:`model_acceleration`), passed through the motors' first-order lag of the
  controller's vehicle model (``vehicle.motor_time_constant_s``; the command the rotors
  actually produce — without it the 30 ms of the default motors, and any odometry latency on
  top, make ε lead the measurement and the prediction term destabilises z: measured in
  docs/control-law.md);
* ``H_f = W[H]`` and the prediction error ``ε = λ̂ᵀ H_f − Δ_f`` (≈ ``−λ̃ᵀ H_f`` for slowly
  varying weights).

The update (:func:`~.adaptation.robust_update`) becomes ``λ̂̇_j = γ_j (H s_j − κ_j H_f ε_j)``
(κ_j the prediction weight [s], Slotine & Li's R), so the Lyapunov function (25) gains
``−κ_j (λ̃_jᵀ H_f)² ≤ 0``: the estimate converges toward the disturbance the vehicle *feels*
even where the surface is inside the boundary layer and S-driven learning is slow.

The filter is a cascade of n first-order stages, ``W(p) = (λ_f/(p + λ_f))ⁿ``
(``prediction_filter_order``; Slotine & Li use n = 1): the velocity here is a finite difference
of measured positions (:mod:`~adaptive_smc.core.plant.sensors`, a real Vicon's too), whose
noise grows with frequency; ``p W(p)`` passes it with gain λ_f up to the Nyquist frequency for
n = 1, rolls it off as 1/ω for n = 2 and 1/ω² for n = 3 (the choice is measured in
docs/control-law.md, "Composite adaptation").

Discrete filters (step dt), each stage ``y ← y + α (u − y)``, ``α = 1 − e^{−λ_f dt}``, for
ẋ, a_m and H alike; ``W[ẍ]`` is the last stage's velocity increment over dt (being linear and
time-invariant, the cascade commutes with the increment, so ``W[ẍ] − W[a_m]`` is exactly
``W[Δ]`` for velocities integrated from a_m + Δ — ``test/test_composite.py``). The filters
start from rest — every velocity stage at ẋ, ``W[a_m] = 0``, ``H_f = 0`` — whenever the
adaptation (re)starts, so the prediction term grows from zero instead of fusing a step.

Filter state, one row per vehicle: the running flag, the last command's a_m (6), the lagged
a_m acting on the vehicle (6), then per stage ẋ (6), a_m (6) and H (F): :func:`state_size`
columns.
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import kernel
from ..rotations import rotation_matrix
from ..vehicle import GRAVITY_MPS2, wrench_components

_RUNNING, _MODEL_LAST, _MODEL_ACTING, STATE_COLUMNS = 0, 1, 7, 13
"""Columns of a vehicle's filter state before its filter stages (module docstring)."""


def state_size(n_features: int, order: int) -> int:
    """Columns of one vehicle's filter state for F features and a filter of ``order`` stages."""
    return STATE_COLUMNS + order * (12 + n_features)


@kernel
def model_acceleration(state: np.ndarray, orientation: np.ndarray, mass_kg: float,
                       inertia_kgm2: np.ndarray, arm_length_m: float, moment_ratio_m: float,
                       rotors_n: np.ndarray) -> None:
    """Store ``a_m = f + G u`` of a command (Eq. (12), the model without Δ) as the command that
    acts until the next step: ``[(T/m) R e_z − g e_z, τ/J]`` of the rotor thrusts ``rotors_n``
    (4,) [N] (Eq. (5), :func:`~adaptive_smc.core.vehicle.wrench_components`) at attitude
    ``orientation`` q_wxyz (4,); units m/s², rad/s².
    """
    thrust, tau_x, tau_y, tau_z = wrench_components(arm_length_m, moment_ratio_m, rotors_n[0],
                                                    rotors_n[1], rotors_n[2], rotors_n[3])
    specific = thrust / mass_kg
    r = rotation_matrix(orientation[0], orientation[1], orientation[2], orientation[3])
    last = state[_MODEL_LAST:STATE_COLUMNS]
    last[0], last[1] = specific * r[2], specific * r[5]
    last[2] = specific * r[8] - GRAVITY_MPS2
    last[3] = tau_x / inertia_kgm2[0]
    last[4] = tau_y / inertia_kgm2[1]
    last[5] = tau_z / inertia_kgm2[2]


@kernel
def prediction_error(state: np.ndarray, rates: np.ndarray, features: np.ndarray,
                     weights: np.ndarray, filter_radps: float, order: int,
                     motor_time_constant_s: float, dt_s: float, error: np.ndarray) -> None:
    """Advance the filters by ``dt_s`` [s] and write ``ε = λ̂ᵀ H_f − Δ_f`` (6,) into ``error``
    (module docstring); on a stopped filter (``state[0] == 0``) start it from rest instead and
    write ε = 0.

    Args:
        state: one vehicle's filter state (:func:`state_size`), updated in place;
        rates: (6,) measured ẋ, ẏ, ż [m/s], φ̇, θ̇, ψ̇ [rad/s] (the network's velocity input);
        features: H (F,) of this step; weights: λ̂ (F, 6); filter_radps: λ_f [rad/s];
        order: number of first-order stages n of W; motor_time_constant_s: the motors' lag
            between the command and the acting a_m [s] (0: none).
    """
    n_features = features.shape[0]
    stage = 12 + n_features  # per stage: ẋ (6), a_m (6), H (F)
    if state[_RUNNING] == 0.0:
        state[_RUNNING] = 1.0
        for j in range(6):
            state[_MODEL_ACTING + j] = state[_MODEL_LAST + j]
        for k in range(order):
            base = STATE_COLUMNS + k * stage
            for j in range(6):
                state[base + j], state[base + 6 + j], error[j] = rates[j], 0.0, 0.0
            for i in range(n_features):
                state[base + 12 + i] = 0.0
        return
    alpha = 1.0 - math.exp(-filter_radps * dt_s)
    lag = 1.0 - math.exp(-dt_s / motor_time_constant_s) if motor_time_constant_s > 0.0 else 1.0
    last = STATE_COLUMNS + (order - 1) * stage
    for k in range(order):
        base = STATE_COLUMNS + k * stage
        for i in range(n_features):
            feature_in = features[i] if k == 0 else state[base - stage + 12 + i]
            state[base + 12 + i] += alpha * (feature_in - state[base + 12 + i])
    predicted = np.zeros(6)  # λ̂ᵀ H_f: six sums side by side, each in row order
    for i in range(n_features):
        h, row = state[last + 12 + i], weights[i]
        for j in range(6):
            predicted[j] += row[j] * h
    for j in range(6):
        state[_MODEL_ACTING + j] += lag * (state[_MODEL_LAST + j] - state[_MODEL_ACTING + j])
        velocity_in, model_in, increment = rates[j], state[_MODEL_ACTING + j], 0.0
        for k in range(order):
            base = STATE_COLUMNS + k * stage
            increment = alpha * (velocity_in - state[base + j])
            state[base + j] += increment
            state[base + 6 + j] += alpha * (model_in - state[base + 6 + j])
            velocity_in, model_in = state[base + j], state[base + 6 + j]
        error[j] = predicted[j] - (increment / dt_s - state[last + 6 + j])


@kernel
def filtered_features(state: np.ndarray, n_features: int, order: int) -> np.ndarray:
    """H_f (F,) of one vehicle's filter state (a view of the last stage)."""
    start = STATE_COLUMNS + (order - 1) * (12 + n_features) + 12
    return state[start:start + n_features]


@kernel
def stop_filters(state: np.ndarray) -> None:
    """Stop one vehicle's filters: the next :func:`prediction_error` starts them from rest."""
    state[_RUNNING] = 0.0
