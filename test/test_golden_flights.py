"""Today's simulated behaviour stays what it was when the golden flights were recorded
(test/golden_flights.py): every scenario × controller, positions to 1e-9 m."""

from __future__ import annotations

import json

import numpy as np
import pytest
from golden_flights import GOLDEN, fly_all

TOLERANCE_M = 1e-9


@pytest.mark.slow
def test_golden_flights_are_reproduced_to_a_nanometre():
    golden = np.load(GOLDEN)
    meta = json.loads(str(golden["__meta__"]))
    flown = fly_all()
    names = sorted(k for k in golden.files if k != "__meta__")
    assert sorted(flown) == names and len(names) == 84
    worst = {name: float(np.max(np.abs(flown[name] - golden[name]))) for name in names}
    bad = {name: err for name, err in worst.items() if not err <= TOLERANCE_M}
    assert not bad, f"moved beyond {TOLERANCE_M} m since {meta['commit'][:10]}: {bad}"
