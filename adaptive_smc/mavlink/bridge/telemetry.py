"""What the vehicle tells us, converted to ENU/FLU: mode, arming, battery, pose and twist.

:class:`VehicleTelemetry` consumes the autopilot's messages (pymavlink message objects, read
by attribute) and keeps the latest state:

* HEARTBEAT → autopilot identity, ``custom_mode`` (named through :mod:`.autopilot`), armed flag,
  ``system_status``;
* ATTITUDE (NED←FRD Euler ZYX, FRD rates) and LOCAL_POSITION_NED (position and velocity NED)
  → :class:`VehicleOdometry` in ENU/FLU, or ODOMETRY (pose frame LOCAL_NED/LOCAL_FRD, velocity
  in BODY_FRD / BODY_NED / the pose frame) when the vehicle sends it;
* SYS_STATUS → battery voltage [V] and remaining [%];
* STATUSTEXT → the last texts with their MAV_SEVERITY.

:class:`RateMeter` gives each message type's receive rate for ``/diagnostics``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from ...core.rotations import euler_zyx_to_quat, quat_to_matrix
from ..autopilot import AutopilotProfile, is_armed, profile_for_heartbeat
from ..frames import attitude_ned_frd_to_enu_flu, frd_to_flu, ned_to_enu

MAV_FRAME_LOCAL_NED = 1
MAV_FRAME_BODY_NED = 8
MAV_FRAME_BODY_FRD = 12
MAV_FRAME_LOCAL_FRD = 20
WORLD_FRAMES = (MAV_FRAME_LOCAL_NED, MAV_FRAME_LOCAL_FRD)


@dataclass(frozen=True)
class VehicleOdometry:
    """The autopilot's own estimate, ENU/FLU (nav_msgs/Odometry's convention).

    Attributes:
        position_m: world ENU [m].
        orientation_wxyz: world←body, ENU←FLU.
        velocity_body_mps: linear velocity in the body frame (FLU) [m/s].
        angular_velocity_body_radps: FLU [rad/s].
        source: the MAVLink message(s) it came from.
        time_boot_us: the autopilot's sample time [µs since its boot] (LOCAL_POSITION_NED
            ``time_boot_ms``, ODOMETRY ``time_usec``).
        stamp_ns: that time on the bridge's clock once TIMESYNC has converged [ns]; None = use
            the receipt time (:mod:`.clock_sync`).
    """

    position_m: tuple[float, float, float]
    orientation_wxyz: tuple[float, float, float, float]
    velocity_body_mps: tuple[float, float, float]
    angular_velocity_body_radps: tuple[float, float, float]
    source: str
    time_boot_us: int | None = None
    stamp_ns: int | None = None


def _tuple(a: np.ndarray) -> tuple:
    return tuple(float(x) for x in np.asarray(a).ravel())


class RateMeter:
    """Receive rate [Hz] of each message type over a sliding window of wall time."""

    def __init__(self, window_s: float = 2.0) -> None:
        self.window_s = window_s
        self._times: dict[str, deque] = {}

    def tick(self, name: str, now_s: float) -> None:
        """Record one ``name`` message received at ``now_s`` (monotonic seconds)."""
        times = self._times.setdefault(name, deque())
        times.append(now_s)
        while times and times[0] < now_s - self.window_s:
            times.popleft()

    def rates_hz(self, now_s: float) -> dict[str, float]:
        """Rate of every type seen, over the window ending at ``now_s``."""
        out = {}
        for name, times in self._times.items():
            while times and times[0] < now_s - self.window_s:
                times.popleft()
            out[name] = len(times) / self.window_s
        return out


@dataclass
class VehicleTelemetry:
    """Latest vehicle state from its messages (see the module docstring)."""

    profile: AutopilotProfile | None = None
    custom_mode: int | None = None
    armed: bool = False
    system_status: int = 0
    battery_voltage_v: float | None = None
    battery_remaining_pct: float | None = None
    statustext: deque = field(default_factory=lambda: deque(maxlen=8))
    odometry: VehicleOdometry | None = None
    _attitude: tuple | None = None
    _attitude_rates: tuple | None = None

    @property
    def mode(self) -> str:
        """Mode name (``unknown`` before the first HEARTBEAT)."""
        if self.custom_mode is None:
            return "unknown"
        return (self.profile.mode_name(self.custom_mode) if self.profile is not None
                else f"custom {self.custom_mode}")

    @property
    def last_statustext(self) -> str | None:
        """The newest STATUSTEXT's text (None before one arrived)."""
        return self.statustext[-1][1] if self.statustext else None

    @property
    def in_offboard(self) -> bool:
        """Whether the vehicle is in the mode attitude targets are flown in."""
        return (self.profile is not None and self.custom_mode is not None
                and self.profile.in_offboard(self.custom_mode))

    @property
    def attitude_enu_flu_wxyz(self) -> tuple | None:
        """Latest ATTITUDE as a quaternion ENU←FLU (None before one arrived)."""
        return self._attitude

    def on_heartbeat(self, msg, forced: AutopilotProfile | None = None) -> None:
        """HEARTBEAT: identity (unless ``forced``), mode, arming, status."""
        self.profile = forced or profile_for_heartbeat(msg.autopilot) or self.profile
        self.custom_mode = int(msg.custom_mode)
        self.armed = is_armed(int(msg.base_mode))
        self.system_status = int(msg.system_status)

    def on_sys_status(self, msg) -> None:
        """SYS_STATUS: battery (UINT16_MAX / −1 mean unknown)."""
        self.battery_voltage_v = None if msg.voltage_battery == 65535 \
            else msg.voltage_battery / 1000.0
        self.battery_remaining_pct = None if msg.battery_remaining < 0 \
            else float(msg.battery_remaining)

    def on_statustext(self, msg) -> str:
        """STATUSTEXT: remember and return the text."""
        text = msg.text if isinstance(msg.text, str) else bytes(msg.text).decode(errors="replace")
        text = text.rstrip("\x00")
        self.statustext.append((int(msg.severity), text))
        return text

    def on_attitude(self, msg) -> None:
        """ATTITUDE: NED←FRD Euler ZYX [rad] and FRD rates [rad/s]."""
        q_ned = euler_zyx_to_quat(np.array([[msg.roll, msg.pitch, msg.yaw]]))[0]
        self._attitude = _tuple(attitude_ned_frd_to_enu_flu(q_ned))
        self._attitude_rates = _tuple(frd_to_flu([msg.rollspeed, msg.pitchspeed, msg.yawspeed]))

    def on_local_position(self, msg) -> VehicleOdometry | None:
        """LOCAL_POSITION_NED (+ the latest ATTITUDE) → odometry; None before an ATTITUDE."""
        if self._attitude is None or self._attitude_rates is None:
            return None
        position = ned_to_enu([msg.x, msg.y, msg.z])
        velocity_world = ned_to_enu([msg.vx, msg.vy, msg.vz])
        r = quat_to_matrix(np.array([self._attitude]))[0]
        self.odometry = VehicleOdometry(_tuple(position), self._attitude,
                                        _tuple(r.T @ velocity_world), self._attitude_rates,
                                        "LOCAL_POSITION_NED+ATTITUDE",
                                        time_boot_us=int(msg.time_boot_ms) * 1000)
        return self.odometry

    def on_odometry(self, msg) -> VehicleOdometry | None:
        """ODOMETRY → odometry; None for frames this bridge does not convert."""
        if msg.frame_id not in WORLD_FRAMES:
            return None
        q_ned = np.asarray(msg.q, dtype=float)
        if not np.all(np.isfinite(q_ned)) or np.linalg.norm(q_ned) < 1e-6:
            return None
        q_enu = attitude_ned_frd_to_enu_flu(q_ned / np.linalg.norm(q_ned))
        r_enu = quat_to_matrix(q_enu[None])[0]
        v = np.array([msg.vx, msg.vy, msg.vz], dtype=float)
        if msg.child_frame_id == MAV_FRAME_BODY_FRD:
            v_body = frd_to_flu(v)
        elif msg.child_frame_id in (*WORLD_FRAMES, MAV_FRAME_BODY_NED):
            v_body = r_enu.T @ ned_to_enu(v)
        else:
            return None
        rates = frd_to_flu([msg.rollspeed, msg.pitchspeed, msg.yawspeed])
        if not all(math.isfinite(x) for x in (*v_body, *rates, msg.x, msg.y, msg.z)):
            return None
        self.odometry = VehicleOdometry(_tuple(ned_to_enu([msg.x, msg.y, msg.z])),
                                        _tuple(q_enu), _tuple(v_body), _tuple(rates), "ODOMETRY",
                                        time_boot_us=int(msg.time_usec))
        return self.odometry
