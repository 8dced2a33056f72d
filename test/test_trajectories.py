"""Reference trajectories (:mod:`adaptive_smc.core.trajectories`): the analytic derivatives are
the derivatives (the feed-forward ẍ_r of Eq. (23) relies on them), one instant equals the same
instant of a whole track, and the paper's dip has its stated shape."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from adaptive_smc.core.trajectories import (
    AlongWall,
    HoldThenDip,
    Hover,
    Lissajous,
    PeriodicDip,
    Step,
    TakeoffLanding,
)

KINDS = [PeriodicDip(), Hover(), Step(), Lissajous(), TakeoffLanding(), AlongWall(),
         HoldThenDip(hold_s=5.0, transition_s=2.0, dip_s=40.0)]
"""(HoldThenDip's dip ends past the 30 s sampled: at its end the reference stops where it is,
velocity and acceleration jump to zero — by its definition, "hold the dip's last point".)"""
DT_S = 1e-4


@pytest.mark.parametrize("trajectory", KINDS, ids=lambda k: type(k).__name__)
def test_velocity_and_acceleration_are_the_derivatives(trajectory) -> None:
    t = np.arange(0.0, 30.0, DT_S)
    track = trajectory.sample(t)
    pairs = [(track.position_m, track.velocity_mps)]
    # HoldThenDip's acceleration steps at the start of the dip (the transition quintic ends
    # with none, the dip starts at its lowest point with A ω², 0.088 m/s² by default): its
    # velocity is checked, its acceleration not.
    if not isinstance(trajectory, HoldThenDip):
        pairs.append((track.velocity_mps, track.acceleration_mps2))
    for value, rate in pairs:
        central = (value[2:] - value[:-2]) / (2 * DT_S)
        # a quintic's jerk jumps at its ends: there the central difference is off by ≈ jerk·dt/2
        np.testing.assert_allclose(central, rate[1:-1], atol=2e-3)


@pytest.mark.parametrize("trajectory", KINDS, ids=lambda k: type(k).__name__)
@settings(max_examples=20, deadline=None)
@given(t_s=st.floats(0.0, 120.0))
def test_one_instant_is_that_instant_of_a_track(trajectory, t_s: float) -> None:
    one, track = trajectory.sample(np.array([t_s])), trajectory.sample(np.array([0.0, t_s, 1.0]))
    for name in ("position_m", "velocity_mps", "acceleration_mps2", "yaw_rad", "yaw_rate_radps"):
        assert np.array_equal(getattr(one, name)[0], getattr(track, name)[1]), name


def test_the_paper_dip_is_lowest_at_each_period_and_highest_between() -> None:
    dip = PeriodicDip(x_m=0.3, y_m=-0.2, z_low_m=0.25, z_high_m=1.25, period_s=15.0, yaw_rad=0.4)
    track = dip.sample(np.array([0.0, 7.5, 15.0, 30.0]))
    np.testing.assert_allclose(track.position_m[:, 2], [0.25, 1.25, 0.25, 0.25], atol=1e-12)
    np.testing.assert_allclose(track.position_m[:, :2], [[0.3, -0.2]] * 4)
    assert np.all(track.yaw_rad == 0.4) and np.all(track.yaw_rate_radps == 0.0)
    np.testing.assert_allclose(track.velocity_mps[:, 2], 0.0, atol=1e-12)  # turning points
