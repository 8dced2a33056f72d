"""SET_ATTITUDE_TARGET contents and the cmd/attitude + cmd/wrench pairing (pure, no sockets)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from adaptive_smc.mavlink.bridge.setpoint import (
    RATES_IGNORE,
    CommandError,
    CommandPairer,
    attitude_target,
    body_rate_target,
)
from adaptive_smc.mavlink.thrust_model import ThrottleCounter, ThrustModel

MODEL = ThrustModel(hover_throttle=0.436, max_thrust_n=18.0)


def _yaw_ned(q) -> float:
    w, x, y, z = q
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


@pytest.mark.parametrize("yaw_enu,yaw_ned", [(0.0, math.pi / 2), (math.pi / 2, 0.0),
                                             (math.pi, -math.pi / 2), (-math.pi / 2, math.pi)])
def test_yaw_ned_is_half_pi_minus_yaw_enu(yaw_enu: float, yaw_ned: float):
    q = (math.cos(yaw_enu / 2), 0.0, 0.0, math.sin(yaw_enu / 2))
    target = attitude_target(q, 7.848, ThrottleCounter(MODEL))
    assert math.remainder(_yaw_ned(target.q_wxyz) - yaw_ned, 2 * math.pi) == pytest.approx(0.0,
                                                                                           abs=1e-12)
    assert target.type_mask == RATES_IGNORE and target.throttle == pytest.approx(0.436)


@given(st.lists(st.floats(-1e3, 1e3), min_size=4, max_size=4).filter(
    lambda q: np.linalg.norm(q) > 1e-3))
def test_any_nonzero_quaternion_goes_out_as_a_unit_one(q):
    target = attitude_target(q, 5.0, ThrottleCounter(MODEL))
    assert np.linalg.norm(target.q_wxyz) == pytest.approx(1.0, abs=1e-12)
    assert np.linalg.norm(np.asarray(target.q_wxyz, dtype=np.float32)) == pytest.approx(1.0,
                                                                                         abs=1e-6)


def test_refused_commands_and_counted_clipping():
    counter = ThrottleCounter(MODEL)
    with pytest.raises(CommandError):
        attitude_target((0.0, 0.0, 0.0, 0.0), 5.0, counter)
    with pytest.raises(CommandError):
        attitude_target((1.0, 0.0, 0.0, 0.0), math.inf, counter)
    with pytest.raises(CommandError):
        body_rate_target((0.0, math.nan, 0.0), 5.0, counter)
    assert attitude_target((1, 0, 0, 0), -3.0, counter).throttle == 0.0
    assert attitude_target((1, 0, 0, 0), 40.0, counter).throttle == 1.0
    assert (counter.clipped_low, counter.clipped_high) == (1, 1)
    rates = body_rate_target((0.1, 0.2, 0.3), 5.0, counter)
    assert rates.body_rates_frd_radps == pytest.approx((0.1, -0.2, -0.3))  # FLU → FRD


def test_pairing_in_either_order_and_the_counters():
    p = CommandPairer()
    assert p.add_attitude(10, (1, 0, 0, 0)) is None
    pair = p.add_thrust(10, 7.0)
    assert (pair.stamp_ns, pair.thrust_n) == (10, 7.0)
    assert p.add_thrust(20, 8.0) is None
    assert p.add_attitude(20, (0, 1, 0, 0)).q_enu_flu_wxyz == (0, 1, 0, 0)
    assert p.add_attitude(15, (1, 0, 0, 0)) is None and p.late == 1  # older than the last pair
    assert p.add_attitude(30, (1, 0, 0, 0)) is None
    assert p.add_thrust(40, 8.0) is None and p.unpaired == 1  # 30 never gets its thrust
    assert p.add_attitude(40, (1, 0, 0, 0)).stamp_ns == 40


@given(st.lists(st.tuples(st.sampled_from(["attitude", "thrust"]), st.integers(1, 30)),
                max_size=60))
def test_pairs_have_one_stamp_and_increase(events):
    p = CommandPairer()
    stamps = []
    for kind, stamp in events:
        pair = (p.add_attitude(stamp, (1, 0, 0, 0)) if kind == "attitude"
                else p.add_thrust(stamp, 1.0))
        if pair is not None:
            stamps.append(pair.stamp_ns)
    assert stamps == sorted(set(stamps))
