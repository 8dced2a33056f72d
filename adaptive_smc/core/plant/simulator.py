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

from dataclasses import dataclass, field

import numpy as np

from ..aerodynamics.ground_effect import GroundEffectParams, ground_effect_gain
from ..aerodynamics.turbulence import GustParams, OrnsteinUhlenbeck, TurbulenceParams
from ..aerodynamics.wall_effect import (
    WallParams,
    rotor_wall_distance_m,
    wall_proximity,
    wall_suction_force_n,
    wall_thrust_gain,
)
from ..rotations import quat_to_matrix
from ..vehicle import VehicleParams
from .ground_contact import GroundContactParams, resolve_ground_contact
from .rigid_body import (
    OMEGA,
    POS,
    QUAT,
    ROTOR,
    VEL,
    BatchVehicle,
    hover_state,
    rk4_step,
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


def _column(values: list, dtype: type = float) -> np.ndarray:
    return np.asarray(values, dtype=dtype)


class BatchPlant:
    """B flights of the truth plant.

    Args:
        params: one :class:`PlantParams` per flight; ``physics_rate_hz``, ``sensor.rate_hz`` and
            ``ground_effect.model`` must agree across the batch.
        seeds: one seed per flight (turbulence, gusts and sensor noise streams).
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
        self.vehicle = BatchVehicle.stack([p.vehicle for p in params])
        self._ground = first.ground_effect
        self._ground_height = _column([p.ground_effect.ground_height_m for p in params])
        wall = [p.wall for p in params]
        self._wall_on = _column([w.enabled for w in wall], bool)
        self._wall_point = _column([w.point_m for w in wall])
        normal = _column([w.normal for w in wall])
        self._wall_normal = normal / np.linalg.norm(normal, axis=1, keepdims=True)
        self._wall_suction = _column([w.suction_coefficient for w in wall])
        self._wall_inflow = _column([w.inflow_coefficient for w in wall])
        self._wall_min_d = _column([w.min_distance_m for w in wall])
        turb = [p.turbulence for p in params]
        self._turb_on = _column([t.enabled for t in turb])[:, None]
        self._turb_base = _column([t.base_intensity for t in turb])
        self._turb_wall = _column([t.wall_intensity for t in turb])
        self._turb_ground = _column([t.ground_intensity for t in turb])
        self._turbulence = OrnsteinUhlenbeck(seeds, "turbulence", 6,
                                             _column([t.correlation_time_s for t in turb]),
                                             self.dt_s)
        gusts = [p.gusts for p in params]
        self._gust_on = _column([g.enabled for g in gusts])[:, None]
        self._wind_mean = _column([g.mean_wind_mps for g in gusts])
        self._gust_sigma = _column([g.intensity_mps for g in gusts])
        self._gusts = OrnsteinUhlenbeck(seeds, "gusts", 3,
                                        _column([g.correlation_time_s for g in gusts]), self.dt_s)
        self._drag = _column([p.drag_nspm for p in params])
        contact = [p.ground_contact for p in params]
        self._gear_on = _column([c.enabled for c in contact], bool)
        self._gear_height = _column([c.gear_height_m for c in contact])
        self._touchdown_speed = _column([c.max_touchdown_speed_mps for c in contact])
        self._touchdown_tilt = _column([c.max_touchdown_tilt_rad for c in contact])
        self._const_force = _column([p.constant_force_world_n for p in params])
        self._const_torque = _column([p.constant_torque_body_nm for p in params])
        self._sensor = ViconOdometry([p.sensor for p in params], seeds)
        self.state = hover_state(self.vehicle, _column([p.initial_position_m for p in params]),
                                 _column([p.initial_yaw_rad for p in params]))
        self.rotor_command_n = self.state[:, ROTOR].copy()
        self.crashed = np.zeros(len(params), dtype=bool)
        self.crash_cause = np.full(len(params), "", dtype=object)
        """(B,) one of :data:`CRASH_CAUSES` for a crashed flight, "" otherwise."""
        self.standing = np.zeros(len(params), dtype=bool)
        """(B,) the vehicle stands on its landing gear (after the last step)."""
        self.steps = 0
        self.true_disturbance = np.zeros((len(params), 6))
        self._environment = self._evaluate_environment()

    @property
    def time_s(self) -> float:
        """Simulated time since the start [s]."""
        return self.steps * self.dt_s

    @property
    def size(self) -> int:
        """Number of flights B."""
        return self.state.shape[0]

    def set_rotor_command(self, rotor_thrust_n: np.ndarray) -> None:
        """Rotor thrust commands (B, 4) [N], held until the next call (clamped by the motors)."""
        self.rotor_command_n = np.where(np.isfinite(rotor_thrust_n), rotor_thrust_n, 0.0)

    def _evaluate_environment(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-rotor thrust gains (B, 4), external acceleration (B, 3, world, m/s²) and angular
        acceleration (B, 3, body, rad/s²).

        Also updates :attr:`true_disturbance` for the current state.
        """
        v = self.vehicle
        y = self.state
        r = quat_to_matrix(y[:, QUAT])
        rotor_offset = np.matmul(v.rotor_body_m, np.transpose(r, (0, 2, 1)))  # (B, 4, 3) world
        rotor_pos = y[:, None, POS] + rotor_offset
        height = rotor_pos[:, :, 2] - self._ground_height[:, None]
        gain = ground_effect_gain(self._ground, height, v.rotor_radius_m, v.arm_length_m)
        mean_ground_gain = gain.mean(axis=1, keepdims=True)
        distance = rotor_wall_distance_m(rotor_pos[:, :, :2], self._wall_point, self._wall_normal)
        proximity = wall_proximity(distance, v.rotor_radius_m, self._wall_min_d, self._wall_on)
        gain = gain * wall_thrust_gain(proximity, self._wall_inflow)
        rotor = y[:, ROTOR]
        force = wall_suction_force_n(proximity, rotor, self._wall_suction, self._wall_normal)
        wind = self._wind_mean + self._gust_on * self._gust_sigma * self._gusts.value
        air_body = np.einsum("bji,bj->bi", r, y[:, VEL] - wind)
        force -= np.einsum("bij,bj->bi", r, self._drag * air_body)
        force += self._const_force
        sigma = self._turb_on * (self._turb_base
                                 + self._turb_wall * proximity.sum(axis=1, keepdims=True)
                                 + self._turb_ground * (mean_ground_gain - 1.0))
        turbulence = sigma * self._turbulence.value
        force += v.mass_kg * turbulence[:, :3]
        torque = v.inertia_kgm2 * turbulence[:, 3:] + self._const_torque
        extra = np.einsum("bij,bj->bi", v.allocation, (gain - 1.0) * rotor)
        self.true_disturbance[:, :3] = (r[:, :, 2] * extra[:, :1] + force) / v.mass_kg
        self.true_disturbance[:, 3:] = (extra[:, 1:] + torque) / v.inertia_kgm2
        self._rotor_distance = distance
        self._rotor_height = height
        return gain, force / v.mass_kg, torque / v.inertia_kgm2

    def step(self) -> None:
        """Advance every flight by one physics step."""
        gain, accel, angular_accel = self._environment
        y_next = rk4_step(self.vehicle, self.state, self.dt_s, self.rotor_command_n,
                          gain, accel, angular_accel)
        self.state = np.where(self.crashed[:, None], self.state, y_next)
        contact = resolve_ground_contact(self.state, self._ground_height,
                                         self._gear_on & ~self.crashed, self._gear_height,
                                         self._touchdown_speed, self._touchdown_tilt)
        self.state, self.standing = contact.state, contact.standing
        self.steps += 1
        self._turbulence.step()
        self._gusts.step()
        self._environment = self._evaluate_environment()
        causes = (np.any(self._rotor_height < 0.0, axis=1) | contact.hard_landing,
                  self._wall_on & np.any(self._rotor_distance < self.vehicle.rotor_radius_m,
                                         axis=1),
                  ~np.all(np.isfinite(self.state), axis=1))
        hit = causes[0] | causes[1] | causes[2]
        newly = hit & ~self.crashed
        if np.any(newly):
            for name, flagged in zip(CRASH_CAUSES, causes):
                self.crash_cause[newly & flagged] = name  # the last listed cause wins
            self.crashed |= newly
            self.state[newly, VEL] = 0.0
            self.state[newly, OMEGA] = 0.0

    def measure(self) -> Odometry:
        """An odometry sample of the current state (call once per odometry period)."""
        return self._sensor.sample(self.state, self.state[:, VEL])

    def odometry_velocity_rms_error_mps(self) -> np.ndarray:
        """Per flight, the odometry velocity's RMS error against the truth so far [m/s]."""
        return self._sensor.velocity_rms_error_mps()
