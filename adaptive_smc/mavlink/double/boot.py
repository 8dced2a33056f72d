"""What the simulated autopilot says while it boots: STATUSTEXTs of mixed severity.

A real autopilot greets its link with a burst of texts whose severities change from one to the
next — a bridge that logs them must cope (rclpy refuses to change the severity of one logging
call site). The double says, each text once when its *milestone* is first reached:

ArduCopter (ArduCopter 4.7-dev SITL observation; sources per text):

==========  ========  =====================================================================
milestone   severity  text (source)
==========  ========  =====================================================================
boot        INFO      ``ArduCopter V4.7.0-dev (90700977)`` (the firmware string,
                      ``GCS_MAVLINK::send_banner`` in ``libraries/GCS_MAVLink/GCS_Common.cpp``;
                      version and git hash of the observed SITL build)
boot        INFO      ``Frame: QUAD/X`` (``GCS_MAVLINK_Copter::send_banner``)
boot        CRITICAL  ``PreArm: …`` while the estimator is not ready, again every 30 s
                      (``AP_Arming::update``, ``PREARM_DISPLAY_PERIOD``; ``check_failed`` sends
                      CRITICAL)
ready       INFO      ``ArduPilot Ready`` (end of ``AP_Vehicle::setup``)
gps         INFO      ``EKF3 IMU0 is using GPS`` (``libraries/AP_NavEKF3/AP_NavEKF3_Control.cpp``,
                      ``setAidingMode``)
origin      INFO      ``EKF3 IMU0 origin set`` (``AP_NavEKF3_core.cpp``, ``setOrigin`` /
                      ``setOriginLLH``: from GPS or SET_GPS_GLOBAL_ORIGIN)
==========  ========  =====================================================================

PX4 (``src/modules/commander``; ``src/lib/systemlib/mavlink_log.h``):

==========  ========  =====================================================================
boot        CRITICAL  ``Preflight Fail: height estimate not valid`` while the estimator is not
                      ready (health checks, ``mavlink_log_critical`` — the PX4 *console* shows
                      such lines as WARN, the wire carries CRITICAL)
estimator   INFO      ``Ready for takeoff!`` (``Commander.cpp``, ``mavlink_log_info``)
==========  ========  =====================================================================

Milestones (computed by :mod:`.vehicle_double`): ``boot``; ``ready`` — ``boot_ready_s`` after
boot; ``estimator`` — ``ekf_ready_delay_s``; ``gps`` — a position from GPS; ``origin`` — an EKF
origin exists. Wordings are close to the autopilots', not verbatim for every version.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass

MAV_SEVERITY_CRITICAL = 2
MAV_SEVERITY_WARNING = 4
MAV_SEVERITY_NOTICE = 5
MAV_SEVERITY_INFO = 6

GPS_ORIGIN = (-353_632_610, 1_491_652_300, 584_000)
"""EKF origin a GPS gives (latitude, longitude [1e-7 deg], altitude [mm]): ArduPilot SITL's
default home, CMAC (``Tools/autotest/locations.txt``); assumed."""


@dataclass(frozen=True)
class BootText:
    """One STATUSTEXT, said once when ``milestone`` is first reached."""

    milestone: str
    severity: int
    text: str


@dataclass(frozen=True)
class BootRules:
    """An autopilot's boot texts.

    Attributes:
        texts: the milestone texts, in the order they are said.
        not_ready_texts: CRITICAL texts said from boot on while the estimator is not ready.
        not_ready_period_s: they are repeated this often [s]; None = said once.
    """

    texts: tuple[BootText, ...]
    not_ready_texts: tuple[str, ...]
    not_ready_period_s: float | None


ARDUPILOT_BOOT = BootRules(
    texts=(BootText("boot", MAV_SEVERITY_INFO, "ArduCopter V4.7.0-dev (90700977)"),
           BootText("boot", MAV_SEVERITY_INFO, "Frame: QUAD/X"),
           BootText("ready", MAV_SEVERITY_INFO, "ArduPilot Ready"),
           BootText("gps", MAV_SEVERITY_INFO, "EKF3 IMU0 is using GPS"),
           BootText("origin", MAV_SEVERITY_INFO, "EKF3 IMU0 origin set")),
    not_ready_texts=("PreArm: EKF attitude is bad", "PreArm: Need Alt Estimate"),
    not_ready_period_s=30.0)
PX4_BOOT = BootRules(
    texts=(BootText("estimator", MAV_SEVERITY_INFO, "Ready for takeoff!"),),
    not_ready_texts=("Preflight Fail: height estimate not valid",),
    not_ready_period_s=None)


class BootAnnouncer:
    """Which boot texts are due (module docstring)."""

    def __init__(self, rules: BootRules) -> None:
        self.rules = rules
        self._said: set[int] = set()
        self._next_report_s: float | None = 0.0

    def due(self, uptime_s: float, reached: Collection[str],
            estimator_ready: bool) -> list[tuple[int, str]]:
        """``(severity, text)`` to say now, ``uptime_s`` [s] after boot, with the milestones
        ``reached``; each milestone text once, the not-ready report on its period."""
        out = []
        for i, boot_text in enumerate(self.rules.texts):
            if i not in self._said and boot_text.milestone in reached:
                self._said.add(i)
                out.append((boot_text.severity, boot_text.text))
        if (not estimator_ready and self._next_report_s is not None
                and uptime_s >= self._next_report_s):
            out += [(MAV_SEVERITY_CRITICAL, text) for text in self.rules.not_ready_texts]
            period = self.rules.not_ready_period_s
            self._next_report_s = None if period is None else uptime_s + period
        return out
