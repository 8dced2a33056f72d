"""Landed state of the simulated autopilot: take-off and touchdown, as the land detectors see them.

**Take-off** (after the ground wait, in the offboard mode): ArduCopter takes off on any positive
thrust (or climb rate) (``ArduCopter/mode_guided.cpp``, ``angle_control_run``:
``positive_thrust_or_climbrate`` clears ``land_complete``); PX4's land detector leaves "landed"
as soon as the throttle is above its *low throttle* (below).

**Touchdown** — a lifted vehicle back on the ground — is declared when, for ``trigger_s``, the
commanded throttle is at most the *low throttle*, the vertical speed is small and the vehicle
is within :data:`TOUCHDOWN_HEIGHT_M` of the height it took off from:

* ArduCopter ``ArduCopter/land_detector.cpp``: motors at their lower limit ("less than 12.5 %
  hover throttle"), |climb rate| < 1 m/s, filtered acceleration ≤ 1 m/s², for
  ``LAND_DETECTOR_TRIGGER_SEC`` = 1 s;
* PX4 ``src/modules/land_detector/MulticopterLandDetector.cpp``: throttle ≤ ``MPC_MANTHR_MIN`` +
  0.01 = 0.09 (the *maybe landed* stage without climb-rate control, as in offboard attitude),
  |v_z| ≤ ``LNDMC_Z_VEL_MAX`` = 0.25 m/s, its three stages taking ``LNDMC_TRIG_TIME`` = 1 s.

The height condition is the double's stand-in for what the real detectors sense through the
ground's reaction (no acceleration, no rotation): a vehicle in free air with low throttle
falls through the band within a fraction of the trigger time. It is also what keeps a vehicle
hovering in ground effect (thrust below hover, at its take-off height) flying: its throttle is
far above the low throttle.

EXTENDED_SYS_STATE ``landed_state`` (:func:`landed_state`): ON_GROUND disarmed or not lifted
(``land_complete``), LANDING while lifted in a landing mode, IN_AIR otherwise — ArduCopter
``GCS_MAVLINK_Copter::landed_state()``, PX4 ``src/modules/mavlink/streams/EXTENDED_SYS_STATE.hpp``
(TAKEOFF only in take-off modes, which the double does not fly); ``vtol_state`` UNDEFINED (0).
"""

from __future__ import annotations

from dataclasses import dataclass

MAV_LANDED_STATE_ON_GROUND, MAV_LANDED_STATE_IN_AIR = 1, 2
MAV_LANDED_STATE_TAKEOFF, MAV_LANDED_STATE_LANDING = 3, 4
MAV_VTOL_STATE_UNDEFINED = 0
TOUCHDOWN_HEIGHT_M = 0.05
"""A touchdown is within this of the take-off height [m] (the double's condition; assumed)."""


@dataclass(frozen=True)
class LandDetectorRules:
    """One autopilot's land detector (module docstring).

    Attributes:
        low_throttle_base, low_throttle_of_hover: the *low throttle* is ``base + of_hover ·
            hover throttle`` (normalised thrust, 0…1).
        max_climb_rate_mps: largest |vertical speed| of a vehicle on the ground [m/s].
        trigger_s: the conditions must hold this long [s].
        takeoff_above_low: it takes off only above the low throttle (PX4); else on any
            positive thrust (ArduCopter).
    """

    low_throttle_base: float
    low_throttle_of_hover: float
    max_climb_rate_mps: float
    trigger_s: float
    takeoff_above_low: bool

    def low_throttle(self, hover_throttle: float) -> float:
        """The low throttle for a vehicle hovering at ``hover_throttle``."""
        return self.low_throttle_base + self.low_throttle_of_hover * hover_throttle


ARDUPILOT_LAND_DETECTOR = LandDetectorRules(0.0, 0.125, 1.0, 1.0, takeoff_above_low=False)
PX4_LAND_DETECTOR = LandDetectorRules(0.09, 0.0, 0.25, 1.0, takeoff_above_low=True)


class LandDetector:
    """Touchdown detection of one vehicle (module docstring).

    Args:
        rules: the autopilot's detector.
        hover_throttle: the vehicle's hover throttle (normalised thrust).
    """

    def __init__(self, rules: LandDetectorRules, hover_throttle: float) -> None:
        self.rules = rules
        self.low_throttle = rules.low_throttle(hover_throttle)
        self.takeoff_throttle = self.low_throttle if rules.takeoff_above_low else 0.0
        """A thrust-semantics target lifts a vehicle on the ground above this throttle."""
        self._since_s: float | None = None

    def reset(self) -> None:
        """Forget the conditions seen so far (at take-off)."""
        self._since_s = None

    def touched_down(self, now_s: float, height_above_takeoff_m: float, climb_rate_mps: float,
                     throttle: float) -> bool:
        """Whether the vehicle has stood on the ground for ``trigger_s`` at ``now_s`` [s]:
        height above its take-off height [m], vertical speed [m/s], commanded throttle."""
        standing = (abs(height_above_takeoff_m) <= TOUCHDOWN_HEIGHT_M
                    and abs(climb_rate_mps) < self.rules.max_climb_rate_mps
                    and throttle <= self.low_throttle)
        if not standing:
            self._since_s = None
            return False
        if self._since_s is None:
            self._since_s = now_s
        return now_s - self._since_s >= self.rules.trigger_s


def landed_state(on_ground: bool, landing_mode: bool) -> int:
    """EXTENDED_SYS_STATE ``landed_state`` (module docstring)."""
    if on_ground:
        return MAV_LANDED_STATE_ON_GROUND
    return MAV_LANDED_STATE_LANDING if landing_mode else MAV_LANDED_STATE_IN_AIR
