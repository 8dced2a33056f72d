"""The two autopilots' identities and flight-mode numbers, as they appear on MAVLink.

A vehicle's HEARTBEAT carries ``autopilot`` (``MAV_AUTOPILOT``), ``base_mode`` (flags; bit 7
``MAV_MODE_FLAG_SAFETY_ARMED``) and ``custom_mode`` (the autopilot's own mode number). The
encodings differ:

* **PX4** (``MAV_AUTOPILOT_PX4`` = 12): ``custom_mode = main_mode << 16 | sub_mode << 24``
  (PX4-Autopilot ``src/modules/commander/px4_custom_mode.h``); OFFBOARD is main mode 6. A mode
  is requested with ``MAV_CMD_DO_SET_MODE`` (176): param1 = ``MAV_MODE_FLAG_CUSTOM_MODE_ENABLED``,
  param2 = main mode, param3 = sub mode.
* **ArduPilot Copter** (``MAV_AUTOPILOT_ARDUPILOTMEGA`` = 3): ``custom_mode`` is the Copter
  mode number (ArduPilot ``ArduCopter/mode.h``, ``Mode::Number``); GUIDED_NOGPS is 20. Requested
  with ``MAV_CMD_DO_SET_MODE``: param1 = ``MAV_MODE_FLAG_CUSTOM_MODE_ENABLED``, param2 = mode.

The offboard mode this package flies in is OFFBOARD on PX4 and GUIDED_NOGPS on ArduPilot (the
guided mode that takes attitude targets without needing a position estimate).

Pure Python: no pymavlink and no ROS here; the numbers are MAVLink protocol constants.
"""

from __future__ import annotations

from dataclasses import dataclass, field

MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_PX4 = 12
MAV_MODE_FLAG_SAFETY_ARMED = 128
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1

_PX4_MODES = {  # name: (main mode, sub mode)
    "MANUAL": (1, 0), "ALTCTL": (2, 0), "POSCTL": (3, 0), "AUTO.TAKEOFF": (4, 2),
    "AUTO.LOITER": (4, 3), "AUTO.MISSION": (4, 4), "AUTO.RTL": (4, 5), "AUTO.LAND": (4, 6),
    "ACRO": (5, 0), "OFFBOARD": (6, 0), "STABILIZED": (7, 0),
}
_COPTER_MODES = {
    "STABILIZE": 0, "ACRO": 1, "ALT_HOLD": 2, "AUTO": 3, "GUIDED": 4, "LOITER": 5, "RTL": 6,
    "CIRCLE": 7, "LAND": 9, "POSHOLD": 16, "BRAKE": 17, "GUIDED_NOGPS": 20,
}


def _px4_custom_mode(main: int, sub: int) -> int:
    return (main << 16) | (sub << 24)


@dataclass(frozen=True)
class AutopilotProfile:
    """One autopilot's MAVLink identity and mode table.

    Attributes:
        name: ``px4`` or ``ardupilot``.
        mav_autopilot: its ``MAV_AUTOPILOT`` value in HEARTBEAT.
        offboard_mode: the mode the bridge requests to fly attitude targets.
        land_mode: the autopilot's own landing mode (``~/land``).
        attitude_modes: every mode in which the autopilot flies SET_ATTITUDE_TARGET (ArduCopter
            flies them in GUIDED too, PX4 only in OFFBOARD).
        modes: mode name → ``custom_mode`` as the HEARTBEAT reports it.
        set_mode_params: mode name → (param1, param2, param3) of ``MAV_CMD_DO_SET_MODE``.
    """

    name: str
    mav_autopilot: int
    offboard_mode: str
    attitude_modes: frozenset[str]
    land_mode: str = "LAND"
    modes: dict[str, int] = field(default_factory=dict)
    set_mode_params: dict[str, tuple[float, float, float]] = field(default_factory=dict)

    def mode_name(self, custom_mode: int) -> str:
        """The mode's name, or ``custom <n>`` for a number not in the table."""
        for name, number in self.modes.items():
            if number == custom_mode:
                return name
        return f"custom {custom_mode}"

    def custom_mode(self, name: str) -> int:
        """``custom_mode`` of the named mode; ``ValueError`` listing the known names."""
        try:
            return self.modes[name]
        except KeyError:
            raise ValueError(f"{self.name} has no mode {name!r}; known: "
                             f"{', '.join(self.modes)}") from None

    def in_offboard(self, custom_mode: int) -> bool:
        """Whether a HEARTBEAT's ``custom_mode`` is one that flies attitude targets."""
        return any(custom_mode == self.modes[name] for name in self.attitude_modes)


PX4 = AutopilotProfile(
    name="px4", mav_autopilot=MAV_AUTOPILOT_PX4, offboard_mode="OFFBOARD", land_mode="AUTO.LAND",
    attitude_modes=frozenset({"OFFBOARD"}),
    modes={name: _px4_custom_mode(*mm) for name, mm in _PX4_MODES.items()},
    set_mode_params={name: (float(MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(main), float(sub))
                     for name, (main, sub) in _PX4_MODES.items()})

ARDUPILOT = AutopilotProfile(
    name="ardupilot", mav_autopilot=MAV_AUTOPILOT_ARDUPILOTMEGA, offboard_mode="GUIDED_NOGPS",
    attitude_modes=frozenset({"GUIDED", "GUIDED_NOGPS"}),
    modes=dict(_COPTER_MODES),
    set_mode_params={name: (float(MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(number), 0.0)
                     for name, number in _COPTER_MODES.items()})

PROFILES: dict[str, AutopilotProfile] = {PX4.name: PX4, ARDUPILOT.name: ARDUPILOT}


def profile_named(name: str) -> AutopilotProfile:
    """The profile called ``name`` (``px4`` / ``ardupilot``); ``ValueError`` otherwise."""
    try:
        return PROFILES[name]
    except KeyError:
        raise ValueError(f"autopilot must be one of {', '.join(PROFILES)}, got {name!r}") from None


def profile_for_heartbeat(mav_autopilot: int) -> AutopilotProfile | None:
    """The profile whose HEARTBEAT ``autopilot`` field is ``mav_autopilot``, if any."""
    for profile in PROFILES.values():
        if profile.mav_autopilot == mav_autopilot:
            return profile
    return None


def is_armed(base_mode: int) -> bool:
    """HEARTBEAT ``base_mode`` has ``MAV_MODE_FLAG_SAFETY_ARMED`` set."""
    return bool(base_mode & MAV_MODE_FLAG_SAFETY_ARMED)
