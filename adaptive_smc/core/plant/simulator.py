"""The truth plant: rigid body + motors + environment + sensing, for B flights at once.

One :class:`BatchPlant` advances B independent flights (each its own parameters and seed) with
a fixed physics step; all arrays carry the flight index first. Per step it

1. evaluates the environment at the current state — per-rotor ground-effect and wall gains,
   wall suction, linear rotor drag against the (gusty) wind, turbulence force and moment — and
   holds them over the step (see :mod:`.rigid_body`);
2. integrates the rigid body and motors with RK4;
3. resolves ground contact when the vehicle has landing gear (:mod:`.ground_contact`:
   standing on the ground, or a hard landing);
4. flags flights that hit the ground or the wall (their state is then frozen: a crash ends the
   flight, and the metrics report it) and records why (:data:`CRASH_CAUSES`).

All of it is one compiled kernel call for any number of steps under the same rotor commands
(:func:`step_flights`, a loop over the flights and steps of scalar arithmetic;
:mod:`adaptive_smc.core.jit`): the headless loop takes the steps between two odometry samples
at once. The random streams stay in Python: each
flight's turbulence and gust noise is drawn from its own generators in chunks
(:class:`~adaptive_smc.core.noise.NormalStream`), and the kernel reads the step's sample from
the chunk.

Linear drag: ``F_d = −R D Rᵀ (v − v_wind)`` with D = diag(d_x, d_y, d_z) [N·s/m], the rotor-drag
model of M. Faessler, A. Franchi, D. Scaramuzza, "Differential flatness of quadrotor dynamics
subject to rotor drag", IEEE RA-L 3(2), 2018 (drag linear in the body-frame air velocity).

The *true disturbance* published for comparison with the controller's estimate (brief §2) is
the acceleration caused by everything the controller's model of Eq. (6)–(11) leaves out of the
environment: ``Δ_lin = (R e_z Σ (g_i − 1) F_i + F_ext) / m`` in world m/s², and
``Δ_ang = J⁻¹ (τ(g ∘ F) − τ(F) + τ_ext)`` in body rad/s² (≈ Euler-angle accelerations near
hover). Rigid-body terms the paper's model also omits (gyroscopic coupling, Euler kinematics,
motor lag) are not part of it; the estimate absorbs them too, and they are small near hover.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..aerodynamics.ground_effect import GroundEffectParams, ground_effect_gain
from ..aerodynamics.turbulence import (
    GustParams,
    TurbulenceParams,
    ornstein_uhlenbeck_coefficients,
    ornstein_uhlenbeck_step,
    turbulence_intensity,
)
from ..aerodynamics.wall_effect import (
    WallParams,
    rotor_wall_distance_m,
    wall_proximity,
    wall_suction_force_n,
    wall_thrust_gain,
)
from ..jit import kernel
from ..noise import NormalStream
from ..rotations import rotation_matrix
from ..vehicle import VehicleParams
from .ground_contact import (
    AIRBORNE,
    HARD_LANDING,
    STANDING,
    GroundContactParams,
    resolve_ground_contact,
)
from .rigid_body import (
    ROTOR,
    STATE_SIZE,
    V_ALLOCATION,
    V_ARM_LENGTH,
    V_INERTIA,
    V_MASS,
    V_ROTOR_BODY,
    V_ROTOR_RADIUS,
    hover_state,
    rk4_step,
    vehicle_table,
)
from .sensors import Odometry, SensorParams, ViconOdometry

CRASH_CAUSES = ("ground", "wall", "non-finite")
"""Why a flight crashed: a rotor hub below the ground plane or a hard landing on the gear; a
rotor disc touching the wall; a state that stopped being finite (the simulation diverged)."""


@dataclass(frozen=True)
class PlantParams:
    """Everything the truth plant of one flight needs.

    Attributes:
        vehicle: the true vehicle (may differ from the controller's model).
        ground_effect, wall, turbulence, gusts: environment models.
        ground_contact: landing gear (off: any ground contact is a crash).
        drag_nspm: body-frame linear drag coefficients (d_x, d_y, d_z) [N·s/m].
        physics_rate_hz: RK4 rate [Hz] (≥ 500 by the brief; equal across a batch).
        sensor: odometry model.
        initial_position_m: start position (world ENU) [m]; the vehicle starts at rest, level.
        initial_yaw_rad: start yaw [rad].
        constant_force_world_n: a constant unknown force (world ENU) [N] — e.g. a tether or an
            offset payload; the setting of the paper's Lemma 2.
        constant_torque_body_nm: a constant unknown moment (body FLU) [N·m].
    """

    vehicle: VehicleParams = field(default_factory=VehicleParams)
    ground_effect: GroundEffectParams = field(default_factory=GroundEffectParams)
    wall: WallParams = field(default_factory=WallParams)
    turbulence: TurbulenceParams = field(default_factory=TurbulenceParams)
    gusts: GustParams = field(default_factory=GustParams)
    ground_contact: GroundContactParams = field(default_factory=GroundContactParams)
    drag_nspm: tuple[float, float, float] = (0.1, 0.1, 0.05)
    physics_rate_hz: float = 500.0
    sensor: SensorParams = field(default_factory=SensorParams)
    initial_position_m: tuple[float, float, float] = (0.0, 0.0, 1.0)
    initial_yaw_rad: float = 0.0
    constant_force_world_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    constant_torque_body_nm: tuple[float, float, float] = (0.0, 0.0, 0.0)


# Columns of the environment table: the per-flight constants of the environment.
E_GROUND_HEIGHT, E_GROUND_BODY, E_GROUND_MAX_GAIN, E_GROUND_MIN_HEIGHT = 0, 1, 2, 3
E_WALL_ON, E_WALL_POINT, E_WALL_NORMAL = 4, 5, 7   # point (x, y), unit normal n̂ (x, y)
E_WALL_SUCTION, E_WALL_INFLOW, E_WALL_MIN_DISTANCE = 9, 10, 11
E_TURBULENCE_ON, E_TURBULENCE_A, E_TURBULENCE_B = 12, 13, 14      # OU coefficients a, b
E_TURBULENCE_BASE, E_TURBULENCE_WALL, E_TURBULENCE_GROUND = 15, 21, 27   # σ_0, σ_wall, σ_ground
E_GUST_ON, E_GUST_A, E_GUST_B, E_WIND_MEAN, E_GUST_SIGMA = 33, 34, 35, 36, 39   # (3 each)
E_DRAG = 42                                                          # d_x, d_y, d_z
E_GEAR_ON, E_GEAR_HEIGHT, E_TOUCHDOWN_SPEED, E_TOUCHDOWN_TILT = 45, 46, 47, 48
E_FORCE, E_TORQUE = 49, 52               # constant force (world) and moment (body), 3 each
ENVIRONMENT_COLUMNS = 55

# Columns of the held environment: evaluated after a step, held over the next (rigid_body).
H_GAIN, H_EXTERNAL, H_TRUTH = 0, 4, 10   # g_i (4); F_ext/m, J⁻¹τ_ext (6); true disturbance (6)
HELD_COLUMNS = 16

# Columns of the random processes' values: turbulence (6), then gusts (3).
OU_TURBULENCE, OU_GUSTS, OU_COLUMNS = 0, 6, 9

GROUND, WALL, NON_FINITE = range(len(CRASH_CAUSES))
"""Indices of :data:`CRASH_CAUSES` (the kernel's crash codes; −1: not crashed)."""


def environment_table(params: list[PlantParams], dt_s: float) -> np.ndarray:
    """``(B, ENVIRONMENT_COLUMNS)`` per-flight environment constants (columns ``E_*``)."""
    t = np.zeros((len(params), ENVIRONMENT_COLUMNS))

    def put(column: int, values: list | np.ndarray) -> None:
        block = np.asarray(values, dtype=float).reshape(len(params), -1)
        t[:, column:column + block.shape[1]] = block

    ge, wall = [p.ground_effect for p in params], [p.wall for p in params]
    turb, gusts = [p.turbulence for p in params], [p.gusts for p in params]
    contact = [p.ground_contact for p in params]
    put(E_GROUND_HEIGHT, [g.ground_height_m for g in ge])
    put(E_GROUND_BODY, [g.body_coefficient for g in ge])
    put(E_GROUND_MAX_GAIN, [g.max_gain for g in ge])
    put(E_GROUND_MIN_HEIGHT, [g.min_height_m for g in ge])
    put(E_WALL_ON, [w.enabled for w in wall])
    put(E_WALL_POINT, [w.point_m for w in wall])
    normal = np.array([w.normal for w in wall], dtype=float)
    put(E_WALL_NORMAL, normal / np.linalg.norm(normal, axis=1, keepdims=True))
    put(E_WALL_SUCTION, [w.suction_coefficient for w in wall])
    put(E_WALL_INFLOW, [w.inflow_coefficient for w in wall])
    put(E_WALL_MIN_DISTANCE, [w.min_distance_m for w in wall])
    for on, a, b, processes in ((E_TURBULENCE_ON, E_TURBULENCE_A, E_TURBULENCE_B, turb),
                                (E_GUST_ON, E_GUST_A, E_GUST_B, gusts)):
        put(on, [process.enabled for process in processes])
        coefficients = ornstein_uhlenbeck_coefficients(
            np.array([process.correlation_time_s for process in processes]), dt_s)
        put(a, coefficients[0])
        put(b, coefficients[1])
    put(E_TURBULENCE_BASE, [x.base_intensity for x in turb])
    put(E_TURBULENCE_WALL, [x.wall_intensity for x in turb])
    put(E_TURBULENCE_GROUND, [x.ground_intensity for x in turb])
    put(E_WIND_MEAN, [g.mean_wind_mps for g in gusts])
    put(E_GUST_SIGMA, [g.intensity_mps for g in gusts])
    put(E_DRAG, [p.drag_nspm for p in params])
    put(E_GEAR_ON, [c.enabled for c in contact])
    put(E_GEAR_HEIGHT, [c.gear_height_m for c in contact])
    put(E_TOUCHDOWN_SPEED, [c.max_touchdown_speed_mps for c in contact])
    put(E_TOUCHDOWN_TILT, [c.max_touchdown_tilt_rad for c in contact])
    put(E_FORCE, [p.constant_force_world_n for p in params])
    put(E_TORQUE, [p.constant_torque_body_nm for p in params])
    return t


@kernel
def evaluate_environment(ground_model: int, y: np.ndarray, vehicle: np.ndarray,
                         environment: np.ndarray, random: np.ndarray,
                         held: np.ndarray) -> tuple[bool, bool]:
    """The environment of one flight at its state ``y`` (17,), into ``held`` (columns ``H_*``).

    Per-rotor thrust gains (ground effect at each hub's height, times the wall's inflow gain),
    the external acceleration ``F_ext/m`` (world) — wall suction, linear drag against the
    (gusty) wind, turbulence force, constant force — and angular acceleration ``J⁻¹τ_ext``
    (body) — turbulence moment, constant moment — and the true disturbance (module
    docstring). ``vehicle`` and ``environment`` are the flight's rows of
    :func:`~.rigid_body.vehicle_table` and :func:`environment_table`; ``random`` its
    current turbulence and gust values (columns ``OU_*``).

    Returns:
        (a rotor hub is below the ground plane, a rotor disc touches the wall).
    """
    v, e = vehicle, environment
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_matrix(y[6], y[7], y[8], y[9])
    radius = v[V_ROTOR_RADIUS]
    wall_on = e[E_WALL_ON] != 0.0
    normal_x, normal_y = e[E_WALL_NORMAL], e[E_WALL_NORMAL + 1]
    below_ground, at_wall = False, False
    ground_gain_sum, proximity_sum, weighted_thrust = 0.0, 0.0, 0.0
    for i in range(4):
        hub = V_ROTOR_BODY + 3 * i
        bx, by, bz = v[hub], v[hub + 1], v[hub + 2]
        hub_x = y[0] + (bx * r00 + by * r01 + bz * r02)  # hub in the world: p + R b_i
        hub_y = y[1] + (bx * r10 + by * r11 + bz * r12)
        height = y[2] + (bx * r20 + by * r21 + bz * r22) - e[E_GROUND_HEIGHT]
        below_ground = below_ground or height < 0.0
        gain = ground_effect_gain(ground_model, height, radius, v[V_ARM_LENGTH], e[E_GROUND_BODY],
                                  e[E_GROUND_MAX_GAIN], e[E_GROUND_MIN_HEIGHT])
        ground_gain_sum += gain
        proximity = 0.0
        if wall_on:
            distance = rotor_wall_distance_m(hub_x, hub_y, e[E_WALL_POINT], e[E_WALL_POINT + 1],
                                             normal_x, normal_y)
            at_wall = at_wall or distance < radius
            proximity = wall_proximity(distance, radius, e[E_WALL_MIN_DISTANCE])
        held[H_GAIN + i] = gain * wall_thrust_gain(proximity, e[E_WALL_INFLOW])
        proximity_sum += proximity
        weighted_thrust += y[13 + i] * proximity
    suction_x, suction_y = wall_suction_force_n(weighted_thrust, e[E_WALL_SUCTION], normal_x,
                                                normal_y)
    # Linear drag F_d = −R D Rᵀ (v − v_wind), the wind a mean plus the gusts.
    gust_on = e[E_GUST_ON]
    air_x = y[3] - (e[E_WIND_MEAN] + gust_on * e[E_GUST_SIGMA] * random[OU_GUSTS])
    air_y = y[4] - (e[E_WIND_MEAN + 1] + gust_on * e[E_GUST_SIGMA + 1] * random[OU_GUSTS + 1])
    air_z = y[5] - (e[E_WIND_MEAN + 2] + gust_on * e[E_GUST_SIGMA + 2] * random[OU_GUSTS + 2])
    drag_x = e[E_DRAG] * (r00 * air_x + r10 * air_y + r20 * air_z)
    drag_y = e[E_DRAG + 1] * (r01 * air_x + r11 * air_y + r21 * air_z)
    drag_z = e[E_DRAG + 2] * (r02 * air_x + r12 * air_y + r22 * air_z)
    force = (suction_x - (r00 * drag_x + r01 * drag_y + r02 * drag_z),
             suction_y - (r10 * drag_x + r11 * drag_y + r12 * drag_z),
             0.0 - (r20 * drag_x + r21 * drag_y + r22 * drag_z))
    mean_ground_gain = ground_gain_sum / 4.0
    # [T, τx, τy, τz] of the gains' extra thrust, A ((g − 1) ∘ F).
    extra_t, extra_x, extra_y, extra_z = 0.0, 0.0, 0.0, 0.0
    for i in range(4):
        extra_f = (held[H_GAIN + i] - 1.0) * y[13 + i]
        extra_t += v[V_ALLOCATION + i] * extra_f
        extra_x += v[V_ALLOCATION + 4 + i] * extra_f
        extra_y += v[V_ALLOCATION + 8 + i] * extra_f
        extra_z += v[V_ALLOCATION + 12 + i] * extra_f
    extra_moment = (extra_x, extra_y, extra_z)
    for j in range(3):
        turbulence, turbulence_moment = 0.0, 0.0
        if e[E_TURBULENCE_ON] != 0.0:
            turbulence = random[OU_TURBULENCE + j] * turbulence_intensity(
                e[E_TURBULENCE_BASE + j], e[E_TURBULENCE_WALL + j], e[E_TURBULENCE_GROUND + j],
                proximity_sum, mean_ground_gain)
            turbulence_moment = random[OU_TURBULENCE + 3 + j] * turbulence_intensity(
                e[E_TURBULENCE_BASE + 3 + j], e[E_TURBULENCE_WALL + 3 + j],
                e[E_TURBULENCE_GROUND + 3 + j], proximity_sum, mean_ground_gain)
        f = force[j] + e[E_FORCE + j] + v[V_MASS] * turbulence
        torque = v[V_INERTIA + j] * turbulence_moment + e[E_TORQUE + j]
        thrust_axis = (r02, r12, r22)[j]
        held[H_TRUTH + j] = (thrust_axis * extra_t + f) / v[V_MASS]
        held[H_TRUTH + 3 + j] = (extra_moment[j] + torque) / v[V_INERTIA + j]
        held[H_EXTERNAL + j] = f / v[V_MASS]
        held[H_EXTERNAL + 3 + j] = torque / v[V_INERTIA + j]
    return below_ground, at_wall


@kernel
def evaluate_environments(ground_model: int, state: np.ndarray, vehicle: np.ndarray,
                          environment: np.ndarray, random: np.ndarray,
                          held: np.ndarray) -> None:
    """:func:`evaluate_environment` of every flight (arrays with the flight index first)."""
    for i in range(state.shape[0]):
        evaluate_environment(ground_model, state[i], vehicle[i], environment[i], random[i],
                             held[i])


@kernel
def hold_command(rotor_thrust_n: np.ndarray, command_n: np.ndarray) -> None:
    """``command_n`` (B, 4) = ``rotor_thrust_n`` (B, 4) [N] where finite, else 0."""
    for i in range(command_n.shape[0]):
        for k in range(4):
            value = rotor_thrust_n[i, k]
            command_n[i, k] = value if math.isfinite(value) else 0.0


@kernel
def step_flights(n_steps: int, dt_s: float, ground_model: int, state: np.ndarray,
                 rotor_cmd_n: np.ndarray, vehicle: np.ndarray, environment: np.ndarray,
                 random: np.ndarray, noise: np.ndarray, noise_k: int, held: np.ndarray,
                 status: np.ndarray, crash_code: np.ndarray) -> None:
    """``n_steps`` physics steps of every flight under the same rotor commands, in place
    (module docstring, steps 1–4 each step).

    Args:
        n_steps: steps to take; step ``s`` reads noise sample ``noise_k + s`` (the caller
            keeps it inside the chunk).
        dt_s: physics step [s].
        ground_model: :attr:`~..aerodynamics.ground_effect.GroundEffectParams.model_index`.
        state: (B, 17) states; rotor_cmd_n: (B, 4) rotor commands [N].
        vehicle, environment: (B, ·) per-flight constants (:func:`~.rigid_body.vehicle_table`,
            :func:`environment_table`).
        random: (B, 9) turbulence and gust values (columns ``OU_*``), advanced here.
        noise: (B, chunk, 9) standard-normal chunk of both processes (columns ``OU_*``);
            noise_k: the first step's sample.
        held: (B, 16) environment held over the step (``H_*``), re-evaluated at the new state.
        status: (B, 2) bool: crashed, standing; crash_code: (B,) index of
            :data:`CRASH_CAUSES` of a crashed flight (a crash freezes the flight).
    """
    work = np.empty((6, STATE_SIZE))
    for i in range(state.shape[0]):
        y, e, h = state[i], environment[i], held[i]
        for s in range(n_steps):
            crashed = status[i, 0]
            contact = AIRBORNE
            if not crashed:
                stood, x0, y0 = status[i, 1], y[0], y[1]
                rk4_step(y, dt_s, rotor_cmd_n[i], h[H_GAIN:H_GAIN + 4],
                         h[H_EXTERNAL:H_EXTERNAL + 6], vehicle[i], work)
                if e[E_GEAR_ON] != 0.0:
                    contact = resolve_ground_contact(y, e[E_GROUND_HEIGHT], e[E_GEAR_HEIGHT],
                                                     e[E_TOUCHDOWN_SPEED], e[E_TOUCHDOWN_TILT])
                    if stood and contact == STANDING:  # sticking friction: it does not slide
                        y[0], y[1] = x0, y0
            status[i, 1] = contact == STANDING
            for j in range(OU_GUSTS - OU_TURBULENCE):
                random[i, OU_TURBULENCE + j] = ornstein_uhlenbeck_step(
                    random[i, OU_TURBULENCE + j], e[E_TURBULENCE_A], e[E_TURBULENCE_B],
                    noise[i, noise_k + s, OU_TURBULENCE + j])
            for j in range(OU_COLUMNS - OU_GUSTS):
                random[i, OU_GUSTS + j] = ornstein_uhlenbeck_step(
                    random[i, OU_GUSTS + j], e[E_GUST_A], e[E_GUST_B],
                    noise[i, noise_k + s, OU_GUSTS + j])
            below_ground, at_wall = evaluate_environment(ground_model, y, vehicle[i], e,
                                                         random[i], h)
            if crashed:
                continue
            code = -1  # the last listed cause wins
            if below_ground or contact == HARD_LANDING:
                code = GROUND
            if at_wall:
                code = WALL
            for j in range(STATE_SIZE):
                if not math.isfinite(y[j]):
                    code = NON_FINITE
            if code >= 0:
                status[i, 0] = True
                crash_code[i] = code
                y[3:6] = 0.0    # v
                y[10:13] = 0.0  # ω


class BatchPlant:
    """B flights of the truth plant.

    Args:
        params: one :class:`PlantParams` per flight; ``physics_rate_hz``, ``sensor.rate_hz`` and
            ``ground_effect.model`` must agree across the batch.
        seeds: one seed per flight (turbulence, gusts and sensor noise streams).

    Attributes:
        state: (B, 17) states (:mod:`.rigid_body`), advanced in place by :meth:`step`.
        rotor_command_n: (B, 4) rotor commands [N] (:meth:`set_rotor_command`).
        crashed: (B,) bool, the flight crashed (its state is frozen).
        standing: (B,) bool, the vehicle stands on its landing gear (after the last step).
        true_disturbance: (B, 6) the true disturbance at the current state (module docstring).
    """

    def __init__(self, params: list[PlantParams], seeds: list[int]) -> None:
        if len(params) != len(seeds) or not params:
            raise ValueError("BatchPlant: need one seed per flight and at least one flight")
        first = params[0]
        for p in params[1:]:
            for name, a, b in (("physics_rate_hz", p.physics_rate_hz, first.physics_rate_hz),
                               ("sensor.rate_hz", p.sensor.rate_hz, first.sensor.rate_hz),
                               ("ground_effect.model", p.ground_effect.model,
                                first.ground_effect.model)):
                if a != b:
                    raise ValueError(f"BatchPlant: {name} differs across the batch ({a} vs {b})")
        self.params = params
        self.dt_s = 1.0 / first.physics_rate_hz
        self.vehicle = vehicle_table([p.vehicle for p in params])
        self._ground_model = first.ground_effect.model_index
        self._environment = environment_table(params, self.dt_s)
        # One draw holds both processes' noise, in the columns of ``_random`` (``OU_*``); a
        # process switched off draws none (its values stay zero, and nothing reads them).
        self._noise = NormalStream(
            seeds, {"turbulence": OU_GUSTS - OU_TURBULENCE, "gusts": OU_COLUMNS - OU_GUSTS},
            active=np.array([(p.turbulence.enabled, p.gusts.enabled) for p in params]))
        self._random = self._noise.draw().copy()  # both start in their stationary distribution
        self._sensor = ViconOdometry([p.sensor for p in params], seeds)
        self.state = hover_state(self.vehicle,
                                 np.array([p.initial_position_m for p in params], dtype=float),
                                 np.array([p.initial_yaw_rad for p in params], dtype=float))
        self.rotor_command_n = self.state[:, ROTOR].copy()
        self._status = np.zeros((len(params), 2), dtype=bool)
        self.crashed, self.standing = self._status[:, 0], self._status[:, 1]
        self._crash_code = np.full(len(params), -1, dtype=np.int64)
        self.steps = 0
        self._held = np.zeros((len(params), HELD_COLUMNS))
        self.true_disturbance = self._held[:, H_TRUTH:H_TRUTH + 6]
        self.refresh_environment()
        self._load_kernels()

    def _load_kernels(self) -> None:
        """Compile (or load from the cache) the step and sensor kernels now, on scratch copies,
        rather than in the first physics tick, which a real-time loop must not wait for."""
        b = self.size
        step_flights(1, self.dt_s, self._ground_model, self.state.copy(),
                     self.rotor_command_n.copy(), self.vehicle, self._environment,
                     self._random.copy(), np.zeros((b, 1, OU_COLUMNS)), 0, self._held.copy(),
                     self._status.copy(), self._crash_code.copy())
        hold_command(self.rotor_command_n, self.rotor_command_n.copy())
        self._sensor.load_kernels(self.state)

    @property
    def time_s(self) -> float:
        """Simulated time since the start [s]."""
        return self.steps * self.dt_s

    @property
    def size(self) -> int:
        """Number of flights B."""
        return self.state.shape[0]

    @property
    def crash_cause(self) -> np.ndarray:
        """(B,) one of :data:`CRASH_CAUSES` for a crashed flight, "" otherwise."""
        return np.array([CRASH_CAUSES[code] if code >= 0 else "" for code in self._crash_code],
                        dtype=object)

    def set_rotor_command(self, rotor_thrust_n: np.ndarray) -> None:
        """Rotor thrust commands (B, 4) [N], held until the next call (clamped by the motors;
        a non-finite command is no thrust)."""
        rotor_thrust_n = np.asarray(rotor_thrust_n, dtype=float)
        if rotor_thrust_n.shape != (self.size, 4):
            rotor_thrust_n = np.broadcast_to(rotor_thrust_n, (self.size, 4))
        hold_command(rotor_thrust_n, self.rotor_command_n)

    def refresh_environment(self) -> None:
        """Re-evaluate the environment held over the next step (and :attr:`true_disturbance`)
        at the current state — after changing :attr:`state` from outside."""
        evaluate_environments(self._ground_model, self.state, self.vehicle, self._environment,
                              self._random, self._held)

    def step(self, n_steps: int = 1) -> None:
        """Advance every flight by ``n_steps`` physics steps under the rotor commands held now:
        one :func:`step_flights` call for as many steps as the noise chunk holds (bit-identical
        to ``n_steps`` single steps)."""
        noise = self._noise
        while n_steps > 0:
            run = min(n_steps, noise.available())
            step_flights(run, self.dt_s, self._ground_model, self.state, self.rotor_command_n,
                         self.vehicle, self._environment, self._random, noise.buffer,
                         noise.consume(run), self._held, self._status, self._crash_code)
            self.steps += run
            n_steps -= run

    def measure(self, into: Odometry | None = None) -> Odometry:
        """An odometry sample of the current state (call once per odometry period), written
        into ``into``'s arrays when given (:meth:`.sensors.ViconOdometry.sample`)."""
        return self._sensor.sample(self.state, into)

    def odometry_velocity_rms_error_mps(self) -> np.ndarray:
        """Per flight, the odometry velocity's RMS error against the truth so far [m/s]."""
        return self._sensor.velocity_rms_error_mps()
