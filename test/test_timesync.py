"""TIMESYNC (adaptive_smc.mavlink.timesync) on simulated clocks: offset, drift, jitter,
outliers, a peer's reboot; ArduPilot's jitter correction. No sockets here (the wire:
test_mavlink_timesync.py)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from adaptive_smc.mavlink.timesync import (
    NS_PER_S,
    JitterCorrection,
    OffsetFilter,
    Timesync,
    TimesyncParams,
)

MS = 1_000_000


class Peer:
    """A remote clock ``offset_ns + (1 + drift) t`` answering requests after a one-way delay."""

    def __init__(self, offset_ns: int, drift: float = 0.0) -> None:
        self.offset_ns = offset_ns
        self.drift = drift

    def clock(self, t_ns: int) -> int:
        return self.offset_ns + round((1.0 + self.drift) * t_ns)


def exchange(sync: Timesync, peer: Peer, t_ns: int, out_ns: int, back_ns: int) -> str:
    """One request at local (= true) time ``t_ns``, answered by ``peer`` after ``out_ns``,
    reply back after ``back_ns``; the verdict on the reply."""
    _, ts1 = sync.request(t_ns)
    tc1 = peer.clock(t_ns + out_ns)
    return sync.on_reply(tc1, ts1, t_ns + out_ns + back_ns)


def run(sync: Timesync, peer: Peer, n: int, rng: np.random.Generator, start_ns: int = 0,
        period_ns: int = 100 * MS, jitter_ns: float = 0.3 * MS,
        outlier_every: int = 0) -> list[str]:
    """``n`` exchanges at ``period_ns``; one-way delays 0.2 ms + exponential(jitter); every
    ``outlier_every``-th reply takes 50 ms (a scheduling hiccup)."""
    verdicts = []
    for k in range(n):
        out, back = 200_000 + rng.exponential(jitter_ns, 2)
        if outlier_every and k % outlier_every == outlier_every - 1:
            back += 50 * MS
        verdicts.append(exchange(sync, peer, start_ns + k * period_ns, int(out), int(back)))
    return verdicts


def true_offset(peer: Peer, t_ns: int) -> int:
    """local − remote at true time ``t_ns``."""
    return t_ns - peer.clock(t_ns)


def test_converges_after_the_window_to_the_true_offset_with_jitter_statistics():
    rng = np.random.default_rng(1)
    peer = Peer(offset_ns=-1_765_000_000_000_000_000)  # our clock: the epoch; theirs: boot
    sync = Timesync(TimesyncParams(convergence_samples=500))
    run(sync, peer, 499, rng)
    assert not sync.converged and sync.to_local_ns(0) is None  # PX4: receipt time until then
    run(sync, peer, 1, rng, start_ns=499 * 100 * MS)
    assert sync.converged
    error = sync.status().offset_ns - true_offset(peer, 500 * 100 * MS)
    assert abs(error) < 0.2 * MS
    status = sync.status()
    # offset samples jitter by half the difference of two exponential(0.3 ms) delays
    assert 0.1 * MS < status.residual_std_ns < 0.4 * MS
    assert abs(status.residual_mean_ns) < 0.1 * MS
    assert 0.4 * MS < status.rtt_mean_ns < 1.2 * MS
    remote = peer.clock(60 * NS_PER_S)
    assert abs(sync.to_local_ns(remote) - 60 * NS_PER_S) < 0.3 * MS
    assert sync.to_remote_ns(sync.to_local_ns(remote)) == remote


def test_high_rtt_samples_are_rejected_and_do_not_move_the_estimate():
    rng = np.random.default_rng(2)
    peer = Peer(offset_ns=5 * NS_PER_S)
    sync = Timesync(TimesyncParams(convergence_samples=200))
    verdicts = run(sync, peer, 600, rng, outlier_every=7)
    assert verdicts.count("rtt") == 600 // 7 == sync.counters.rejected_rtt
    assert sync.converged and sync.counters.accepted == 600 - 600 // 7
    assert abs(sync.status().offset_ns - true_offset(peer, 600 * 100 * MS)) < 0.2 * MS


def test_clock_drift_is_tracked_by_the_skew_term():
    rng = np.random.default_rng(3)
    peer = Peer(offset_ns=123 * MS, drift=50e-6)  # 50 ppm: 5 µs per 100 ms sample
    sync = Timesync()
    run(sync, peer, 3000, rng)  # 5 min
    status = sync.status()
    assert status.converged
    assert abs(status.offset_ns - true_offset(peer, 2999 * 100 * MS)) < 0.3 * MS
    assert status.skew_ns_per_sample == pytest.approx(-5_000, rel=0.3)


def test_a_reboot_of_the_peer_resets_the_filter_after_consecutive_outliers_then_reconverges():
    rng = np.random.default_rng(4)
    peer = Peer(offset_ns=-40 * NS_PER_S)
    params = TimesyncParams(convergence_samples=100)
    sync = Timesync(params)
    run(sync, peer, 150, rng)
    assert sync.converged
    peer.offset_ns = -150 * 100 * MS  # the peer rebooted: its clock restarts near 0 at t = 15 s
    verdicts = run(sync, peer, 11, rng, start_ns=150 * 100 * MS)
    assert verdicts == ["deviation"] * 10 + ["reset"]  # PX4: more than 10 in a row reset
    assert not sync.converged and sync.counters.resets == 1
    run(sync, peer, 100, rng, start_ns=161 * 100 * MS)
    assert sync.converged
    assert abs(sync.status().offset_ns - true_offset(peer, 261 * 100 * MS)) < 0.3 * MS


def test_a_single_outlier_after_convergence_is_ignored_not_a_reset():
    rng = np.random.default_rng(5)
    peer = Peer(offset_ns=7 * NS_PER_S)
    sync = Timesync(TimesyncParams(convergence_samples=50))
    run(sync, peer, 60, rng)
    before = sync.status().offset_ns
    peer.offset_ns += NS_PER_S
    assert exchange(sync, peer, 60 * 100 * MS, 200_000, 200_000) == "deviation"
    peer.offset_ns -= NS_PER_S
    run(sync, peer, 5, rng, start_ns=61 * 100 * MS)
    assert sync.counters.resets == 0 and sync.converged
    assert abs(sync.status().offset_ns - before) < 0.2 * MS


def test_requests_answered_with_the_receipt_time_and_foreign_replies_ignored():
    sync = Timesync(id_tag=1)
    assert sync.answer(ts1=42, receipt_ns=1_000) == (1_000, 42)
    tc1, ts1 = sync.request(5_000)
    assert (tc1, ts1) == (0, 5_001)  # our tag in the low digits (ArduPilot: its system id)
    assert sync.on_reply(tc1=9_000, ts1=4_999, receipt_ns=6_000) == "unmatched"
    assert sync.on_reply(tc1=9_000, ts1=5_001, receipt_ns=6_000) == "accepted"
    assert sync.on_reply(tc1=9_000, ts1=5_001, receipt_ns=6_000) == "unmatched"  # answered
    assert sync.status().offset_ns == 5_500 - 9_000
    assert sync.counters.requests_answered == 1 and sync.counters.replies_unmatched == 2


@settings(max_examples=40, deadline=None)
@given(offset_s=st.floats(-2e9, 2e9), drift_ppm=st.floats(-100.0, 100.0),
       jitter_ms=st.floats(0.0, 2.0), seed=st.integers(0, 2**32 - 1))
def test_any_offset_drift_and_jitter_converges_within_the_jitter(offset_s: float,
                                                                 drift_ppm: float,
                                                                 jitter_ms: float, seed: int):
    rng = np.random.default_rng(seed)
    peer = Peer(offset_ns=round(offset_s * NS_PER_S), drift=drift_ppm * 1e-6)
    sync = Timesync(TimesyncParams(convergence_samples=300))
    run(sync, peer, 400, rng, jitter_ns=jitter_ms * MS)
    assert sync.converged
    error = sync.status().offset_ns - true_offset(peer, 399 * 100 * MS)
    assert abs(error) < 0.2 * MS + jitter_ms * MS


def test_the_gain_schedule_runs_from_initial_to_final():
    f = OffsetFilter(TimesyncParams(convergence_samples=10))
    gains = []
    for _ in range(12):
        gains.append(f._gains())
        f.add(0, 1_000)
    assert gains[0] == pytest.approx((0.05, 0.05))
    assert all(a >= b for (a, _), (b, _) in itertools.pairwise(gains))
    assert gains[-1] == pytest.approx((0.003, 0.003))


def test_ardupilot_jitter_correction_finds_the_least_lag_and_clamps_old_stamps():
    rng = np.random.default_rng(6)
    jc = JitterCorrection()
    offboard0 = 1_765_000_000_000_000  # epoch µs; the autopilot's clock starts at boot
    lags = 2_000 + rng.exponential(3_000, 300).astype(int)  # transport 2 ms + jitter
    estimates = [jc.correct_us(offboard0 + k * 20_000, 10_000_000 + k * 20_000 + lag)
                 for k, lag in enumerate(lags)]
    truth = np.array([10_000_000 + k * 20_000 for k in range(300)])
    # after the first window the least lag (≈ 2 ms) is the assumed transport time
    late = np.array(estimates[150:]) - truth[150:]
    assert np.all(late >= 2_000) and np.all(late <= lags[:150].min() + 50)
    assert jc.clamped == 0
    # the sender's clock steps back by 2 s (a restarted sender): stamps look 2 s old, clamped
    # to 500 ms until the window re-bases on the new minimum
    k0 = 300
    clamped = [jc.correct_us(offboard0 - 2_000_000 + k * 20_000,
                             10_000_000 + k * 20_000 + 2_000) for k in range(k0, k0 + 200)]
    assert jc.clamped >= 1
    local = np.array([10_000_000 + k * 20_000 + 2_000 for k in range(k0, k0 + 200)])
    assert np.all(local - np.array(clamped) <= 500_000)
    assert local[-1] - clamped[-1] < 500_000  # re-based: no longer at the clamp
