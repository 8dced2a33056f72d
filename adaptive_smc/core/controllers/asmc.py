"""Neural-network adaptive sliding-mode control (ASMC) — the paper's §III, corrected.

State ``x = [x, y, z, φ, θ, ψ]`` (world ENU position, ZYX Euler angles), error ``e = x − x_r``,
sliding surface ``S = ė + K e`` (Eq. (15)), Gaussian-RBF disturbance estimate ``Δ̂ = λ̂ᵀH``
(Eq. (20)–(22)), update ``λ̂̇ = γ H Sᵀ`` (Eq. (24)) with robust modifications
(:mod:`.adaptation`) and a composite term from the prediction error of the measured
acceleration (:mod:`.composite`, ``adaptation.prediction_weight``). Corrections to the
printed equations (``docs/control-law.md``):

1. Eq. (23) omits ``−K ė``. With ``S = ė + K e`` the control must be
   ``U = G⁻¹[−f − λ̂ᵀH + ẍ_r − K ė − C1 S − C2 sat(S/Φ)]``; only then is
   ``Ṡ = −C1 S − C2 sat(S/Φ) + λ̃ᵀH + ε`` and (25)–(27) hold.
2. Eq. (16)–(17) have the destabilising sign and ignore ψ. Small-angle Eq. (6)–(7) give
   ``[ẍ, ÿ] = g M(ψ) [θ, φ]``, ``M = [[cψ, sψ], [sψ, −cψ]] = M⁻¹``, so for desired
   accelerations ``a = ẍ_r − k_d ė − k_p e``: ``θ_r = (cψ a_x + sψ a_y)/g``,
   ``φ_r = (sψ a_x − cψ a_y)/g``.
3. g(x), f(x), f_ex of Eq. (12) derived from (6)–(11): ``f = [0, 0, −g, 0, 0, 0]ᵀ`` and the
   6×6 augmented ``G = [g(x), g_s]`` (Eq. (14)) has
   column u1 = ``[cφsθcψ + sφsψ, cφsθsψ − sφcψ, cφcθ, 0, 0, 0]``, u2 = ``l e_4``,
   u3 = ``l e_5``, u4 = ``e_6``, u5 = ``e_1``, u6 = ``e_2``. Its inverse is closed-form:
   ``u1 = w_z/(cφcθ)``, ``u2 = w_φ/l``, ``u3 = w_θ/l``, ``u4 = w_ψ``,
   ``u5 = w_x − G_11 u1``, ``u6 = w_y − G_21 u1``; ``cφcθ`` is kept ≥ ``min_tilt_cos`` so
   no inf/NaN can appear.
4. sign(S) → sat(S/Φ) (boundary layer Φ, J.-J. E. Slotine, W. Li, *Applied Nonlinear
   Control*, 1991, §7.2).

Physical inputs from Eq. (5) and (9)–(11): ``T = m u1``, ``τ_x = J_x (u2 l)``,
``τ_y = J_y (u3 l)``, ``τ_z = J_z u4`` — i.e. ``τ = J w_att``.

Formulations (brief §4):

``paper``
    The augmented system above. Known limit: the x, y rows reach only the slack inputs
    u5, u6, so Δ̂_x, Δ̂_y never reach the motors; x, y are controlled through φ_r, θ_r (fix 2).
``cascaded``
    The same sliding surfaces, network and update law, applied to the translational dynamics:
    ``a_d = p̈_r − K ė − C1 s − C2 sat(s/Φ) − Δ̂_p``, thrust vector ``m(a_d + g e_z)`` →
    collective thrust (its projection on the body z axis) and attitude reference (body z along
    the thrust vector, heading ψ_r), attitude tracked by the φ, θ, ψ rows. With the attitude
    tracked, ``ṡ = −C1 s − C2 sat(s/Φ) + λ̃_pᵀH + ε`` and the same Lyapunov argument holds.

Non-adaptive (flight cases 1 and 2): the same law with ``adaptive = False`` (λ̂ ≡ 0).

Frozen adaptation (:attr:`AdaptiveSlidingModeController.adapting` False): the estimate λ̂ᵀH is
still applied but λ̂ is held — used while a real vehicle stands on the ground, where the
"disturbance" of the ground's reaction is not one to learn (docs/mavlink.md, take-off).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..jit import kernel
from ..rotations import (
    euler_from_quaternion,
    euler_rates_from_body_rates,
    quaternion_from_euler,
    wrap_angle,
)
from ..vehicle import GRAVITY_MPS2, VehicleParams, rotor_thrust_components
from .adaptation import LEAKAGES, AdaptationParams, robust_update, saturate
from .composite import (
    filtered_features,
    model_acceleration,
    prediction_error,
    state_size,
    stop_filters,
)
from .interface import ControlOutput, ReferenceSample, VehicleState
from .rbf import RBFNetwork, rbf_features
from .thrust_vector import specific_thrust, thrust_and_attitude

FORMULATIONS = ("paper", "cascaded")
NN_INPUTS = ("velocity", "velocity_position")


@dataclass(frozen=True)
class RBFParams:
    """Network shape (equal across a batch).

    Attributes:
        n_neurons: N (paper: 40).
        input: ``velocity`` (ẋ, the paper) or ``velocity_position`` ([ẋ, p]).
        width: σ of Eq. (22) in normalised units.
        velocity_range_mps: half-width of the box the centres cover for ẋ, ẏ, ż [m/s].
        rate_range_radps: half-width for φ̇, θ̇, ψ̇ [rad/s].
        position_low_m, position_high_m: box for x, y, z when the input includes position [m].
        bias: a constant bias neuron after the N Gaussians (:mod:`.rbf`; its rate is
            ``adaptation.bias_rate``).
    """

    n_neurons: int = 40
    input: str = "velocity"
    width: float = 1.0
    velocity_range_mps: float = 1.0
    rate_range_radps: float = 2.0
    position_low_m: tuple[float, float, float] = (-1.0, -1.0, 0.0)
    position_high_m: tuple[float, float, float] = (1.0, 1.0, 2.0)
    bias: bool = True

    def network(self) -> RBFNetwork:
        """The RBF network these parameters describe."""
        v, w = self.velocity_range_mps, self.rate_range_radps
        low = [-v, -v, -v, -w, -w, -w]
        high = [v, v, v, w, w, w]
        if self.input == "velocity_position":
            low += list(self.position_low_m)
            high += list(self.position_high_m)
        return RBFNetwork.halton_grid(self.n_neurons, np.array(low), np.array(high), self.width,
                                      self.bias)


@dataclass(frozen=True)
class ControllerParams:
    """All tunables of the ASMC for one vehicle. Vectors are ordered x, y, z, φ, θ, ψ.

    Attributes:
        formulation: ``paper`` or ``cascaded`` (equal across a batch).
        adaptive: run the adaptation (case 3) or not (cases 1–2).
        vehicle: the controller's *model* of the vehicle.
        surface_slope: K of Eq. (15) [1/s].
        reaching_gain: C1 of Eq. (23) [1/s].
        switching_gain: C2 of Eq. (23) [m/s², rad/s²] (≥ ε_M).
        boundary_layer: Φ of sat(S/Φ) [m/s, rad/s].
        tilt_kp, tilt_kd: ``paper`` x/y outer loop gains of fix 2 [1/s², 1/s].
        max_tilt_rad: limit on the tilt reference [rad].
        min_tilt_cos: guard on cos φ cos θ in G⁻¹.
        rbf: network shape; adaptation: update law.
        max_dt_s: longest step the adaptation integrates (guards a stalled input) [s]; a batch
            uses its smallest value.
    """

    formulation: str = "paper"
    adaptive: bool = True
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    surface_slope: tuple[float, ...] = (2.0, 2.0, 2.0, 10.0, 10.0, 4.0)
    reaching_gain: tuple[float, ...] = (2.0, 2.0, 3.0, 10.0, 10.0, 4.0)
    switching_gain: tuple[float, ...] = (0.5, 0.5, 0.5, 2.0, 2.0, 0.5)
    boundary_layer: tuple[float, ...] = (0.3, 0.3, 0.1, 0.5, 0.5, 0.5)
    tilt_kp: float = 6.0
    tilt_kd: float = 5.0
    max_tilt_rad: float = 0.5
    min_tilt_cos: float = 0.2
    rbf: RBFParams = field(default_factory=RBFParams)
    adaptation: AdaptationParams = field(default_factory=AdaptationParams)
    max_dt_s: float = 0.05


INPUT_BOUND = 1e6
"""Largest magnitude accepted in any state or reference component (m, m/s, rad/s, m/s²)."""

# Per-vehicle parameter table (B, 10, 6) read by the kernels: rows of six (x, y, z, φ, θ, ψ) …
_K, _C1, _C2, _PHI, _RATE, _BOUND, _MISC, _ADAPT, _BIAS_RATE, _PREDICTION = range(10)
# … and the columns of rows _MISC and _ADAPT.
_TILT_KP, _TILT_KD, _MAX_TILT, _MIN_COS, _SIGMA, _DEAD_ZONE = range(6)
_LEAKAGE, _LEAK_START, _FILTER, _FILTER_ORDER = range(4)
# The controller's vehicle model (10,), shared by the batch.
_MASS, _J, _U1_MAX, _ARM, _RHO, _F_MIN, _F_MAX, _MOTOR_TAU = 0, 1, 4, 5, 6, 7, 8, 9
# Columns of the packed output (B, 29) (ControlOutput's float fields are views into it) and of
# the flags (B, 2).
_THRUST, _TORQUE, _ROTORS, _QUAT, _EULER_REF, _SLACK, _ESTIMATE, _SURFACE, _N_OUT = (
    0, 1, 4, 8, 12, 15, 17, 23, 29)
_SATURATED, _GUARDED = 0, 1
# The index of each ControlOutput field's view, built once (a step builds no slice objects).
_THRUST_VIEW, _TORQUE_VIEW, _ROTORS_VIEW, _QUAT_VIEW, _EULER_REF_VIEW, _SLACK_VIEW, \
    _ESTIMATE_VIEW, _SURFACE_VIEW = ((slice(None), columns) for columns in (
        _THRUST, slice(_TORQUE, _ROTORS), slice(_ROTORS, _QUAT), slice(_QUAT, _EULER_REF),
        slice(_EULER_REF, _SLACK), slice(_SLACK, _ESTIMATE), slice(_ESTIMATE, _SURFACE),
        slice(_SURFACE, _N_OUT)))
_SATURATED_VIEW, _GUARDED_VIEW = (slice(None), _SATURATED), (slice(None), _GUARDED)

_wrap_angle = kernel(wrap_angle)
""":func:`~adaptive_smc.core.rotations.wrap_angle`, compiled for the kernels (float in, out)."""


class AdaptiveSlidingModeController:
    """The ASMC for B vehicles (one parameter set each; formulation, network and model shared).

    Implements :class:`~.interface.Controller`. The law is compiled (:func:`asmc_law`, one
    vehicle in scalar form, looped over the batch by :func:`asmc_step`), so one vehicle and a
    batch of simulated flights run the same code and a flight gives identical results alone or
    in a batch. Per-vehicle gains may differ across the batch.
    """

    def __init__(self, params: list[ControllerParams]) -> None:
        """Args: params, one per vehicle (one compiled path for any B)."""
        if not params:
            raise ValueError("AdaptiveSlidingModeController: need at least one parameter set")
        first = params[0]
        if first.formulation not in FORMULATIONS:
            raise ValueError(f"formulation: {first.formulation!r}; allowed: {FORMULATIONS}")
        if first.rbf.input not in NN_INPUTS:
            raise ValueError(f"rbf.input: {first.rbf.input!r}; allowed: {NN_INPUTS}")
        for p in params:
            if p.adaptation.leakage not in LEAKAGES:
                raise ValueError(f"adaptation.leakage: {p.adaptation.leakage!r}; allowed: "
                                 f"{LEAKAGES}")
            if not 0.0 < p.adaptation.leak_start <= 1.0:
                raise ValueError(f"adaptation.leak_start: {p.adaptation.leak_start}; allowed: "
                                 "(0, 1]")
            if p.adaptation.prediction_filter_order not in (1, 2, 3, 4):
                raise ValueError("adaptation.prediction_filter_order: "
                                 f"{p.adaptation.prediction_filter_order!r}; allowed: 1, 2, 3, 4")
            if not p.adaptation.prediction_filter_radps > 0.0:
                raise ValueError("adaptation.prediction_filter_radps: "
                                 f"{p.adaptation.prediction_filter_radps}; allowed: > 0")
        for p in params[1:]:
            if (p.formulation, p.rbf, p.vehicle) != (first.formulation, first.rbf, first.vehicle):
                raise ValueError("AdaptiveSlidingModeController: formulation, rbf and vehicle "
                                 "must be equal across a batch")
        self.params = params
        self.formulation = first.formulation
        self.network = first.rbf.network()
        self._cascaded = first.formulation == "cascaded"
        self._centres = np.ascontiguousarray(self.network.centres, dtype=float)
        self._scale, self._offset = self.network.scale, self.network.offset
        self._exponent_gain = self.network.exponent_gain
        v = first.vehicle
        self._model = np.array([v.mass_kg, *v.inertia_kgm2, 4.0 * v.rotor_thrust_max_n / v.mass_kg,
                                v.arm_length_m, v.moment_ratio_m, v.rotor_thrust_min_n,
                                v.rotor_thrust_max_n, v.motor_time_constant_s], dtype=float)
        self._table = _parameter_table(params)
        self._active = bool(np.any(self._table[:, _RATE] > 0.0)
                            or (first.rbf.bias and np.any(self._table[:, _BIAS_RATE] > 0.0)))
        self._max_dt = min(p.max_dt_s for p in params)
        self._weights = np.zeros((len(params), self.network.n_features, 6))
        self._filters = np.zeros((len(params), state_size(
            self.network.n_features, max(p.adaptation.prediction_filter_order for p in params))))
        self.adapting = True
        """False holds λ̂ (the estimate is still applied): frozen adaptation."""
        self._last_t: float | None = None
        # Compile the kernels (or load them from the cache) now rather than in the first
        # control step, which a real-time loop must not wait for; a first step adapts nothing.
        b, zero = len(params), np.zeros((len(params), 3))
        self.update(0.0, VehicleState(zero, zero, np.tile([1.0, 0.0, 0.0, 0.0], (b, 1)), zero),
                    ReferenceSample(zero, zero, zero, np.zeros(b), np.zeros(b)))
        self._last_t = None

    @property
    def weights(self) -> np.ndarray:
        """λ̂ (B, N, 6), updated in place by :meth:`update` (assigning stores a copy)."""
        return self._weights

    @weights.setter
    def weights(self, value: np.ndarray) -> None:
        value = np.array(value, dtype=float)
        if value.shape != self._weights.shape:
            raise ValueError(f"weights shape {value.shape} != {self._weights.shape}")
        self._weights = value

    @property
    def size(self) -> int:
        """Number of vehicles B."""
        return len(self.params)

    def reset(self) -> None:
        """Zero the weights λ̂, stop the prediction filters and forget the time base."""
        self._weights[:] = 0.0
        self._filters[:] = 0.0
        self._last_t = None

    def take_adaptation_from(self, other: AdaptiveSlidingModeController) -> None:
        """Continue from ``other``'s weights, prediction filters and time base (a live retune
        keeps what was learned; filters of another order restart from rest). Raises
        ValueError when the networks differ in shape."""
        self.weights = other.weights
        if other._filters.shape == self._filters.shape:
            self._filters = other._filters.copy()
        self.adapting = other.adapting
        self._last_t = other._last_t

    def update(self, t_s: float, state: VehicleState, reference: ReferenceSample) -> ControlOutput:
        """One ASMC step (see the module docstring for the law and :func:`guard_inputs` for
        invalid inputs). The adaptation integrates the time since the previous call (none on
        the first call, at most ``max_dt_s``), unless frozen (:attr:`adapting`); after a longer
        gap the prediction filters restart from rest."""
        dt = 0.0 if self._last_t is None else t_s - self._last_t
        self._last_t = t_s
        dt_adapt = min(dt, self._max_dt) if dt > 0.0 and self.adapting and self._active else 0.0
        if dt > self._max_dt:  # a gap the prediction filters cannot span: restart from rest
            for filters in self._filters:
                stop_filters(filters)
        b = len(self.params)
        out = np.empty((b, _N_OUT))
        flags = np.empty((b, 2), dtype=np.bool_)
        asmc_step(self._cascaded, state.position_m, state.velocity_mps, state.orientation_wxyz,
                  state.angular_velocity_radps, reference.position_m, reference.velocity_mps,
                  reference.acceleration_mps2, reference.yaw_rad, reference.yaw_rate_radps,
                  self._table, self._model, self._centres, self._scale, self._offset,
                  self._exponent_gain, self._weights, self._filters, dt_adapt, out, flags)
        return ControlOutput(  # positional: a third of the keyword call's cost
            out[_THRUST_VIEW],
            out[_TORQUE_VIEW],
            out[_ROTORS_VIEW],
            out[_QUAT_VIEW],
            out[_EULER_REF_VIEW],
            out[_ESTIMATE_VIEW],
            out[_SURFACE_VIEW],
            out[_SLACK_VIEW],
            flags[_SATURATED_VIEW],
            flags[_GUARDED_VIEW])


def _parameter_table(params: list[ControllerParams]) -> np.ndarray:
    """The per-vehicle parameter table (B, 10, 6) of the kernels (rows ``_K`` …
    ``_PREDICTION``)."""
    table = np.zeros((len(params), 10, 6))
    for row, p in zip(table, params):
        a = p.adaptation
        row[_K], row[_C1], row[_C2] = p.surface_slope, p.reaching_gain, p.switching_gain
        row[_PHI], row[_BOUND] = p.boundary_layer, a.weight_bound
        row[_RATE] = a.rate if p.adaptive else 0.0
        row[_BIAS_RATE] = a.bias_rate if p.adaptive else 0.0
        row[_PREDICTION] = a.prediction_weight if p.adaptive else 0.0
        row[_MISC] = (p.tilt_kp, p.tilt_kd, p.max_tilt_rad, p.min_tilt_cos,
                      a.sigma_modification, float(a.dead_zone))
        row[_ADAPT, _LEAKAGE], row[_ADAPT, _LEAK_START] = LEAKAGES.index(a.leakage), a.leak_start
        row[_ADAPT, _FILTER] = a.prediction_filter_radps
        row[_ADAPT, _FILTER_ORDER] = a.prediction_filter_order
    return table


@kernel
def asmc_step(cascaded: bool, position: np.ndarray, velocity: np.ndarray,
              orientation: np.ndarray, angular_velocity: np.ndarray, position_ref: np.ndarray,
              velocity_ref: np.ndarray, acceleration_ref: np.ndarray, yaw_ref: np.ndarray,
              yaw_rate_ref: np.ndarray, table: np.ndarray, model: np.ndarray,
              centres: np.ndarray, scale: np.ndarray, offset: np.ndarray, exponent_gain: float,
              weights: np.ndarray, filters: np.ndarray, dt_adapt_s: float, out: np.ndarray,
              flags: np.ndarray) -> None:
    """One ASMC step of B vehicles: :func:`guard_inputs`, :func:`asmc_law`, then (where
    ``dt_adapt_s`` > 0 and the inputs were valid) :func:`~.composite.prediction_error` and
    :func:`~.adaptation.robust_update` (elsewhere the prediction filters stop), and
    :func:`~.composite.model_acceleration` of the new command.

    Args:
        cascaded: formulation ``cascaded`` (else ``paper``).
        position … angular_velocity: the state (B, 3), (B, 3), (B, 4) q_wxyz, (B, 3)
            (:class:`~.interface.VehicleState`); position_ref … yaw_rate_ref: the reference
            (B, 3) × 3, (B,), (B,) (:class:`~.interface.ReferenceSample`). Read only.
        table: (B, 10, 6) per-vehicle parameters; model: (10,) the vehicle model.
        centres, scale, offset, exponent_gain: the RBF network (:func:`~.rbf.rbf_features`;
            ``weights`` has one row more than ``centres`` with the bias neuron).
        weights: λ̂ (B, F, 6), updated in place; filters: (B, :func:`~.composite.state_size`) the
            prediction filters (:mod:`.composite`), updated in place; dt_adapt_s: adaptation
            step [s] (0: none).
        out: (B, 29) written with the outputs; flags: (B, 2) with saturated, guarded.

    Raises:
        ValueError: an input does not have one row per vehicle.
    """
    n = table.shape[0]
    three, four = (n, 3), (n, 4)
    if not (position.shape == three and velocity.shape == three and orientation.shape == four
            and angular_velocity.shape == three and position_ref.shape == three
            and velocity_ref.shape == three and acceleration_ref.shape == three
            and yaw_ref.shape[0] == n and yaw_rate_ref.shape[0] == n):
        raise ValueError("AdaptiveSlidingModeController: every input needs one row per vehicle")
    x, r = np.empty(13), np.empty(11)
    features, xi = np.empty(weights.shape[1]), np.empty(centres.shape[1])
    error = np.empty(6)
    for b in range(n):
        for i in range(3):
            x[i], x[3 + i], x[10 + i] = position[b, i], velocity[b, i], angular_velocity[b, i]
            r[i], r[3 + i] = position_ref[b, i], velocity_ref[b, i]
            r[6 + i] = acceleration_ref[b, i]
        for i in range(4):
            x[6 + i] = orientation[b, i]
        r[9], r[10] = yaw_ref[b], yaw_rate_ref[b]
        g = table[b]
        valid = guard_inputs(x, r)
        saturated, guarded = asmc_law(cascaded, x, r, g, model, centres, scale, offset,
                                      exponent_gain, weights[b], xi, features, out[b])
        flags[b, _SATURATED] = saturated
        flags[b, _GUARDED] = guarded or not valid
        state = filters[b]
        if dt_adapt_s > 0.0 and valid:
            # xi[:6] holds the measured velocities and Euler rates (the network input)
            order = int(g[_ADAPT, _FILTER_ORDER])
            prediction_error(state, xi, features, weights[b], g[_ADAPT, _FILTER], order,
                             model[_MOTOR_TAU], dt_adapt_s, error)
            robust_update(weights[b], features, out[b, _SURFACE:], g[_RATE], g[_MISC, _SIGMA],
                          g[_BOUND], g[_MISC, _DEAD_ZONE] > 0.5, g[_PHI], dt_adapt_s,
                          int(g[_ADAPT, _LEAKAGE]), g[_ADAPT, _LEAK_START],
                          weights.shape[1] > centres.shape[0], g[_BIAS_RATE],
                          filtered_features(state, features.shape[0], order), error,
                          g[_PREDICTION])
        else:
            stop_filters(state)
        model_acceleration(state, x[6:10], model[_MASS], model[_J:_U1_MAX], model[_ARM],
                           model[_RHO], out[b, _ROTORS:_QUAT])


@kernel
def guard_inputs(x: np.ndarray, r: np.ndarray) -> bool:
    """Replace an invalid state (13,) or reference (11,) in place; True when both were valid.

    A value is valid when finite and within ±:data:`INPUT_BOUND` (beyond that squares overflow
    and no vehicle is there). A vehicle with an invalid state is controlled as if at rest,
    level, at its reference position; an invalid reference is replaced by "hold the current
    position, heading 0". Such vehicles do not adapt and are flagged ``guarded``.
    """
    x_ok, r_ok = within_bound(x), within_bound(r)
    if not r_ok:
        for i in range(r.shape[0]):
            r[i] = x[i] if x_ok and i < 3 else 0.0
    if not x_ok:
        for i in range(x.shape[0]):
            x[i] = r[i] if i < 3 else 0.0
        x[6] = 1.0  # identity attitude
    return x_ok and r_ok


@kernel
def within_bound(values) -> bool:
    """Every value (an array or a homogeneous tuple) finite and within ±INPUT_BOUND
    (``abs(v) <= bound`` is False for NaN)."""
    for v in values:  # noqa: SIM110 (numba compiles no generator expressions)
        if not abs(v) <= INPUT_BOUND:
            return False
    return True


@kernel
def asmc_law(cascaded: bool, x: np.ndarray, r: np.ndarray, g: np.ndarray, model: np.ndarray,
             centres: np.ndarray, scale: np.ndarray, offset: np.ndarray, exponent_gain: float,
             weights: np.ndarray, xi: np.ndarray, features: np.ndarray,
             out: np.ndarray) -> tuple[bool, bool]:
    """The law of the module docstring for one vehicle (valid inputs).

    Args:
        cascaded: formulation; x: state (13,); r: reference (11,); g: parameters (10, 6);
        model: vehicle model (10,); centres … exponent_gain: the network; weights: λ̂ (F, 6);
        xi: (d,) and features: (F,) scratch, ``features`` left holding H(ξ);
        out: (29,) written with the outputs.

    Returns:
        ``(saturated, guarded)``: a rotor limit clipped; a singularity guard (cos φ cos θ,
        tilt limit) acted.
    """
    roll, pitch, yaw = euler_from_quaternion(x[6], x[7], x[8], x[9])
    rates = euler_rates_from_body_rates(roll, pitch, x[10], x[11], x[12])
    # Network input ξ = [ẋ, ẏ, ż, φ̇, θ̇, ψ̇] (, x, y, z): Eq. (20)–(22).
    for i in range(3):
        xi[i], xi[3 + i] = x[3 + i], rates[i]
    for i in range(xi.shape[0] - 6):
        xi[6 + i] = x[i]
    rbf_features(xi, centres, scale, offset, exponent_gain, features)
    d = out[_ESTIMATE:_SURFACE]  # Δ̂ = λ̂ᵀH
    d0 = d1 = d2 = d3 = d4 = d5 = 0.0  # six sums side by side, each in row order
    for n in range(features.shape[0]):
        h, row = features[n], weights[n]
        d0 += h * row[0]
        d1 += h * row[1]
        d2 += h * row[2]
        d3 += h * row[3]
        d4 += h * row[4]
        d5 += h * row[5]
    d[0], d[1], d[2], d[3], d[4], d[5] = d0, d1, d2, d3, d4, d5

    s = out[_SURFACE:]  # S = ė + K e, Eq. (15)
    e_p = (x[0] - r[0], x[1] - r[1], x[2] - r[2])
    de_p = (x[3] - r[3], x[4] - r[4], x[5] - r[5])
    a = np.empty(3)  # ẍ_r − K ė − C1 S − C2 sat(S/Φ) − Δ̂, translational rows
    for i in range(3):
        s[i] = de_p[i] + g[_K, i] * e_p[i]
        a[i] = _reaching_law(g, i, r[6 + i], de_p[i], s[i], d[i])
    if cascaded:
        u1, phi_r, theta_r, yaw_r, guarded = _cascaded_translation(a, r[9], g, x, model[_U1_MAX])
        slack = (0.0, 0.0)
    else:
        u1, phi_r, theta_r, yaw_r, guarded, slack_x, slack_y = _paper_translation(
            a, r, e_p, de_p, g, roll, pitch, yaw, model[_U1_MAX])
        slack = (slack_x, slack_y)
    out[_SLACK], out[_SLACK + 1] = slack

    # Attitude rows: τ = J w_att, w_att = −Δ̂ − K ė − C1 S − C2 sat(S/Φ) (φ̈_r = θ̈_r = ψ̈_r = 0).
    euler_ref = (phi_r, theta_r, yaw_r)
    e_att = (roll - phi_r, pitch - theta_r, _wrap_angle(yaw - yaw_r))
    de_att = (rates[0], rates[1], rates[2] - r[10])
    thrust = model[_MASS] * u1
    out[_THRUST] = thrust
    for i in range(3):
        s[3 + i] = de_att[i] + g[_K, 3 + i] * e_att[i]
        out[_TORQUE + i] = model[_J + i] * _reaching_law(g, 3 + i, 0.0, de_att[i], s[3 + i],
                                                         d[3 + i])
        out[_EULER_REF + i] = euler_ref[i]
    saturated = _allocate(model, thrust, out[_TORQUE:_ROTORS], out[_ROTORS:_QUAT])
    quat = quaternion_from_euler(phi_r, theta_r, yaw_r)
    for i in range(4):
        out[_QUAT + i] = quat[i]
    return saturated, guarded


@kernel
def _reaching_law(g: np.ndarray, i: int, accel_ref: float, de: float, s: float,
                  estimate: float) -> float:
    """Row ``i`` of ``ẍ_r − K ė − C1 S − C2 sat(S/Φ) − Δ̂`` (corrected Eq. (23), fixes 1 and 4)."""
    return (accel_ref - g[_K, i] * de - g[_C1, i] * s - g[_C2, i] * saturate(s / g[_PHI, i])
            - estimate)


@kernel
def _paper_translation(a: np.ndarray, r: np.ndarray, e_p: tuple, de_p: tuple, g: np.ndarray,
                       roll: float, pitch: float, yaw: float, u1_max: float) -> tuple:
    """Fix 2 (tilt references) and the z/x/y rows of G⁻¹ (fix 3) for ``paper``; ``a`` (3,) the
    translational rows of :func:`_reaching_law`.

    Returns ``(u1, φ_r, θ_r, ψ_r, guarded, u5, u6)``; guarded: cos φ cos θ < min_tilt_cos.
    """
    misc = g[_MISC]
    a_x = r[6] - misc[_TILT_KD] * de_p[0] - misc[_TILT_KP] * e_p[0]
    a_y = r[7] - misc[_TILT_KD] * de_p[1] - misc[_TILT_KP] * e_p[1]
    phi_r, theta_r = tilt_reference(a_x, a_y, yaw, misc[_MAX_TILT])
    # w = −f − Δ̂ + ẍ_r − K ė − C1 S − C2 sat(S/Φ), translational rows; −f = +g e_z.
    w_x, w_y, w_z = a[0], a[1], a[2] + GRAVITY_MPS2
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    g_x = cr * sp * cy + sr * sy
    g_y = cr * sp * sy - sr * cy
    g_z = cr * cp
    min_cos = misc[_MIN_COS]
    u1 = min(max(w_z / max(g_z, min_cos), 0.0), u1_max)
    return u1, phi_r, theta_r, r[9], g_z < min_cos, w_x - g_x * u1, w_y - g_y * u1


@kernel
def _cascaded_translation(a: np.ndarray, yaw_ref: float, g: np.ndarray, x: np.ndarray,
                          u1_max: float) -> tuple:
    """Thrust vector → collective thrust and attitude reference for ``cascaded``: the desired
    acceleration ``a_d`` is ``a`` (3,), the translational rows of :func:`_reaching_law`.

    Returns ``(u1, φ_r, θ_r, ψ_r, guarded)``; guarded: the tilt limit acted.
    """
    f_x, f_y, f_z, limited = specific_thrust(a[0], a[1], a[2], g[_MISC, _MAX_TILT])
    u1, phi_r, theta_r, yaw_r = thrust_and_attitude(f_x, f_y, f_z, yaw_ref, x[6], x[7], x[8],
                                                    x[9], u1_max)
    return u1, phi_r, theta_r, yaw_r, limited


@kernel
def tilt_reference(a_x: float, a_y: float, yaw: float, max_tilt: float) -> tuple[float, float]:
    """Fix 2: roll/pitch references (φ_r, θ_r) [rad] for desired accelerations a_x, a_y [m/s²].

    Small-angle Eq. (6)–(7): ``[ẍ, ÿ] = g M(ψ) [θ, φ]`` with ``M = [[cψ, sψ], [sψ, −cψ]]``
    and ``M⁻¹ = M``, so ``θ_r = (cψ a_x + sψ a_y)/g`` and ``φ_r = (sψ a_x − cψ a_y)/g``, each
    clipped to ±``max_tilt``. (The printed Eq. (16)–(17), ``θ_r = ė_x + k e_x``, has the
    opposite sign — positive feedback — and no ψ.)
    """
    cy, sy = math.cos(yaw), math.sin(yaw)
    theta_r = min(max((cy * a_x + sy * a_y) / GRAVITY_MPS2, -max_tilt), max_tilt)
    phi_r = min(max((sy * a_x - cy * a_y) / GRAVITY_MPS2, -max_tilt), max_tilt)
    return phi_r, theta_r


@kernel
def _allocate(model: np.ndarray, thrust: float, torque: np.ndarray, rotors: np.ndarray) -> bool:
    """Inverse of Eq. (5) with per-rotor clamping into ``rotors`` (4,); True if any clamped."""
    raw = rotor_thrust_components(model[_ARM], model[_RHO], thrust, torque[0], torque[1],
                                  torque[2])
    saturated = False
    for i in range(4):
        rotors[i] = min(max(raw[i], model[_F_MIN]), model[_F_MAX])
        saturated = saturated or abs(raw[i] - rotors[i]) > 1e-9
    return saturated
