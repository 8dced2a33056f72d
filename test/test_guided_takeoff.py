"""ArduCopter's GUIDED take-off before position targets (``bridge.guided_takeoff``): pure logic."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from adaptive_smc.mavlink.bridge.guided_takeoff import REACHED_FRACTION, GuidedTakeoff


def test_command_is_due_at_once_and_again_after_a_refusal_only():
    t = GuidedTakeoff(1.0, 0.2, started_s=10.0, retry_s=1.0)
    assert not t.command_due(9.9) and t.command_due(10.0)
    t.answered(False, "take-off to 1 m: TEMPORARILY_REJECTED (result 1)", 10.1)
    assert not t.command_due(10.5) and t.command_due(11.1)
    t.answered(True, "take-off to 1 m: ACCEPTED", 11.2)
    assert not t.command_due(20.0)


def test_targets_wait_until_ninety_percent_of_the_height_above_the_start():
    t = GuidedTakeoff(1.0, 0.2, started_s=0.0)
    assert t.withholds_targets(None, 1.0)
    assert t.withholds_targets(0.2 + 0.89, 2.0)
    assert not t.withholds_targets(0.2 + 0.9, 2.1)
    assert t.done and t.reason.startswith("take-off reached 0.90 m")
    assert not t.withholds_targets(0.0, 2.2)  # done for good: a dip later is not a take-off


def test_a_take_off_that_never_gets_up_gives_the_targets_back_and_says_why():
    t = GuidedTakeoff(1.0, 0.0, started_s=0.0, timeout_s=15.0)
    t.answered(False, "take-off to 1 m: DENIED (result 2)", 0.1)
    assert t.withholds_targets(0.05, 14.9)
    assert not t.withholds_targets(0.05, 15.0)
    assert "not reached in 15 s (take-off to 1 m: DENIED (result 2))" in t.reason


@given(height=st.floats(0.1, 20.0), start=st.floats(-5.0, 5.0),
       climb=st.lists(st.floats(-1.0, 25.0), min_size=1, max_size=30))
def test_never_withholds_once_done_and_done_exactly_when_up_or_timed_out(height, start, climb):
    t = GuidedTakeoff(height, start, started_s=0.0, timeout_s=10.0)
    done_seen = False
    for k, up in enumerate(climb):
        now = 0.5 * k
        withheld = t.withholds_targets(start + up, now)
        reached = (start + up) - start >= REACHED_FRACTION * height
        if done_seen:
            assert not withheld
        else:
            assert withheld == (not reached and now < 10.0)
        done_seen |= not withheld
