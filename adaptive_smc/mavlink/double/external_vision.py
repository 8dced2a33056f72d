"""The double's TIMESYNC and how its estimator times mocap samples (external vision).

**TIMESYNC** (:class:`AutopilotTimesync`, protocol and filter in
:mod:`adaptive_smc.mavlink.timesync`): requests are answered with the boot clock [ns], as both
autopilots do. Requests of our own:

* PX4 — the ``TIMESYNC`` stream, 10 Hz on onboard links, changed by SET_MESSAGE_INTERVAL like
  any stream (``src/modules/mavlink/mavlink_main.cpp``, ``streams/TIMESYNC.hpp``); the replies
  feed PX4's offset filter (``src/lib/timesync/Timesync.cpp``: 500 samples to converge, RTT
  gate 10 ms);
* ArduPilot — one request every 10 s whose ``ts1`` carries its system id, used only to log the
  RTT (``libraries/GCS_MAVLink/GCS_Common.cpp`` ``send_timesync``, ``handle_timesync``); the
  double counts the matching replies and keeps their RTT.

**Sample times** (:class:`ExternalVision`), per ODOMETRY / VISION_POSITION_ESTIMATE /
ATT_POS_MOCAP:

* PX4: ``timestamp_sample = sync_stamp(time_usec)`` — the sample's stamp plus the offset once
  converged, else the receipt time (``src/modules/mavlink/mavlink_receiver.cpp``
  ``handle_message_odometry``). EKF2 then subtracts ``EKF2_EV_DELAY`` and half a filter period
  and pushes it into the observation buffer unless it is less than the minimum observation
  interval newer than the newest one there ("EV data too fast",
  ``src/modules/ekf2/EKF/estimator_interface.cpp`` ``setExtVisionData``; the interval is
  ``EKF2_DELAY_MAX`` / (buffer length − 1), the buffer length
  ``min(round(1.5 EKF2_DELAY_MAX / EKF2_PREDICT_US), ceil(EKF2_DELAY_MAX / EKF2_PREDICT_US))``,
  ``initialise_interface``; PX4 sets the minimum interval from the IMU buffer's measured span).
  It is fused when the delayed-time horizon — the oldest sample of the IMU buffer,
  ``ceil(EKF2_DELAY_MAX / EKF2_PREDICT_US) − 1`` filter periods behind now: 190 ms with the
  defaults; 152 ms measured on PX4 SIH, whose 250 Hz IMU makes the filter period 8 ms — passes
  it, and only if the horizon is less than 100 ms past it
  (``src/lib/ringbuffer/TimestampedRingBuffer.hpp`` ``pop_first_older_than``): a sample older
  than the horizon by 100 ms on arrival is never fused (``too_old``). A sample stamped so far
  ahead of the horizon that the buffer has turned over before the horizon reaches it is lost
  too (``too_new``; the double judges this on arrival from the buffer's span at the mean
  arrival interval, at least the minimum observation interval — a simplification of the
  ring's overwrite).
* ArduPilot: the stamp goes through ``JitterCorrection`` (least lag, clamped to 500 ms;
  :class:`~adaptive_smc.mavlink.timesync.JitterCorrection`) whatever TIMESYNC did, then EKF3
  subtracts ``VISO_DELAY_MS`` and clamps the time to the oldest IMU sample
  (``libraries/AP_NavEKF3/AP_NavEKF3_Measurements.cpp`` ``writeExtNavData``): no sample is
  refused for its age.

Only fused samples make a position source. The statistics: counts by fate and the mean *lag*
``receipt − fusion time`` of the fused ones (the latency the estimator compensates for).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..timesync import TIMESYNC_MSG_ID, JitterCorrection, Timesync
from .onboard_params import OnboardParameters

PX4_TIMESYNC_INTERVAL_S = 0.1
"""PX4's TIMESYNC stream on onboard links (10 Hz)."""
ARDUPILOT_TIMESYNC_INTERVAL_S = 10.0
"""ArduPilot's request period (``_timesync_request.interval_ms``, ``GCS.h``)."""
MIN_INTERVAL_S = 1.0 / 200.0
"""Fastest TIMESYNC stream the double serves (its telemetry's ``MAX_RATE_HZ``)."""
RING_MATCH_WINDOW_S = 0.1
"""``pop_first_older_than``: the horizon may be at most this far past a sample [s]."""
INTERVAL_SMOOTHING = 0.1
"""Gain of the moving average of the samples' arrival interval (the buffer's span)."""


class AutopilotTimesync:
    """The autopilot's side of TIMESYNC on its boot clock (module docstring).

    Args:
        autopilot: ``px4`` or ``ardupilot``.
        system_id: ArduPilot's tag in its requests' ``ts1``.
    """

    def __init__(self, autopilot: str, system_id: int) -> None:
        self.px4 = autopilot == "px4"
        self.sync = Timesync(id_tag=0 if self.px4 else system_id)
        self.interval_s: float | None = (PX4_TIMESYNC_INTERVAL_S if self.px4
                                         else ARDUPILOT_TIMESYNC_INTERVAL_S)
        self._next_s: float | None = None

    def set_interval(self, message_id: int, interval_us: float) -> bool:
        """SET_MESSAGE_INTERVAL for TIMESYNC (PX4 only: a stream there); False otherwise."""
        if message_id != TIMESYNC_MSG_ID or not self.px4 or not math.isfinite(interval_us):
            return False
        if interval_us < 0:
            self.interval_s = None
        elif interval_us == 0:
            self.interval_s = PX4_TIMESYNC_INTERVAL_S
        else:
            self.interval_s = max(interval_us * 1e-6, MIN_INTERVAL_S)
        self._next_s = None
        return True

    def on_message(self, mav, msg, boot_ns: int):
        """A TIMESYNC received at ``boot_ns``: the answer to a request, or None for a reply
        (taken into the filter; ArduPilot: counted, RTT kept)."""
        if msg.tc1 == 0:
            return mav.timesync_encode(*self.sync.answer(msg.ts1, boot_ns))
        self.sync.on_reply(msg.tc1, msg.ts1, boot_ns)
        return None

    def request_due(self, mav, now_s: float, boot_ns: int):
        """Our request if one is due at ``now_s`` [s] (else None)."""
        if self.interval_s is None:
            return None
        if self._next_s is None:  # PX4's stream starts at once; ArduPilot's first after 10 s
            self._next_s = now_s if self.px4 else now_s + self.interval_s
        if now_s < self._next_s:
            return None
        self._next_s = max(self._next_s + self.interval_s, now_s)
        return mav.timesync_encode(*self.sync.request(boot_ns))

    def sync_stamp_us(self, remote_us: int, receipt_us: int) -> tuple[int, bool]:
        """PX4 ``Timesync::sync_stamp``: (boot time [µs], whether the offset was used)."""
        local = self.sync.to_local_ns(remote_us * 1000)
        return (receipt_us, False) if local is None else (local // 1000, True)


@dataclass
class VisionCounters:
    """Mocap samples by fate (module docstring)."""

    received: int = 0
    fused: int = 0
    too_old: int = 0
    too_new: int = 0
    too_fast: int = 0
    timesync_stamped: int = 0
    receipt_stamped: int = 0
    lag_sum_s: float = 0.0

    @property
    def mean_lag_s(self) -> float | None:
        """Mean ``receipt − fusion time`` of the fused samples [s]."""
        return self.lag_sum_s / self.fused if self.fused else None


class ExternalVision:
    """How the estimator times and keeps mocap samples (module docstring)."""

    def __init__(self, autopilot: str, timesync: AutopilotTimesync,
                 onboard: OnboardParameters) -> None:
        self.px4 = autopilot == "px4"
        self.timesync = timesync
        self.onboard = onboard
        self.jitter = JitterCorrection()
        self.counters = VisionCounters()
        self._newest_us: int | None = None
        self._last_receipt_us: int | None = None
        self._interval_us: float | None = None

    def _buffer(self) -> tuple[int, float, float]:
        """PX4 ``initialise_interface``: observation buffer length, minimum interval [s] and
        the delayed-time horizon behind now [s] — the IMU buffer's span, (length − 1) filter
        periods."""
        delay_max_ms = self.onboard.get("EKF2_DELAY_MAX")
        period_ms = self.onboard.get("EKF2_PREDICT_US") / 1000.0
        imu_length = max(2, math.ceil(delay_max_ms / period_ms))
        length = max(2, min(round(1.5 * delay_max_ms / period_ms), imu_length))
        horizon_s = (imu_length - 1) * period_ms * 1e-3
        return length, horizon_s / (length - 1), horizon_s

    def on_sample(self, stamp_us: int, receipt_us: int) -> bool:
        """A sample stamped ``stamp_us`` (the sender's clock) received at ``receipt_us``
        (boot clock): whether it will be fused (counted by fate)."""
        c = self.counters
        c.received += 1
        if self._last_receipt_us is not None:
            gap = receipt_us - self._last_receipt_us
            self._interval_us = gap if self._interval_us is None else (
                self._interval_us + INTERVAL_SMOOTHING * (gap - self._interval_us))
        self._last_receipt_us = receipt_us
        if not self.px4:
            corrected = self.jitter.correct_us(stamp_us, receipt_us)
            fusion_us = corrected - round(self.onboard.get("VISO_DELAY_MS") * 1000)
            return self._fused(receipt_us, fusion_us)
        sample_us, synced = self.timesync.sync_stamp_us(stamp_us, receipt_us)
        if synced:
            c.timesync_stamped += 1
        else:
            c.receipt_stamped += 1
        length, min_interval_s, horizon_s = self._buffer()
        period_us = self.onboard.get("EKF2_PREDICT_US")
        fusion_us = sample_us - round(self.onboard.get("EKF2_EV_DELAY") * 1000) - round(
            period_us / 2)
        if self._newest_us is not None and fusion_us < self._newest_us + min_interval_s * 1e6:
            c.too_fast += 1
            return False
        self._newest_us = fusion_us
        horizon_us = receipt_us - horizon_s * 1e6
        if horizon_us - fusion_us >= RING_MATCH_WINDOW_S * 1e6:
            c.too_old += 1
            return False
        span_us = None if self._interval_us is None else length * max(
            self._interval_us, min_interval_s * 1e6)
        if span_us is not None and fusion_us - horizon_us > span_us:
            c.too_new += 1
            return False
        return self._fused(receipt_us, fusion_us)

    def _fused(self, receipt_us: int, fusion_us: int) -> bool:
        self.counters.fused += 1
        self.counters.lag_sum_s += (receipt_us - fusion_us) * 1e-6
        return True

    def status(self) -> dict[str, str]:
        """Counters and TIMESYNC state for the double's diagnostics."""
        c, t = self.counters, self.timesync.sync.status()
        lag = c.mean_lag_s
        return {"ev_received": str(c.received), "ev_fused": str(c.fused),
                "ev_too_old": str(c.too_old), "ev_too_new": str(c.too_new),
                "ev_too_fast": str(c.too_fast),
                "ev_timesync_stamped": str(c.timesync_stamped),
                "ev_receipt_stamped": str(c.receipt_stamped),
                "ev_mean_lag_s": "unknown" if lag is None else f"{lag:.4f}",
                "ev_jitter_clamped": str(self.jitter.clamped),
                "timesync_converged": str(t.converged), "timesync_samples": str(t.samples),
                "timesync_replies": str(t.counters.replies),
                "timesync_answered": str(t.counters.requests_answered),
                "timesync_rtt_s": "unknown" if t.rtt_ns is None else f"{t.rtt_ns * 1e-9:.6f}"}
