"""Reference trajectories, vectorised over time. World ENU, metres, radians.

* :class:`PeriodicDip` — the paper's experiment (§IV.B): x_r = y_r = 0 and a periodic
  up-and-down z that dips into ground effect every ``period_s`` (paper: around 15, 30, 45, 60,
  75 s of an ~80 s flight): ``z_r = z_mid − A cos(2π t/T)``, lowest at t = 0, T, 2T, ….
* :class:`Hover` — constant position and yaw.
* :class:`Step` — hover, then a step to a second point (a smoothed step: quintic over ``rise_s``).
* :class:`Lissajous` — a smooth 3-D trajectory ``p_0 + A ∘ sin(ω t + φ)``.
* :class:`TakeoffLanding` — stand on the ground, climb into a hover in ground effect, descend
  and touch down (quintic segments).
* :class:`HoldThenDip` — a real-vehicle session: hold a height, move (quintic) down to the
  dip's lowest point, then the paper's periodic dip (issue: SITL experiment).
* :class:`AlongWall` — a 3-D path along a vertical wall: a figure-eight in the wall's plane
  while the distance to the wall varies (a Lissajous in wall coordinates).

Every trajectory returns a :class:`ReferenceTrack` with position, velocity and acceleration
(analytic derivatives: the feed-forward ẍ_r of Eq. (23)) plus yaw and yaw rate.

The paper's :class:`PeriodicDip` (every shipped case file's reference, and the dip of
:class:`HoldThenDip`) is a compiled kernel (:mod:`.jit`): a node samples its reference at every
odometry sample, one instant at a time, where NumPy's per-call overhead made it 15 µs of the
controller's 115-µs callback (3.6 µs compiled, the same numbers bit for bit). The others stay
NumPy: they are sampled once per flight headless, and at one instant only on request.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .jit import kernel


@dataclass
class ReferenceTrack:
    """Reference samples at n instants: positions (n, 3) [m], velocities (n, 3) [m/s],
    accelerations (n, 3) [m/s²], yaw (n,) [rad], yaw rate (n,) [rad/s]."""

    position_m: np.ndarray
    velocity_mps: np.ndarray
    acceleration_mps2: np.ndarray
    yaw_rad: np.ndarray
    yaw_rate_radps: np.ndarray


def _constant(t: np.ndarray, position: tuple[float, float, float], yaw: float) -> ReferenceTrack:
    n = t.shape[0]
    positions = np.empty((n, 3))
    positions[:] = position  # (np.tile: 4× the time for the one sample a node asks for)
    return ReferenceTrack(positions, np.zeros((n, 3)), np.zeros((n, 3)), np.full(n, float(yaw)),
                          np.zeros(n))


def quintic(t: np.ndarray, start_s: float, duration_s: float,
             delta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity and acceleration increments (n, k) of a move by ``delta`` (k,) that
    starts at ``start_s`` and lasts ``duration_s`` along ``10τ³ − 15τ⁴ + 6τ⁵`` (zero velocity
    and acceleration at both ends)."""
    tau = np.clip((t - start_s) / duration_s, 0.0, 1.0)[:, None]
    inside = ((t > start_s) & (t < start_s + duration_s))[:, None]
    position = delta * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)
    velocity = inside * delta * (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / duration_s
    acceleration = inside * delta * (60 * tau - 180 * tau**2 + 120 * tau**3) / duration_s**2
    return position, velocity, acceleration


def _add(track: ReferenceTrack, move: tuple[np.ndarray, np.ndarray, np.ndarray],
         axes: slice = slice(0, 3)) -> None:
    """Add a (position, velocity, acceleration) increment to ``track``'s ``axes`` in place."""
    track.position_m[:, axes] += move[0]
    track.velocity_mps[:, axes] += move[1]
    track.acceleration_mps2[:, axes] += move[2]


@dataclass(frozen=True)
class PeriodicDip:
    """The paper's periodic up-and-down z reference.

    Attributes:
        x_m, y_m: horizontal reference [m] (paper: 0, 0).
        z_low_m, z_high_m: lowest (in ground effect) and highest height [m].
        period_s: dip period T [s] (paper: ≈ 15).
        yaw_rad: heading [rad].
    """

    x_m: float = 0.0
    y_m: float = 0.0
    z_low_m: float = 0.25
    z_high_m: float = 1.25
    period_s: float = 15.0
    yaw_rad: float = 0.0

    def sample(self, t_s: np.ndarray) -> ReferenceTrack:
        """Reference at times ``t_s`` (n,) [s]."""
        t = np.asarray(t_s, dtype=float)
        n = t.shape[0]
        track = ReferenceTrack(np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)),
                               np.empty(n), np.empty(n))
        periodic_dip(t, self.x_m, self.y_m, self.z_low_m, self.z_high_m, self.period_s,
                     self.yaw_rad, track.position_m, track.velocity_mps,
                     track.acceleration_mps2, track.yaw_rad, track.yaw_rate_radps)
        return track


@kernel
def periodic_dip(t: np.ndarray, x: float, y: float, z_low: float, z_high: float, period: float,
                 yaw: float, position: np.ndarray, velocity: np.ndarray,
                 acceleration: np.ndarray, yaw_out: np.ndarray, yaw_rate_out: np.ndarray
                 ) -> None:
    """:class:`PeriodicDip` at times ``t`` (n,) into the (n, 3) / (n,) outputs:
    ``z = z_low + A − A cos ωt``, ż = A ω sin ωt, z̈ = A ω² cos ωt with A = (z_high − z_low)/2,
    ω = 2π/period; x, y, yaw constant."""
    amp = 0.5 * (z_high - z_low)
    omega = 2.0 * np.pi / period
    for i in range(t.shape[0]):
        cos, sin = math.cos(omega * t[i]), math.sin(omega * t[i])
        position[i, 0], position[i, 1], position[i, 2] = x, y, z_low + amp - amp * cos
        velocity[i, 0], velocity[i, 1], velocity[i, 2] = 0.0, 0.0, amp * omega * sin
        acceleration[i, 0], acceleration[i, 1] = 0.0, 0.0
        acceleration[i, 2] = amp * omega * omega * cos
        yaw_out[i], yaw_rate_out[i] = yaw, 0.0


@dataclass(frozen=True)
class Hover:
    """Constant position ``position_m`` [m] and ``yaw_rad``."""

    position_m: tuple[float, float, float] = (0.0, 0.0, 1.0)
    yaw_rad: float = 0.0

    def sample(self, t_s: np.ndarray) -> ReferenceTrack:
        """Reference at times ``t_s`` (n,) [s]."""
        return _constant(np.asarray(t_s, dtype=float), self.position_m, self.yaw_rad)


@dataclass(frozen=True)
class Step:
    """Hover at ``start_m``, then move to ``end_m`` at ``time_s`` along a quintic of ``rise_s``."""

    start_m: tuple[float, float, float] = (0.0, 0.0, 1.0)
    end_m: tuple[float, float, float] = (0.5, 0.0, 1.0)
    time_s: float = 2.0
    rise_s: float = 1.0
    yaw_rad: float = 0.0

    def sample(self, t_s: np.ndarray) -> ReferenceTrack:
        """Reference at times ``t_s`` (n,) [s]."""
        t = np.asarray(t_s, dtype=float)
        track = _constant(t, self.start_m, self.yaw_rad)
        delta = np.asarray(self.end_m) - np.asarray(self.start_m)
        _add(track, quintic(t, self.time_s, self.rise_s, delta))
        return track


@dataclass(frozen=True)
class Lissajous:
    """``p(t) = centre + amplitude ∘ sin(2π frequency t + phase)``, per axis."""

    centre_m: tuple[float, float, float] = (0.0, 0.0, 1.0)
    amplitude_m: tuple[float, float, float] = (0.5, 0.5, 0.2)
    frequency_hz: tuple[float, float, float] = (0.1, 0.2, 0.1)
    phase_rad: tuple[float, float, float] = (0.0, 0.0, 1.5707963267948966)
    yaw_rad: float = 0.0

    def sample(self, t_s: np.ndarray) -> ReferenceTrack:
        """Reference at times ``t_s`` (n,) [s]."""
        t = np.asarray(t_s, dtype=float)[:, None]
        amp = np.asarray(self.amplitude_m)
        omega = 2.0 * np.pi * np.asarray(self.frequency_hz)
        arg = omega * t + np.asarray(self.phase_rad)
        track = _constant(t[:, 0], self.centre_m, self.yaw_rad)
        track.position_m += amp * np.sin(arg)
        track.velocity_mps += amp * omega * np.cos(arg)
        track.acceleration_mps2 += -amp * omega**2 * np.sin(arg)
        return track


@dataclass(frozen=True)
class TakeoffLanding:
    """Take-off, hover in ground effect, landing with touchdown, at a fixed (x, y).

    ``z_r`` stays at ``ground_z_m`` (the height of the body standing on its gear) until
    ``start_s``, climbs to ``hover_z_m`` along a quintic of ``climb_s``, holds for ``hover_s``,
    descends back to ``ground_z_m`` along a quintic of ``descent_s`` and stays there: the
    reference arrives at the ground with zero velocity, so a vehicle that tracks it touches
    down gently, and one that lags falls onto its gear.

    Attributes:
        x_m, y_m: horizontal position [m].
        ground_z_m: standing height, i.e. the landing-gear height over the ground [m].
        hover_z_m: hover height [m] (rotor heights of a few radii are in ground effect).
        start_s, climb_s, hover_s, descent_s: phase durations [s].
        yaw_rad: heading [rad].
    """

    x_m: float = 0.0
    y_m: float = 0.0
    ground_z_m: float = 0.1
    hover_z_m: float = 0.3
    start_s: float = 1.0
    climb_s: float = 3.0
    hover_s: float = 6.0
    descent_s: float = 4.0
    yaw_rad: float = 0.0

    @property
    def touchdown_s(self) -> float:
        """Time the reference reaches the ground again [s]."""
        return self.start_s + self.climb_s + self.hover_s + self.descent_s

    def sample(self, t_s: np.ndarray) -> ReferenceTrack:
        """Reference at times ``t_s`` (n,) [s]."""
        t = np.asarray(t_s, dtype=float)
        track = _constant(t, (self.x_m, self.y_m, self.ground_z_m), self.yaw_rad)
        rise = np.array([self.hover_z_m - self.ground_z_m])
        z = slice(2, 3)
        _add(track, quintic(t, self.start_s, self.climb_s, rise), z)
        _add(track, quintic(t, self.touchdown_s - self.descent_s, self.descent_s, -rise), z)
        return track


@dataclass(frozen=True)
class HoldThenDip:
    """Hold ``hold_z_m`` for ``hold_s``, move to the dip's lowest point along a quintic of
    ``transition_s``, then fly :class:`PeriodicDip` (``z_low_m`` … ``z_high_m``, ``period_s``)
    from its t = 0 for ``dip_s``; after that hold the dip's last point.

    The defaults are the SITL experiment: 1 m for 60 s, then the paper's dip 0.25–1.25 m with a
    15 s period for 80 s (§IV.B). Phases for the metrics: :meth:`phases`.

    Attributes:
        x_m, y_m: horizontal reference [m].
        hold_z_m, hold_s: hold height [m] and time [s].
        transition_s: quintic from the hold to the dip's start [s].
        z_low_m, z_high_m, period_s, dip_s: the dip (as :class:`PeriodicDip`) and its duration.
        yaw_rad: heading [rad].
    """

    x_m: float = 0.0
    y_m: float = 0.0
    hold_z_m: float = 1.0
    hold_s: float = 60.0
    transition_s: float = 4.0
    z_low_m: float = 0.25
    z_high_m: float = 1.25
    period_s: float = 15.0
    dip_s: float = 80.0
    yaw_rad: float = 0.0

    @property
    def duration_s(self) -> float:
        """End of the dip [s]."""
        return self.hold_s + self.transition_s + self.dip_s

    def phases(self) -> dict[str, tuple[float, float]]:
        """``hold`` and ``dip`` as (start, end) times of this trajectory [s]."""
        dip_start = self.hold_s + self.transition_s
        return {"hold": (0.0, self.hold_s), "dip": (dip_start, dip_start + self.dip_s)}

    def sample(self, t_s: np.ndarray) -> ReferenceTrack:
        """Reference at times ``t_s`` (n,) [s]."""
        t = np.asarray(t_s, dtype=float)
        dip_start = self.hold_s + self.transition_s
        dip = PeriodicDip(self.x_m, self.y_m, self.z_low_m, self.z_high_m, self.period_s,
                          self.yaw_rad).sample(np.clip(t - dip_start, 0.0, self.dip_s))
        track = _constant(t, (self.x_m, self.y_m, self.hold_z_m), self.yaw_rad)
        _add(track, quintic(t, self.hold_s, self.transition_s,
                             np.array([self.z_low_m - self.hold_z_m])), slice(2, 3))
        in_dip = (t >= dip_start)[:, None]
        moving = ((t >= dip_start) & (t <= dip_start + self.dip_s))[:, None]
        track.position_m = np.where(in_dip, dip.position_m, track.position_m)
        track.velocity_mps = np.where(in_dip, dip.velocity_mps * moving, track.velocity_mps)
        track.acceleration_mps2 = np.where(in_dip, dip.acceleration_mps2 * moving,
                                           track.acceleration_mps2)
        return track


@dataclass(frozen=True)
class AlongWall:
    """A 3-D path along a vertical wall, given in the wall's coordinates.

    With the wall plane through ``wall_point_m`` and its horizontal unit normal ``wall_normal``
    (pointing into the free space, as :class:`~adaptive_smc.core.aerodynamics.wall_effect.
    WallParams`), the axes are n̂ (away from the wall), t̂ = e_z × n̂ (along it) and e_z, and
    the reference is the Lissajous :class:`Lissajous` with centre ``(distance_m, 0, height_m)``,
    amplitudes ``(distance_amplitude_m, along_amplitude_m, height_amplitude_m)`` and
    frequencies ``(distance_hz, along_hz, height_hz)`` (sine phases 0, 0, π/2) in those axes.
    With the defaults: a figure-eight in the wall plane, 1 m long, 0.3–0.9 m high (dipping into
    ground effect), while the distance of the vehicle centre from the wall swings 0.7–0.9 m.

    Attributes:
        wall_point_m, wall_normal: the wall plane (x, y), world ENU.
        distance_m, distance_amplitude_m, distance_hz: centre distance from the wall [m, m, Hz].
        along_amplitude_m, along_hz: excursion along the wall [m, Hz].
        height_m, height_amplitude_m, height_hz: height [m, m, Hz].
        yaw_rad: heading [rad].
    """

    wall_point_m: tuple[float, float] = (0.8, 0.0)
    wall_normal: tuple[float, float] = (-1.0, 0.0)
    distance_m: float = 0.8
    distance_amplitude_m: float = 0.1
    distance_hz: float = 0.025
    along_amplitude_m: float = 0.5
    along_hz: float = 0.05
    height_m: float = 0.6
    height_amplitude_m: float = 0.3
    height_hz: float = 0.1
    yaw_rad: float = 0.0

    def wall_axes(self) -> np.ndarray:
        """(3, 3) matrix whose columns are n̂, t̂, e_z in world ENU."""
        n = np.array([*self.wall_normal, 0.0])
        n /= np.linalg.norm(n)
        up = np.array([0.0, 0.0, 1.0])
        return np.stack([n, np.cross(up, n), up], axis=1)

    def sample(self, t_s: np.ndarray) -> ReferenceTrack:
        """Reference at times ``t_s`` (n,) [s]."""
        local = Lissajous(centre_m=(self.distance_m, 0.0, self.height_m),
                          amplitude_m=(self.distance_amplitude_m, self.along_amplitude_m,
                                       self.height_amplitude_m),
                          frequency_hz=(self.distance_hz, self.along_hz, self.height_hz),
                          phase_rad=(0.0, 0.0, 0.5 * np.pi), yaw_rad=self.yaw_rad).sample(t_s)
        axes = self.wall_axes()
        origin = np.array([*self.wall_point_m, 0.0])
        local.position_m = origin + local.position_m @ axes.T
        local.velocity_mps = local.velocity_mps @ axes.T
        local.acceleration_mps2 = local.acceleration_mps2 @ axes.T
        return local


Trajectory = PeriodicDip | Hover | Step | Lissajous | TakeoffLanding | AlongWall
