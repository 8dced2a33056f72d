"""The adaptive law against the paper's claims: Lemma 1 (Lyapunov), Lemma 2 (convergence of the
estimate) and boundedness of the weights under noise (robust modification).

The Lyapunov tests integrate the paper's *own* nominal model, Eq. (6)–(11), in closed loop, with
a disturbance that the network represents exactly (Δ = λ*ᵀH(ẋ), so ε = 0 as Lemma 2 assumes);
then ``L = ½ SᵀS + Σ_j ‖λ*_j − λ̂_j‖² / (2γ_j)`` (Eq. (25)) must not increase.
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np
import pytest

from adaptive_smc.core.aerodynamics.ground_effect import GroundEffectParams
from adaptive_smc.core.aerodynamics.turbulence import TurbulenceParams
from adaptive_smc.core.controllers.adaptation import AdaptationParams
from adaptive_smc.core.controllers.asmc import (
    AdaptiveSlidingModeController,
    ControllerParams,
    RBFParams,
)
from adaptive_smc.core.controllers.interface import ReferenceSample, VehicleState
from adaptive_smc.core.plant.sensors import SensorParams
from adaptive_smc.core.plant.simulator import PlantParams
from adaptive_smc.core.rotations import euler_zyx_to_quat
from adaptive_smc.core.trajectories import Hover
from adaptive_smc.core.vehicle import GRAVITY_MPS2
from adaptive_smc.sim.batch import FlightSpec, simulate_batch

QUIET = PlantParams(ground_effect=GroundEffectParams(model="none"),
                    turbulence=TurbulenceParams(enabled=False),
                    sensor=SensorParams(position_noise_m=0.0, attitude_noise_rad=0.0,
                                        gyro_noise_radps=0.0),
                    drag_nspm=(0.0, 0.0, 0.0), initial_position_m=(0.0, 0.0, 1.0))
HOVER = Hover(position_m=(0.0, 0.0, 1.0))


def _body_rates(euler: np.ndarray, euler_rates: np.ndarray) -> np.ndarray:
    """Inverse ZYX kinematics: body rates from Euler rates."""
    phi, theta = euler[0], euler[1]
    dphi, dtheta, dpsi = euler_rates
    return np.array([dphi - dpsi * math.sin(theta),
                     dtheta * math.cos(phi) + dpsi * math.sin(phi) * math.cos(theta),
                     -dtheta * math.sin(phi) + dpsi * math.cos(phi) * math.cos(theta)])


def _nominal_loop(params: ControllerParams, true_weights: np.ndarray, rows: list[int],
                  duration_s: float = 6.0, dt_s: float = 5e-4,
                  perfect_attitude: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Closed loop on the nominal model Eq. (6)–(11); returns L(t) and ½‖S(t)‖² over ``rows``.

    ``perfect_attitude`` (cascaded): the attitude takes the controller's reference at once and
    the translational rows are the only dynamics (the cascaded formulation's Lyapunov setting).
    """
    ctrl = AdaptiveSlidingModeController([params])
    m = params.vehicle.mass_kg
    j = np.asarray(params.vehicle.inertia_kgm2)
    q = np.array([0.05, -0.04, 1.1, 0.02, -0.03, 0.1])  # x, y, z, φ, θ, ψ
    dq = np.array([0.0, 0.0, 0.2, 0.1, -0.1, 0.05])
    ref = ReferenceSample(np.array([[0.0, 0.0, 1.0]]), np.zeros((1, 3)), np.zeros((1, 3)),
                          np.zeros(1), np.zeros(1))
    gamma = np.asarray(params.adaptation.rate)
    lyapunov, surface = [], []
    for k in range(int(duration_s / dt_s)):
        state = VehicleState(q[None, :3], dq[None, :3], euler_zyx_to_quat(q[3:])[None],
                             _body_rates(q[3:], dq[3:])[None])
        out = ctrl.update(k * dt_s, state, ref)
        h = ctrl.network.features(np.concatenate([dq])[None])[0]
        delta = h @ true_weights
        s = out.sliding_surface[0]
        tilde = true_weights - ctrl.weights[0]
        lyapunov.append(0.5 * sum(s[i] ** 2 + tilde[:, i] @ tilde[:, i] / gamma[i] for i in rows))
        surface.append(0.5 * sum(s[i] ** 2 for i in rows))
        phi, theta, psi = q[3:]
        thrust = out.thrust_n[0] / m
        if perfect_attitude:
            phi, theta, psi = out.euler_reference_rad[0]
            q[3:], dq[3:] = out.euler_reference_rad[0], 0.0
        direction = np.array([
            math.cos(phi) * math.sin(theta) * math.cos(psi) + math.sin(phi) * math.sin(psi),
            math.cos(phi) * math.sin(theta) * math.sin(psi) - math.sin(phi) * math.cos(psi),
            math.cos(phi) * math.cos(theta)])
        acc = np.concatenate([thrust * direction - [0.0, 0.0, GRAVITY_MPS2],
                              out.torque_nm[0] / j]) + delta
        if perfect_attitude:
            acc[3:] = 0.0
        dq = dq + dt_s * acc
        q = q + dt_s * dq
    return np.array(lyapunov), np.array(surface)


def _ideal(formulation: str, **overrides) -> ControllerParams:
    """Paper's law exactly: no leak, no projection, no dead zone, no bias neuron, no x/y tilt
    loop."""
    adaptation = AdaptationParams(rate=(3.0, 3.0, 3.0, 3.0, 3.0, 3.0), sigma_modification=0.0,
                                  weight_bound=(1e9,) * 6, dead_zone=False)
    return replace(ControllerParams(formulation=formulation, adaptive=True,
                                    adaptation=adaptation, rbf=RBFParams(bias=False)),
                   **overrides)


def _true_weights(n: int, rows: list[int], seed: int = 3) -> np.ndarray:
    """λ* (N, 6): a disturbance of ~0.5 m/s² (rad/s²) in the chosen rows, zero elsewhere."""
    w = np.zeros((n, 6))
    w[:, rows] = np.random.default_rng(seed).normal(0.0, 0.15, (n, len(rows)))
    return w


def _assert_lyapunov(lyap: np.ndarray, surface: np.ndarray) -> None:
    """L never increases (beyond the O(dt²) of explicit Euler) and S → 0 (Lemma 1).

    L itself does not go to zero: without persistent excitation λ̂ need not reach λ*
    (the paper: "the above analysis only proves the boundedness of λ̃").
    """
    increase = np.diff(lyap)
    assert increase.max() <= 5e-6 * lyap[0], f"L increased by {increase.max():.3g}"
    assert surface[-1] < 1e-3 * surface[0]


def test_lyapunov_non_increasing_paper_rows_z_and_attitude():
    params = _ideal("paper", tilt_kp=0.0, tilt_kd=0.0)  # φ_r = θ_r = 0: the rows decouple
    rows = [2, 3, 4, 5]
    _assert_lyapunov(*_nominal_loop(params, _true_weights(params.rbf.n_neurons, rows), rows))


def test_lyapunov_non_increasing_cascaded_translation():
    params = _ideal("cascaded")
    rows = [0, 1, 2]
    _assert_lyapunov(*_nominal_loop(params, _true_weights(params.rbf.n_neurons, rows), rows,
                                    perfect_attitude=True))


def test_missing_minus_k_edot_breaks_the_lyapunov_decrease():
    """Correction 1 matters: the printed Eq. (23) (no −Kė) lets L grow in the same setting.

    Emulated by cancelling the −Kė term through the reference feed-forward: the controller
    then applies Eq. (23) as printed, ẍ_r − C1 S − …, for the z row.
    """
    params = _ideal("paper", tilt_kp=0.0, tilt_kd=0.0, adaptive=False)
    ctrl = AdaptiveSlidingModeController([params])
    k_z = params.surface_slope[2]
    lyap_fixed, lyap_printed = [], []
    for printed, store in ((False, lyap_fixed), (True, lyap_printed)):
        ctrl.reset()
        z, dz = 1.3, -0.4
        for k in range(2000):
            acc_ff = np.array([[0.0, 0.0, k_z * dz if printed else 0.0]])  # + K ė undoes − K ė
            ref = ReferenceSample(np.array([[0.0, 0.0, 1.0]]), np.zeros((1, 3)), acc_ff,
                                  np.zeros(1), np.zeros(1))
            state = VehicleState(np.array([[0.0, 0.0, z]]), np.array([[0.0, 0.0, dz]]),
                                 np.array([[1.0, 0.0, 0.0, 0.0]]), np.zeros((1, 3)))
            out = ctrl.update(k * 1e-3, state, ref)
            s = out.sliding_surface[0, 2]
            store.append(0.5 * s * s)
            dz += 1e-3 * (out.thrust_n[0] / params.vehicle.mass_kg - GRAVITY_MPS2)
            z += 1e-3 * dz
    assert np.diff(lyap_fixed).max() <= 1e-9
    assert np.diff(lyap_printed).max() > 1e-6  # S² grows somewhere without −Kė


def _hover_flight(formulation: str, seed: int, plant: PlantParams,
                  controller: ControllerParams, name: str = "f") -> FlightSpec:
    return FlightSpec(name, "lemma2", seed, plant,
                      replace(controller, formulation=formulation), HOVER)


@pytest.mark.parametrize("formulation", ["paper", "cascaded"])
def test_lemma2_estimate_converges_to_constant_disturbance(formulation):
    """Lemma 2: with a constant unknown disturbance the estimate reaches the true value.

    Disturbance: a constant force (z; and x, y for cascaded, whose rows act on them) and a
    constant moment about every body axis. Tolerances: |Δ̂ − Δ| < 3 % of |Δ| per axis (and
    < 0.01 in absolute terms) and |e| < 2 mm after 40 s (σ-modification off: the paper's law).
    """
    force = (0.3, -0.2, 1.0) if formulation == "cascaded" else (0.0, 0.0, 1.0)
    plant = replace(QUIET, constant_force_world_n=force,
                    constant_torque_body_nm=(0.01, -0.01, 0.005))
    ctrl = ControllerParams(adaptive=True, adaptation=AdaptationParams(sigma_modification=0.0))
    result = simulate_batch([_hover_flight(formulation, 1, plant, ctrl)], 40.0)
    rec = result.records[0]
    tail = slice(-100, None)  # last second
    truth = rec.series["true_disturbance"][tail].mean(axis=0)
    est = rec.series["disturbance_estimate"][tail].mean(axis=0)
    axes = [0, 1, 2, 3, 4, 5] if formulation == "cascaded" else [2, 3, 4, 5]
    for i in axes:
        assert abs(est[i] - truth[i]) < max(0.03 * abs(truth[i]), 0.01), (i, est[i], truth[i])
    err = np.abs(rec.series["position_m"] - rec.series["reference_position_m"])[tail]
    assert err[:, 2].max() < 2e-3
    if formulation == "cascaded":
        assert err[:, :2].max() < 2e-3


@pytest.mark.parametrize("formulation", ["paper", "cascaded"])
def test_shipped_robust_law_leaves_no_steady_error_under_a_constant_disturbance(formulation):
    """The adaptation-quality issue: the shipped law (e-modification, bias neuron, composite
    term, projection: bounded) reaches the Lemma-2 setting's steady state with |e| < 1 mm on
    every axis it controls, where the law before (σ-modification σ = 0.05, γ = 6, no bias
    neuron, no composite term) keeps a bias of > 10 mm."""
    force = (0.3, -0.2, 1.0) if formulation == "cascaded" else (0.0, 0.0, 1.0)
    plant = replace(QUIET, constant_force_world_n=force,
                    constant_torque_body_nm=(0.01, -0.01, 0.005))
    shipped = ControllerParams(adaptive=True)
    before = AdaptationParams(rate=(6.0, 6.0, 6.0, 10.0, 10.0, 2.0), leakage="sigma",
                              sigma_modification=0.05, bias_rate=(0.0,) * 6,
                              prediction_weight=(0.0,) * 6)
    sigma = replace(shipped, adaptation=before)  # its bias neuron, at rate 0, stays 0
    result = simulate_batch([_hover_flight(formulation, 1, plant, shipped, "shipped"),
                             _hover_flight(formulation, 1, plant, sigma, "sigma")], 60.0)
    axes = slice(0, 3) if formulation == "cascaded" else slice(2, 3)
    steady = [np.abs(r.series["position_m"] - r.series["reference_position_m"])[-1000:, axes]
              .mean(axis=0).max() for r in result.records]
    assert steady[0] < 1e-3, steady
    assert steady[1] > 1e-2, steady


def test_without_adaptation_the_same_disturbance_leaves_a_steady_error():
    """Contrast for Lemma 2: the non-adaptive law keeps a steady z error under the same force."""
    plant = replace(QUIET, constant_force_world_n=(0.0, 0.0, 1.0))
    result = simulate_batch([_hover_flight("paper", 1, plant,
                                           ControllerParams(adaptive=False))], 20.0)
    rec = result.records[0]
    e_z = (rec.series["position_m"] - rec.series["reference_position_m"])[-100:, 2]
    assert e_z.mean() > 0.02  # pushed up by the force, not corrected


def _long_noisy_run(formulation: str) -> tuple[np.ndarray, np.ndarray, float]:
    """30 simulated minutes of noisy hover: robust law and plain Eq. (24) side by side."""
    plant = replace(PlantParams(), initial_position_m=(0.0, 0.0, 1.0),
                    sensor=SensorParams(position_noise_m=0.002, attitude_noise_rad=0.005,
                                        gyro_noise_radps=0.02))
    robust = ControllerParams(adaptive=True)
    plain = replace(robust, adaptation=replace(robust.adaptation, sigma_modification=0.0,
                                               weight_bound=(1e9,) * 6))
    assert robust.adaptation.leakage == "e_modification" and robust.rbf.bias
    flights = [_hover_flight(formulation, 11, plant, robust, "robust"),
               _hover_flight(formulation, 11, plant, plain, "plain")]
    norms: list[float] = []
    result = simulate_batch(flights, 1800.0)
    norms = result.weights_norm
    err = np.abs(result.records[0].series["position_m"]
                 - result.records[0].series["reference_position_m"])
    return norms, result.final_weights, float(err[-6000:].mean())


@pytest.mark.slow
def test_weights_stay_bounded_under_noise_for_30_minutes():
    """The shipped robust law (e-modification + projection, bias neuron) keeps λ̂ bounded over
    30 min of sensor noise; plain Eq. (24) drifts. Both formulations run in parallel
    processes."""
    with ProcessPoolExecutor(max_workers=2) as pool:
        results = dict(zip(["paper", "cascaded"], pool.map(_long_noisy_run,
                                                           ["paper", "cascaded"])))
    bound = np.asarray(AdaptationParams().weight_bound)
    for formulation, (norms, weights, mean_err) in results.items():
        robust_cols = np.linalg.norm(weights[0], axis=0)
        assert np.all(robust_cols <= bound * (1 + 1e-9)), formulation
        assert norms[1] > 2.0 * norms[0], (formulation, norms)  # plain law drifted further
        assert mean_err < 0.02, (formulation, mean_err)  # and the robust loop still tracks
