"""Telemetry of the simulated autopilot: what it streams, how often, and the messages' contents.

Streams (default rates; ``MAV_CMD_SET_MESSAGE_INTERVAL`` changes all but HEARTBEAT):

==================  =======  ======================================================
message             default  contents (NED/FRD, from the true state)
==================  =======  ======================================================
HEARTBEAT (0)       1 Hz     identity, mode, armed flag, state (fixed rate)
SYS_STATUS (1)      1 Hz     sensors present/healthy, battery (:class:`Battery`)
ATTITUDE (30)       10 Hz    Euler ZYX roll, pitch, yaw [rad]; body rates FRD [rad/s]
LOCAL_POSITION_NED  10 Hz    position [m] and velocity [m/s] NED — only while the
(32)                         estimator has a position source
ODOMETRY (331)      off      pose NED←FRD, body-frame FRD velocity and rates — only
                             with a position source
EXTENDED_SYS_STATE  1 Hz     ``landed_state`` (:mod:`.landing`), ``vtol_state`` 0
(245)
==================  =======  ======================================================

EXTENDED_SYS_STATE: both autopilots stream it (PX4
``src/modules/mavlink/mavlink_main.cpp``, ArduCopter ``GCS_MAVLINK_Copter``); the SITL runs showed
1–5 Hz, the double's default is 1 Hz (assumed).

``SET_MESSAGE_INTERVAL``: param1 = message id, param2 = interval [µs]; 0 = default rate, −1 =
off (https://mavlink.io/en/messages/common.html#MAV_CMD_SET_MESSAGE_INTERVAL). Intervals
shorter than 1/:data:`MAX_RATE_HZ` are served at that rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...core.plant.rigid_body import OMEGA, POS, QUAT, VEL
from ...core.rotations import quat_to_euler_zyx, quat_to_matrix
from ..frames import attitude_enu_flu_to_ned_frd, enu_to_ned, flu_to_frd
from .landing import MAV_VTOL_STATE_UNDEFINED

HEARTBEAT, SYS_STATUS, ATTITUDE, LOCAL_POSITION_NED, ODOMETRY = 0, 1, 30, 32, 331
EXTENDED_SYS_STATE = 245
DEFAULT_INTERVALS_S: dict[int, float | None] = {
    HEARTBEAT: 1.0, SYS_STATUS: 1.0, ATTITUDE: 0.1, LOCAL_POSITION_NED: 0.1, ODOMETRY: None,
    EXTENDED_SYS_STATE: 1.0}
ADJUSTABLE = frozenset({SYS_STATUS, ATTITUDE, LOCAL_POSITION_NED, ODOMETRY, EXTENDED_SYS_STATE})
MAX_RATE_HZ = 200.0
MAV_FRAME_LOCAL_NED = 1
MAV_FRAME_BODY_FRD = 12
MAV_ESTIMATOR_TYPE_NAIVE = 1


class TelemetrySchedule:
    """Which stream is due when (see the module docstring)."""

    def __init__(self) -> None:
        self.intervals_s: dict[int, float | None] = dict(DEFAULT_INTERVALS_S)
        self._next_s: dict[int, float] = {}

    def set_interval(self, message_id: int, interval_us: float) -> bool:
        """Apply a SET_MESSAGE_INTERVAL request; False if this message cannot be changed."""
        if message_id not in ADJUSTABLE or not math.isfinite(interval_us):
            return False
        if interval_us < 0:
            self.intervals_s[message_id] = None
        elif interval_us == 0:
            self.intervals_s[message_id] = DEFAULT_INTERVALS_S[message_id]
        else:
            self.intervals_s[message_id] = max(interval_us * 1e-6, 1.0 / MAX_RATE_HZ)
        self._next_s.pop(message_id, None)
        return True

    def due(self, now_s: float) -> list[int]:
        """The streams due at ``now_s`` [s]; each is then scheduled one interval later."""
        out = []
        for message_id, interval in self.intervals_s.items():
            if interval is None:
                continue
            next_s = self._next_s.get(message_id, now_s)
            if now_s >= next_s:
                out.append(message_id)
                # keep the cadence, but never try to catch up more than one interval
                self._next_s[message_id] = max(next_s + interval, now_s)
        return out

    def next_due_s(self, now_s: float) -> float:
        """When the next stream is due [s] (``now_s`` if one is due already)."""
        pending = [self._next_s.get(m, now_s) for m, i in self.intervals_s.items()
                   if i is not None]
        return min(pending, default=now_s + 1.0)


@dataclass
class Battery:
    """A stand-in 4S battery for SYS_STATUS — not a battery model.

    Current ``I = hover_current_a · (T / m g)^1.5`` (rotor power ∝ T^1.5, momentum theory),
    charge drawn from ``capacity_mah``, voltage linear in the remaining charge between
    ``empty_v`` and ``full_v``.
    """

    capacity_mah: float = 5000.0
    hover_current_a: float = 12.0
    full_v: float = 16.8
    empty_v: float = 14.0
    used_mah: float = 0.0
    current_a: float = 0.0

    def draw(self, thrust_n: float, weight_n: float, dt_s: float) -> None:
        """Draw the current of collective thrust ``thrust_n`` for ``dt_s`` seconds."""
        self.current_a = self.hover_current_a * (max(thrust_n, 0.0) / weight_n) ** 1.5
        self.used_mah = min(self.capacity_mah, self.used_mah + self.current_a * dt_s / 3.6)

    @property
    def remaining(self) -> float:
        """Remaining charge fraction, 0…1."""
        return 1.0 - self.used_mah / self.capacity_mah

    @property
    def voltage_v(self) -> float:
        """Terminal voltage [V]."""
        return self.empty_v + (self.full_v - self.empty_v) * self.remaining


def attitude_message(mav, time_boot_ms: int, state: np.ndarray):
    """ATTITUDE of the true ``state`` (17,): Euler ZYX of NED←FRD, body rates FRD."""
    q_ned = attitude_enu_flu_to_ned_frd(state[QUAT])
    roll, pitch, yaw = quat_to_euler_zyx(q_ned)
    p, q, r = flu_to_frd(state[OMEGA])
    return mav.attitude_encode(time_boot_ms, roll, pitch, yaw, p, q, r)


def local_position_message(mav, time_boot_ms: int, state: np.ndarray):
    """LOCAL_POSITION_NED of the true ``state`` (17,)."""
    x, y, z = enu_to_ned(state[POS])
    vx, vy, vz = enu_to_ned(state[VEL])
    return mav.local_position_ned_encode(time_boot_ms, x, y, z, vx, vy, vz)


def extended_sys_state_message(mav, landed_state: int):
    """EXTENDED_SYS_STATE with ``landed_state`` (``MAV_LANDED_STATE``), ``vtol_state`` 0."""
    return mav.extended_sys_state_encode(MAV_VTOL_STATE_UNDEFINED, landed_state)


def odometry_message(mav, time_usec: int, state: np.ndarray):
    """ODOMETRY of the true ``state`` (17,): pose in MAV_FRAME_LOCAL_NED, velocity and rates in
    MAV_FRAME_BODY_FRD, covariances unknown (NaN first element, as the message defines)."""
    q_ned = attitude_enu_flu_to_ned_frd(state[QUAT])
    x, y, z = enu_to_ned(state[POS])
    r = quat_to_matrix(state[QUAT])
    vx, vy, vz = flu_to_frd(r.T @ state[VEL])
    p, q, rr = flu_to_frd(state[OMEGA])
    unknown = [math.nan] + [0.0] * 20
    return mav.odometry_encode(time_usec, MAV_FRAME_LOCAL_NED, MAV_FRAME_BODY_FRD, x, y, z,
                               list(q_ned), vx, vy, vz, p, q, rr, unknown, unknown,
                               estimator_type=MAV_ESTIMATOR_TYPE_NAIVE)
