"""MAVLink TIMESYNC (message 111): answering requests and estimating a peer's clock offset.

The protocol (https://mavlink.io/en/services/timesync.html): a *request* carries ``tc1 = 0`` and
``ts1`` = the requester's clock [ns]; the peer answers with ``tc1`` = its own clock at receipt
[ns] and ``ts1`` echoed. From a reply arriving at local time ``t`` the requester gets

* round-trip time ``rtt = t − ts1`` and
* offset sample ``(ts1 + t) / 2 − tc1`` = local − remote, assuming equal delays both ways.

MAVLink 2 adds ``target_system`` / ``target_component``; replies name the requester.

How the autopilots do it (read, not copied):

* PX4 answers every request with its boot clock (``hrt_absolute_time()`` × 1000) and sends its
  own requests as the ``TIMESYNC`` stream (10 Hz on onboard links)
  (``src/modules/mavlink/mavlink_timesync.cpp`` ``handle_message``,
  ``src/modules/mavlink/streams/TIMESYNC.hpp``, ``src/modules/mavlink/mavlink_main.cpp``
  ``configure_streams_to_default``). Its filter (``src/lib/timesync/Timesync.cpp``,
  ``Timesync.hpp``): a double exponential smoother of the offset (level and per-sample skew),
  gains scheduled along a sigmoid from 0.05 to 0.003 over the first 500 accepted samples, which
  is also its convergence criterion; samples with RTT ≥ 10 ms are ignored; once converged, a
  sample more than 100 ms off the estimate is ignored and more than 10 of those in a row reset
  the filter (a time jump of the peer). ``sync_stamp`` maps a peer time stamp by the offset only
  when converged and returns the receipt time otherwise.
* ArduPilot answers with its receive time in µs since boot × 1000 and sends a request every
  10 s, only to log the RTT (``libraries/GCS_MAVLink/GCS_Common.cpp`` ``handle_timesync``,
  ``send_timesync``, ``timesync_timestamp_ns`` — the request's ``ts1`` carries its system id in
  the low digits so that it takes only replies to its own requests); it does *not* use an offset
  for incoming time stamps, which go through ``JitterCorrection`` instead
  (``libraries/AP_RTC/JitterCorrection.cpp``; :class:`JitterCorrection` here).

:class:`OffsetFilter` follows PX4's filter with the constants as parameters
(:class:`TimesyncParams`, defaults = PX4's) and adds residual statistics for diagnostics: the
standard deviation of ``sample − prediction`` over the last ``residual_window`` accepted
samples (the jitter left after filtering, mostly half the RTT asymmetry). :class:`Timesync`
is one side of the protocol: it answers requests, makes requests and keeps their ``ts1`` (like
ArduPilot, only replies to our own recent requests are taken), and maps stamps between the
two clocks. Everything is in integer nanoseconds; no ROS, no pymavlink.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

NS_PER_S = 1_000_000_000
TIMESYNC_MSG_ID = 111


@dataclass(frozen=True)
class TimesyncParams:
    """The filter's constants (defaults: PX4 ``src/lib/timesync/Timesync.hpp``).

    Attributes:
        max_rtt_s: samples with a round-trip time at or above this are not used [s] (10 ms).
        max_deviation_s: once converged, samples this far from the estimate are outliers [s]
            (100 ms).
        max_consecutive_deviations: more outliers than this in a row reset the filter (10).
        convergence_samples: accepted samples until converged; also the length of the gain
            schedule (500).
        alpha_initial, alpha_final: offset smoothing gain, start and end of the schedule.
        beta_initial, beta_final: skew smoothing gain, start and end of the schedule.
        residual_window: accepted samples in the residual (jitter) statistics.
        pending_requests: our own requests remembered for matching replies.
    """

    max_rtt_s: float = 0.010
    max_deviation_s: float = 0.100
    max_consecutive_deviations: int = 10
    convergence_samples: int = 500
    alpha_initial: float = 0.05
    alpha_final: float = 0.003
    beta_initial: float = 0.05
    beta_final: float = 0.003
    residual_window: int = 100
    pending_requests: int = 16


@dataclass
class TimesyncCounters:
    """What happened to the replies (and requests) so far."""

    requests_answered: int = 0
    requests_sent: int = 0
    replies: int = 0
    replies_unmatched: int = 0
    accepted: int = 0
    rejected_rtt: int = 0
    rejected_deviation: int = 0
    resets: int = 0


@dataclass(frozen=True)
class TimesyncStatus:
    """A snapshot for diagnostics. Offsets: local − remote [ns]; None before a sample."""

    converged: bool
    offset_ns: int | None
    skew_ns_per_sample: float
    rtt_ns: int | None
    rtt_mean_ns: float | None
    residual_std_ns: float | None
    residual_mean_ns: float | None
    samples: int
    counters: TimesyncCounters


class OffsetFilter:
    """PX4's offset filter (module docstring) with RTT gating, convergence, reset on a
    persistent jump and residual statistics."""

    def __init__(self, params: TimesyncParams | None = None) -> None:
        self.params = params or TimesyncParams()
        self.counters = TimesyncCounters()
        self._residuals: deque[float] = deque(maxlen=self.params.residual_window)
        self._rtts: deque[int] = deque(maxlen=self.params.residual_window)
        self.last_rtt_ns: int | None = None
        self.reset()

    def reset(self) -> None:
        """Forget the estimate (counted in ``resets`` when called on a jump)."""
        self._sequence = 0
        self._offset_ns = 0.0
        self._skew_ns = 0.0
        self._deviations = 0
        self._residuals.clear()
        self._rtts.clear()

    @property
    def converged(self) -> bool:
        """``convergence_samples`` accepted since the last reset (PX4 ``sync_converged``)."""
        return self._sequence >= self.params.convergence_samples

    @property
    def samples(self) -> int:
        """Accepted samples since the last reset."""
        return self._sequence

    @property
    def offset_ns(self) -> int | None:
        """The filtered offset local − remote [ns] (None before the first sample)."""
        return None if self._sequence == 0 else round(self._offset_ns)

    def _gains(self) -> tuple[float, float]:
        """PX4's sigmoid schedule from the initial to the final gains."""
        p = self.params
        if self.converged:
            return p.alpha_final, p.beta_final
        progress = self._sequence / p.convergence_samples
        w = 1.0 - math.exp(0.5 * (1.0 - 1.0 / (1.0 - progress)))
        return (w * p.alpha_final + (1.0 - w) * p.alpha_initial,
                w * p.beta_final + (1.0 - w) * p.beta_initial)

    def add(self, offset_ns: int, rtt_ns: int) -> str:
        """One sample (local − remote [ns] and its RTT [ns]); what became of it: ``accepted``,
        ``rtt`` (too slow), ``deviation`` (an outlier) or ``reset`` (the outlier that reset)."""
        p = self.params
        self.last_rtt_ns = rtt_ns
        if rtt_ns < 0 or rtt_ns >= p.max_rtt_s * NS_PER_S:
            self.counters.rejected_rtt += 1
            return "rtt"
        predicted = self._offset_ns + self._skew_ns
        if self.converged and abs(offset_ns - self._offset_ns) > p.max_deviation_s * NS_PER_S:
            self._deviations += 1
            self.counters.rejected_deviation += 1
            if self._deviations > p.max_consecutive_deviations:
                self.counters.resets += 1
                self.reset()
                return "reset"
            return "deviation"
        alpha, beta = self._gains()
        if self._sequence == 0:
            self._offset_ns = float(offset_ns)
        else:
            self._residuals.append(offset_ns - predicted)
            previous = self._offset_ns
            self._offset_ns = alpha * offset_ns + (1.0 - alpha) * predicted
            self._skew_ns = beta * (self._offset_ns - previous) + (1.0 - beta) * self._skew_ns
        self._rtts.append(rtt_ns)
        self._sequence += 1
        self._deviations = 0
        self.counters.accepted += 1
        return "accepted"

    def status(self) -> TimesyncStatus:
        """A snapshot (:class:`TimesyncStatus`)."""
        residuals = list(self._residuals)
        mean = math.fsum(residuals) / len(residuals) if residuals else None
        std = (math.sqrt(math.fsum((r - mean) ** 2 for r in residuals) / len(residuals))
               if residuals else None)
        rtts = list(self._rtts)
        return TimesyncStatus(converged=self.converged, offset_ns=self.offset_ns,
                              skew_ns_per_sample=self._skew_ns, rtt_ns=self.last_rtt_ns,
                              rtt_mean_ns=sum(rtts) / len(rtts) if rtts else None,
                              residual_std_ns=std, residual_mean_ns=mean,
                              samples=self._sequence, counters=self.counters)


class Timesync:
    """One side of TIMESYNC on the clock ``local_ns`` reads (module docstring).

    Args:
        params: the filter's constants.
        id_tag: added to the ``ts1`` of our requests (ArduPilot adds its system id): tells our
            requests from a neighbour's that asked at the same nanosecond.
    """

    def __init__(self, params: TimesyncParams | None = None, id_tag: int = 0) -> None:
        self.filter = OffsetFilter(params)
        self._id_tag = id_tag
        self._pending: deque[int] = deque(maxlen=self.filter.params.pending_requests)

    @property
    def counters(self) -> TimesyncCounters:
        """The counters (shared with the filter)."""
        return self.filter.counters

    def request(self, local_ns: int) -> tuple[int, int]:
        """(tc1, ts1) of a request sent at ``local_ns``; remembered for its reply."""
        ts1 = local_ns + self._id_tag
        self._pending.append(ts1)
        self.counters.requests_sent += 1
        return 0, ts1

    def answer(self, ts1: int, receipt_ns: int) -> tuple[int, int]:
        """(tc1, ts1) answering a request with ``ts1``, received at ``receipt_ns``."""
        self.counters.requests_answered += 1
        return receipt_ns, ts1

    def on_reply(self, tc1: int, ts1: int, receipt_ns: int) -> str:
        """A reply received at ``receipt_ns``: ``unmatched`` (not to one of our pending
        requests) or the filter's verdict (:meth:`OffsetFilter.add`)."""
        self.counters.replies += 1
        if ts1 not in self._pending:
            self.counters.replies_unmatched += 1
            return "unmatched"
        self._pending.remove(ts1)
        sent_ns = ts1 - self._id_tag
        offset_ns = (sent_ns + receipt_ns) // 2 - tc1
        return self.filter.add(offset_ns, receipt_ns - sent_ns)

    @property
    def converged(self) -> bool:
        """Whether stamps may be mapped (:attr:`OffsetFilter.converged`)."""
        return self.filter.converged

    def to_local_ns(self, remote_ns: int) -> int | None:
        """A peer's time stamp on our clock [ns]; None until converged."""
        offset = self.filter.offset_ns
        return remote_ns + offset if self.converged and offset is not None else None

    def to_remote_ns(self, local_ns: int) -> int | None:
        """Our time stamp on the peer's clock [ns]; None until converged."""
        offset = self.filter.offset_ns
        return local_ns - offset if self.converged and offset is not None else None

    def status(self) -> TimesyncStatus:
        """The filter's snapshot."""
        return self.filter.status()


class JitterCorrection:
    """ArduPilot's correction of an offboard time stamp into local time
    (``libraries/AP_RTC/JitterCorrection.cpp``, used by ``GCS_MAVLINK::
    correct_offboard_timestamp_usec_to_ms`` for ODOMETRY, VISION_POSITION_ESTIMATE,
    ATT_POS_MOCAP in ``libraries/GCS_MAVLink/GCS_Common.cpp``).

    No TIMESYNC: the link offset ``receipt − stamp`` is taken as its smallest value seen (a
    sample cannot come from the future), re-based every ``convergence_loops`` samples to the
    window's minimum (follows drift), and a stamp older than ``max_lag_s`` is clamped to that
    lag. Defaults: ArduPilot's 500 ms and 100 samples (``JitterCorrection.h``). Times in µs, as
    there.
    """

    def __init__(self, max_lag_s: float = 0.5, convergence_loops: int = 100) -> None:
        self.max_lag_us = round(max_lag_s * 1e6)
        self.convergence_loops = convergence_loops
        self.link_offset_us: int | None = None
        self._window_min_us: int | None = None
        self._count = 0
        self.clamped = 0
        """Samples clamped to ``max_lag_s`` (they looked older than that)."""

    def correct_us(self, offboard_us: int, local_us: int) -> int:
        """The local time [µs] at which the sample stamped ``offboard_us`` was taken."""
        diff = local_us - offboard_us
        if self.link_offset_us is None or diff < self.link_offset_us:
            self.link_offset_us = diff
        estimate = offboard_us + self.link_offset_us
        if estimate + self.max_lag_us < local_us:
            self.clamped += 1
            estimate = local_us - self.max_lag_us
            self.link_offset_us = estimate - offboard_us
        self._window_min_us = diff if self._count == 0 else min(self._window_min_us, diff)
        self._count += 1
        if self._count == self.convergence_loops:
            self.link_offset_us = self._window_min_us
            self._count = 0
        return estimate
