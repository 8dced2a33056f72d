"""The bridge's side of MAVLink TIMESYNC (:mod:`adaptive_smc.mavlink.timesync`).

**One clock for everything the bridge sends.** ``clock_ns`` is the clock of the stamps the
bridge puts on the wire: ODOMETRY / VISION_POSITION_ESTIMATE ``time_usec`` is the mocap
sample's own stamp (ROS time, :mod:`.mocap`), and the autopilot's TIMESYNC requests are answered
with ``clock_ns()`` at receipt — in the ROS node the node's ROS clock. So

* PX4 maps our ``time_usec`` into its boot time with the offset it estimates from our answers:
  ``MavlinkReceiver::handle_message_odometry`` / ``handle_message_vision_position_estimate``
  set ``timestamp_sample = _mavlink_timesync.sync_stamp(time_usec)``
  (``src/modules/mavlink/mavlink_receiver.cpp``), and ``Timesync::sync_stamp`` adds the offset
  once converged, else returns the receipt time (``src/lib/timesync/Timesync.cpp``). Sending in
  PX4's time base instead would convert twice (our mapping, then PX4's offset ≈ 0 only if we
  also answered in PX4's clock) and would jump when our own estimate converges or resets;
* ArduPilot ignores TIMESYNC for these stamps: ``GCS_MAVLINK::handle_odometry`` /
  ``handle_common_vision_position_estimate_data`` pass ``time_usec`` through
  ``correct_offboard_timestamp_usec_to_ms`` (``libraries/GCS_MAVLink/GCS_Common.cpp``), the
  least-lag jitter correction (``libraries/AP_RTC/JitterCorrection.cpp``), which needs only a
  monotonic sender clock without jumps — our own clock is that; a switch of time base at our
  convergence would be a jump of the size of the offset.

**Our own requests** (``timesync.rate_hz``, 0 = none) estimate the offset bridge − autopilot
with PX4's filter; once converged, the autopilot's own sample times (LOCAL_POSITION_NED
``time_boot_ms``, ODOMETRY ``time_usec``) are mapped onto ``clock_ns`` to stamp
``vehicle/odom``; before that (and after a reset) the receipt time is used.

pymavlink 2.4.50's TIMESYNC has no ``target_system`` / ``target_component`` (a later MAVLink 2
extension), so our answers go with targets 0, as ArduPilot's do; replies are matched to our
requests by ``ts1`` instead (ArduPilot's way, ``timesync_timestamp_ns``), so a reply the
autopilot gave another requester on a shared link is not taken.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass

from ..timesync import Timesync, TimesyncParams, TimesyncStatus
from .config import TimesyncParams as BridgeTimesyncParams


@dataclass
class StampCounters:
    """How ``vehicle/odom`` samples were stamped."""

    autopilot_time: int = 0
    receipt_time: int = 0


class VehicleClock:
    """TIMESYNC with one autopilot (module docstring).

    Args:
        config: ``timesync.*`` parameters.
        clock_ns: the bridge's clock [ns] (the clock of the stamps it sends).
        id_tag: added to our requests' ``ts1`` (our component id).
    """

    def __init__(self, config: BridgeTimesyncParams, clock_ns: Callable[[], int],
                 id_tag: int = 0) -> None:
        self.config = config
        self.clock_ns = clock_ns
        self.sync = Timesync(TimesyncParams(max_rtt_s=config.max_rtt_s,
                                            convergence_samples=config.convergence_samples),
                             id_tag=id_tag)
        self.stamps = StampCounters()
        self._next_request_s = 0.0
        self._lock = threading.Lock()  # receiving, streaming and status threads

    def on_message(self, msg, mav):
        """A TIMESYNC from the autopilot: our answer to a request (a message to send), or
        None after a reply was taken into the filter."""
        now_ns = self.clock_ns()
        with self._lock:
            if msg.tc1 == 0:
                return mav.timesync_encode(*self.sync.answer(msg.ts1, now_ns))
            self.sync.on_reply(msg.tc1, msg.ts1, now_ns)
        return None

    def request_due(self, mav, now_s: float):
        """Our next request if one is due at monotonic ``now_s`` [s] (else None)."""
        if self.config.rate_hz <= 0.0 or now_s < self._next_request_s:
            return None
        self._next_request_s = max(self._next_request_s + 1.0 / self.config.rate_hz, now_s)
        with self._lock:
            return mav.timesync_encode(*self.sync.request(self.clock_ns()))

    def stamp_ns(self, autopilot_us: int | None) -> int | None:
        """The autopilot's sample time [µs since its boot] on our clock [ns]; None (= use the
        receipt time) while not converged or without a sample time. Counted."""
        with self._lock:
            local = (None if autopilot_us is None
                     else self.sync.to_local_ns(autopilot_us * 1000))
        if local is None:
            self.stamps.receipt_time += 1
        else:
            self.stamps.autopilot_time += 1
        return local

    def status(self) -> TimesyncStatus:
        """The filter's snapshot."""
        with self._lock:
            return self.sync.status()
