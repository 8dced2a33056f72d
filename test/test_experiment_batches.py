"""How ``experiment`` cuts its flights into batches for its worker processes."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from adaptive_smc.sim.experiment import _split


@given(st.lists(st.integers(), max_size=200), st.integers(min_value=1, max_value=16))
def test_split_keeps_every_flight_once_in_order_in_near_equal_runs(indices, workers):
    parts = _split(indices, workers)
    assert [i for part in parts for i in part] == indices
    assert len(parts) == max(1, min(workers, len(indices)))
    sizes = [len(part) for part in parts]
    assert max(sizes) - min(sizes) <= 1
    assert all(sizes) or indices == []


def test_the_papers_36_flights_fill_two_workers():
    assert [len(p) for p in _split(list(range(36)), 2)] == [18, 18]
