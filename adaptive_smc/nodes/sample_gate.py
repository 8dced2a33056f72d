"""Which incoming pose/odometry samples a node uses: the refusals of the controller's input.

A sample is refused, and counted by reason, when it is **non-finite**, **out of order** (its
stamp not later than the last accepted one) or **stale** (older than ``timeout_ns`` on the
node's clock when it arrives). A stamp more than :data:`CLOCK_RESET_NS` *before* the last
accepted one is not out of order but a new time base (a restarted simulation or bag): the
gate starts over and says so. The controller's ``odom`` input and the ``mocap_odometry``
node's ``mocap/pose`` input use the same gate.
"""

from __future__ import annotations

CLOCK_RESET_NS = 1_000_000_000
"""A stamp this far [ns] before the last accepted one means the clock was reset."""
REASONS = ("non_finite", "out_of_order", "stale")


class SampleGate:
    """Accept or refuse samples (module docstring).

    Args:
        timeout_ns: largest age on arrival [ns].
    """

    def __init__(self, timeout_ns: int) -> None:
        self.timeout_ns = int(timeout_ns)
        self.last_stamp_ns = -1
        """Stamp of the last accepted sample [ns] (−1: none yet)."""

    def check(self, stamp_ns: int, now_ns: int, finite: bool) -> tuple[str | None, bool]:
        """(None if accepted else the reason, one of :data:`REASONS`; whether the clock was
        reset first)."""
        if not finite:
            return "non_finite", False
        reset = self.last_stamp_ns - stamp_ns > CLOCK_RESET_NS
        if reset:
            self.last_stamp_ns = -1
        if stamp_ns <= self.last_stamp_ns:
            return "out_of_order", reset
        if now_ns - stamp_ns > self.timeout_ns:
            return "stale", reset
        self.last_stamp_ns = stamp_ns
        return None, reset
