"""ArduCopter's GUIDED take-off before position targets (``setpoint.mode: position``).

ArduCopter in GUIDED does not leave the ground on position targets: while its land detector
says landed, the position controller runs its "safe ground handling" and the vehicle stays down
(``ArduCopter/mode_guided.cpp``, ``is_disarmed_or_landed()`` → ``make_safe_ground_handling()``),
and disarms after ``DISARM_DELAY`` (seen on 4.7-dev SITL: armed, targets sent, disarmed 9 s
later). Its GUIDED take-off is MAV_CMD_NAV_TAKEOFF (param 7: altitude above home [m];
https://ardupilot.org/dev/docs/copter-commands-in-guided-mode.html), and a position target
during it switches GUIDED's sub-mode from take-off to position control — before the vehicle is
up that puts it back on the ground. So after the hand-over the bridge sends NAV_TAKEOFF (again
each ``retry_s`` until accepted) and withholds position targets until the vehicle's estimate is
within :data:`REACHED_FRACTION` of the take-off height above where it stood, or
``timeout_s`` passed (then the targets go out and the take-off is reported as not reached).
PX4 needs none of this: OFFBOARD position targets lift it off.

Pure logic: the bridge feeds it times and heights (ENU z of its ``vehicle/odom`` [m]).
"""

from __future__ import annotations

from dataclasses import dataclass

MAV_CMD_NAV_TAKEOFF = 22
REACHED_FRACTION = 0.9
"""The take-off counts as done at this fraction of its height."""


@dataclass
class GuidedTakeoff:
    """One take-off: NAV_TAKEOFF to ``height_m`` above ``start_z_m``, then hand the position
    loop back to the targets.

    Attributes:
        height_m: the take-off height above the start [m].
        start_z_m: the vehicle's ENU height when it started [m].
        started_s: monotonic time of the start [s].
        timeout_s: after this long the targets resume whether or not it is up [s].
        retry_s: a refused or unanswered NAV_TAKEOFF is sent again after this long [s].
    """

    height_m: float
    start_z_m: float
    started_s: float
    timeout_s: float = 15.0
    retry_s: float = 1.0
    accepted: bool = False
    done: bool = False
    reason: str = ""
    _next_command_s: float = 0.0

    def command_due(self, now_s: float) -> bool:
        """Whether NAV_TAKEOFF should be sent now."""
        return not self.accepted and not self.done and now_s >= max(self._next_command_s,
                                                                    self.started_s)

    def answered(self, accepted: bool, message: str, now_s: float) -> None:
        """The vehicle's answer to NAV_TAKEOFF."""
        self.accepted = accepted
        self.reason = message
        if not accepted:
            self._next_command_s = now_s + self.retry_s

    def withholds_targets(self, z_m: float | None, now_s: float) -> bool:
        """Whether position targets must still wait (and mark the take-off done when not)."""
        if self.done:
            return False
        if z_m is not None and z_m - self.start_z_m >= REACHED_FRACTION * self.height_m:
            self.done, self.reason = True, f"take-off reached {z_m - self.start_z_m:.2f} m"
        elif now_s - self.started_s >= self.timeout_s:
            self.done = True
            self.reason = (f"take-off not reached in {self.timeout_s:g} s "
                           f"({self.reason or 'no answer'}); position targets resume")
        return not self.done
