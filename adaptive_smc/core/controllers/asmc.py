"""Neural-network adaptive sliding-mode control (ASMC) — the paper's §III, corrected.

State ``x = [x, y, z, φ, θ, ψ]`` (world ENU position, ZYX Euler angles), error ``e = x − x_r``,
sliding surface ``S = ė + K e`` (Eq. (15)), Gaussian-RBF disturbance estimate ``Δ̂ = λ̂ᵀH``
(Eq. (20)–(22)), update ``λ̂̇ = γ H Sᵀ`` (Eq. (24)) with robust modifications
(:mod:`.adaptation`). Corrections to the printed equations (``docs/control-law.md``):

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

from ..numeric import BATCH, SCALAR
from ..rotations import (
    euler_from_quaternion_ops,
    euler_rates_from_body_rates_ops,
    quaternion_from_euler_ops,
    wrap_angle,
)
from ..vehicle import GRAVITY_MPS2, VehicleParams, rotor_thrust_components
from .adaptation import AdaptationParams, RobustAdaptation
from .interface import ControlOutput, ReferenceSample, VehicleState
from .rbf import RBFNetwork
from .thrust_vector import attitude_and_thrust, limit_tilt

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
    """

    n_neurons: int = 40
    input: str = "velocity"
    width: float = 1.0
    velocity_range_mps: float = 1.0
    rate_range_radps: float = 2.0
    position_low_m: tuple[float, float, float] = (-1.0, -1.0, 0.0)
    position_high_m: tuple[float, float, float] = (1.0, 1.0, 2.0)

    def network(self) -> RBFNetwork:
        """The RBF network these parameters describe."""
        v, w = self.velocity_range_mps, self.rate_range_radps
        low = [-v, -v, -v, -w, -w, -w]
        high = [v, v, v, w, w, w]
        if self.input == "velocity_position":
            low += list(self.position_low_m)
            high += list(self.position_high_m)
        return RBFNetwork.halton_grid(self.n_neurons, np.array(low), np.array(high), self.width)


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


_TRUE, _FALSE = np.array([True]), np.array([False])  # read-only masks of the float path
_TRUE.flags.writeable = _FALSE.flags.writeable = False

INPUT_BOUND = 1e6
"""Largest magnitude accepted in any state or reference component (m, m/s, rad/s, m/s²)."""

_IDENTITY_STATE = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
"""Substitute state (13,) for a non-finite input: at rest, level (position: the reference)."""


class AdaptiveSlidingModeController:
    """The ASMC for B vehicles (one parameter set each; formulation, network and model shared).

    Implements :class:`~.interface.Controller`. The law is written once, component-wise, over
    a numeric namespace (:mod:`adaptive_smc.core.numeric`): Python floats for one vehicle
    (fast enough for a 500 Hz loop), NumPy (B,) arrays for a batch of simulated flights.
    """

    def __init__(self, params: list[ControllerParams], scalar: bool | None = None) -> None:
        """Args: params, one per vehicle; scalar: use the float path (default: when B = 1).

        The simulator passes ``scalar=False`` so that a flight gives bit-identical results
        alone or in a batch (``math`` and NumPy trigonometry may differ in the last ulp).
        """
        if not params:
            raise ValueError("AdaptiveSlidingModeController: need at least one parameter set")
        first = params[0]
        if first.formulation not in FORMULATIONS:
            raise ValueError(f"formulation: {first.formulation!r}; allowed: {FORMULATIONS}")
        if first.rbf.input not in NN_INPUTS:
            raise ValueError(f"rbf.input: {first.rbf.input!r}; allowed: {NN_INPUTS}")
        for p in params[1:]:
            if (p.formulation, p.rbf, p.vehicle) != (first.formulation, first.rbf, first.vehicle):
                raise ValueError("AdaptiveSlidingModeController: formulation, rbf and vehicle "
                                 "must be equal across a batch")
        self.params = params
        self.formulation = first.formulation
        self.network = first.rbf.network()
        self._use_position = first.rbf.input == "velocity_position"
        self._scalar = len(params) == 1 if scalar is None else scalar
        if self._scalar and len(params) != 1:
            raise ValueError("AdaptiveSlidingModeController: the float path needs B = 1")
        self._ops = SCALAR if self._scalar else BATCH
        vehicle = first.vehicle
        self._vehicle = vehicle
        self._mass = vehicle.mass_kg
        self._inertia = tuple(float(j) for j in vehicle.inertia_kgm2)
        self._u1_max = 4.0 * vehicle.rotor_thrust_max_n / vehicle.mass_kg
        self._k = self._gains([p.surface_slope for p in params])
        self._c1 = self._gains([p.reaching_gain for p in params])
        self._c2 = self._gains([p.switching_gain for p in params])
        self._phi = self._gains([p.boundary_layer for p in params])
        self._kp, self._kd, self._max_tilt, self._min_cos = self._gains(
            [(p.tilt_kp, p.tilt_kd, p.max_tilt_rad, p.min_tilt_cos) for p in params])
        self._adaptation = RobustAdaptation(
            [p.adaptation for p in params], np.array([p.adaptive for p in params]),
            np.array([p.boundary_layer for p in params], dtype=float))
        self._max_dt = min(p.max_dt_s for p in params)
        self.weights = np.zeros((len(params), self.network.n_neurons, 6))
        self.adapting = True
        """False holds λ̂ (the estimate is still applied): frozen adaptation."""
        self._last_t: float | None = None

    def _gains(self, rows: list[tuple]) -> tuple:
        """Per-component gains: floats when equal across the batch, else (B,) arrays."""
        arr = np.asarray(rows, dtype=float)
        if self._scalar or np.all(arr == arr[0]):
            return tuple(float(v) for v in arr[0])
        return tuple(np.ascontiguousarray(arr[:, j]) for j in range(arr.shape[1]))

    def _unpack(self, arr: np.ndarray) -> list:
        """(B, k) array → k components (floats for one vehicle, (B,) arrays for a batch)."""
        return arr[0].tolist() if self._scalar else list(np.ascontiguousarray(arr.T))

    def _pack(self, components: list) -> np.ndarray:
        """k components → (B, k) array."""
        if self._scalar:
            return np.array([components], dtype=float)
        out = np.empty((len(self.params), len(components)))
        for j, c in enumerate(components):
            out[:, j] = c
        return out

    def _inputs(self, state: VehicleState, reference: ReferenceSample) -> tuple:
        """State (13) and reference (11) components, and the (B,) mask of valid vehicles.

        A value is valid when finite and within ±:data:`INPUT_BOUND` (beyond that squares
        overflow and no vehicle is there). A vehicle with an invalid state is controlled as if
        at rest, level, at its reference position; an invalid reference is replaced by "hold
        the current position, heading 0". Such vehicles do not adapt and are flagged
        ``guarded``.
        """
        arrays = (state.position_m, state.velocity_mps, state.orientation_wxyz,
                  state.angular_velocity_radps)
        refs = (reference.position_m, reference.velocity_mps, reference.acceleration_mps2,
                reference.yaw_rad[:, None], reference.yaw_rate_radps[:, None])
        if self._scalar:
            x = [v for a in arrays for v in a[0].tolist()]
            r = [v for a in refs for v in a[0].tolist()]
            x_ok = all(math.isfinite(v) and abs(v) <= INPUT_BOUND for v in x)
            r_ok = all(math.isfinite(v) and abs(v) <= INPUT_BOUND for v in r)
            if not r_ok:
                r = (x[0:3] if x_ok else [0.0, 0.0, 0.0]) + [0.0] * 8
            if not x_ok:
                x = r[0:3] + _IDENTITY_STATE[3:].tolist()
            return x, r, _TRUE if x_ok and r_ok else _FALSE
        z = np.concatenate(arrays, axis=1)
        ref = np.concatenate(refs, axis=1)
        z_ok = (np.abs(z) <= INPUT_BOUND).all(axis=1)  # False for NaN too
        r_ok = (np.abs(ref) <= INPUT_BOUND).all(axis=1)
        if not r_ok.all():
            hold = np.zeros_like(ref)
            hold[:, :3] = np.where(z_ok[:, None], z[:, :3], 0.0)
            ref = np.where(r_ok[:, None], ref, hold)
        if not z_ok.all():
            safe = np.tile(_IDENTITY_STATE, (self.size, 1))
            safe[:, :3] = ref[:, :3]
            z = np.where(z_ok[:, None], z, safe)
        return self._unpack(z), self._unpack(ref), z_ok & r_ok

    @property
    def size(self) -> int:
        """Number of vehicles B."""
        return len(self.params)

    def reset(self) -> None:
        """Zero the weights λ̂ and forget the time base."""
        self.weights[:] = 0.0
        self._last_t = None

    def take_adaptation_from(self, other: AdaptiveSlidingModeController) -> None:
        """Continue from ``other``'s weights and time base (a live retune keeps what was
        learned). Raises ValueError when the networks differ in shape."""
        if other.weights.shape != self.weights.shape:
            raise ValueError(f"weights shape {other.weights.shape} != {self.weights.shape}")
        self.weights = other.weights.copy()
        self.adapting = other.adapting
        self._last_t = other._last_t

    def update(self, t_s: float, state: VehicleState, reference: ReferenceSample) -> ControlOutput:
        """One ASMC step (see the module docstring for the law)."""
        x, r, finite = self._inputs(state, reference)
        ops = self._ops

        roll, pitch, yaw = euler_from_quaternion_ops(ops, *x[6:10])
        rates = euler_rates_from_body_rates_ops(ops, roll, pitch, *x[10:13])
        xi = x[3:6] + rates + (x[0:3] if self._use_position else [])
        features = self.network.features(self._pack(xi))
        estimate = (features[:, None, :] @ self.weights)[:, 0, :]
        d = self._unpack(estimate)

        e_p = [x[i] - r[i] for i in range(3)]
        de_p = [x[3 + i] - r[3 + i] for i in range(3)]
        s_p = [de_p[i] + self._k[i] * e_p[i] for i in range(3)]
        if self.formulation == "paper":
            u1, euler_ref, slack, guard = self._paper_translation(
                ops, r, e_p, de_p, s_p, (roll, pitch, yaw), d)
        else:
            u1, euler_ref, guard = self._cascaded_translation(ops, r, de_p, s_p, x[6:10], d)
            slack = [0.0, 0.0]

        euler = (roll, pitch, yaw)
        e_att = [euler[i] - euler_ref[i] for i in range(3)]
        e_att[2] = wrap_angle(e_att[2])
        de_att = [rates[0], rates[1], rates[2] - r[10]]
        s_att = [de_att[i] + self._k[3 + i] * e_att[i] for i in range(3)]
        torque = [self._inertia[i] * (
            -d[3 + i] - self._k[3 + i] * de_att[i] - self._c1[3 + i] * s_att[i]
            - self._c2[3 + i] * ops.clip(s_att[i] / self._phi[3 + i], -1.0, 1.0))
            for i in range(3)]
        thrust = self._mass * u1
        rotors, saturated = _allocate(ops, self._vehicle, thrust, torque)
        surface = self._pack(s_p + s_att)

        dt = 0.0 if self._last_t is None else t_s - self._last_t
        self._last_t = t_s
        if dt > 0.0 and self.adapting and self._adaptation.active:
            new_w = self._adaptation.step(self.weights, features, surface, min(dt, self._max_dt))
            self.weights = new_w if finite is _TRUE or finite.all() else np.where(
                finite[:, None, None], new_w, self.weights)

        quat = quaternion_from_euler_ops(ops, *euler_ref)
        # One array for every per-vehicle output; the fields are views into it.
        packed = self._pack([thrust, *torque, *rotors, *quat, *euler_ref, *slack,
                             ops.where(saturated, 1.0, 0.0), ops.where(guard, 1.0, 0.0)])
        return ControlOutput(
            thrust_n=packed[:, 0],
            torque_nm=packed[:, 1:4],
            rotor_thrust_n=packed[:, 4:8],
            attitude_reference_wxyz=packed[:, 8:12],
            euler_reference_rad=packed[:, 12:15],
            disturbance_estimate=estimate,
            sliding_surface=surface,
            slack=packed[:, 15:17],
            saturated=packed[:, 17] > 0.5,
            guarded=(packed[:, 18] > 0.5) | ~finite,
        )

    def _paper_translation(self, ops, r: list, e_p: list, de_p: list, s_p: list,
                           euler: tuple, d: list):
        """Fix 2 (tilt references) and the z/x/y rows of G⁻¹ (fix 3) for ``paper``."""
        roll, pitch, yaw = euler
        a_x = r[6] - self._kd * de_p[0] - self._kp * e_p[0]
        a_y = r[7] - self._kd * de_p[1] - self._kp * e_p[1]
        phi_r, theta_r = tilt_reference(ops, a_x, a_y, yaw, self._max_tilt)
        cy, sy = ops.cos(yaw), ops.sin(yaw)
        # w = −f − Δ̂ + ẍ_r − K ė − C1 S − C2 sat(S/Φ), translational rows; −f = +g e_z.
        w = [r[6 + i] - d[i] - self._k[i] * de_p[i] - self._c1[i] * s_p[i]
             - self._c2[i] * ops.clip(s_p[i] / self._phi[i], -1.0, 1.0) for i in range(3)]
        w[2] = w[2] + GRAVITY_MPS2
        cr, sr, cp, sp = ops.cos(roll), ops.sin(roll), ops.cos(pitch), ops.sin(pitch)
        g_x = cr * sp * cy + sr * sy
        g_y = cr * sp * sy - sr * cy
        g_z = cr * cp
        guard = g_z < self._min_cos
        u1 = ops.clip(w[2] / ops.maximum(g_z, self._min_cos), 0.0, self._u1_max)
        slack = [w[0] - g_x * u1, w[1] - g_y * u1]
        return u1, (phi_r, theta_r, r[9]), slack, guard

    def _cascaded_translation(self, ops, r: list, de_p: list, s_p: list, quat: list, d: list):
        """Thrust vector → collective thrust and attitude reference for ``cascaded``."""
        a = [r[6 + i] - self._k[i] * de_p[i] - self._c1[i] * s_p[i]
             - self._c2[i] * ops.clip(s_p[i] / self._phi[i], -1.0, 1.0) - d[i] for i in range(3)]
        f_x, f_y, f_z, guard = limit_tilt(ops, a[0], a[1], a[2], self._max_tilt)
        u1, euler_ref = attitude_and_thrust(ops, f_x, f_y, f_z, r[9], quat, self._u1_max)
        return u1, euler_ref, guard


def tilt_reference(ops, a_x, a_y, yaw, max_tilt) -> tuple:
    """Fix 2: roll/pitch references (φ_r, θ_r) [rad] for desired accelerations a_x, a_y [m/s²].

    Small-angle Eq. (6)–(7): ``[ẍ, ÿ] = g M(ψ) [θ, φ]`` with ``M = [[cψ, sψ], [sψ, −cψ]]``
    and ``M⁻¹ = M``, so ``θ_r = (cψ a_x + sψ a_y)/g`` and ``φ_r = (sψ a_x − cψ a_y)/g``, each
    clipped to ±``max_tilt``. (The printed Eq. (16)–(17), ``θ_r = ė_x + k e_x``, has the
    opposite sign — positive feedback — and no ψ.)
    """
    cy, sy = ops.cos(yaw), ops.sin(yaw)
    theta_r = ops.clip((cy * a_x + sy * a_y) / GRAVITY_MPS2, -max_tilt, max_tilt)
    phi_r = ops.clip((sy * a_x - cy * a_y) / GRAVITY_MPS2, -max_tilt, max_tilt)
    return phi_r, theta_r


def _allocate(ops, vehicle: VehicleParams, thrust, torque: list) -> tuple[list, object]:
    """Inverse of Eq. (5) with per-rotor clamping, component-wise; returns (F_1..F_4, saturated).
    """
    raw = rotor_thrust_components(vehicle, thrust, *torque)
    lo, hi = vehicle.rotor_thrust_min_n, vehicle.rotor_thrust_max_n
    clamped = [ops.clip(f, lo, hi) for f in raw]
    saturated = False
    for f, c in zip(raw, clamped):
        saturated = ops.logical_or(saturated, ops.abs(f - c) > 1e-9)
    return clamped, saturated
