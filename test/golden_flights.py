"""Golden flights: today's simulated behaviour, frozen, for the speed issue's rewrite.

Every comparison scenario (:func:`adaptive_smc.sim.scenarios.scenarios`) flown by every
controller of the comparison that needs no training run (:func:`adaptive_smc.sim.controllers.
controllers`, the warm-started one is the cascaded ASMC with learned weights: its mechanism,
``initial_weights``, is flown here with seeded random weights instead), seed 0, for the first
:data:`DURATION_S` seconds (or the scenario's whole flight if shorter) — the three paper cases
are among them (``open-dip`` / ``wall-dip`` with ``smc`` and ``asmc-paper``). Stored: the
position of every odometry sample (world ENU [m]) in ``test/data/golden/flights.npz``, with
the commit it was recorded at. Flights that can share a batch fly in one (the rows of a batch
are independent: the batched flights equal the one-flight-per-call ones to 0 m).
``test/test_golden_flights.py`` re-flies them and requires 1e-9 m.

Record (only when today's behaviour is *meant* to change, and say why in the commit):
``.venv/bin/python test/golden_flights.py --record``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
from pathlib import Path

import numpy as np

from adaptive_smc.sim.batch import FlightSpec, simulate_batch
from adaptive_smc.sim.controllers import controllers
from adaptive_smc.sim.scenarios import scenarios

GOLDEN = Path(__file__).resolve().parent / "data" / "golden" / "flights.npz"
DURATION_S = 6.0
SEED = 0
WARM = "asmc-cascaded-warm"


def _flights() -> list[tuple[FlightSpec, float, np.ndarray | None]]:
    """(flight, duration [s], initial weights (N, 6) or None) of every golden flight."""
    out = []
    rng = np.random.default_rng(SEED)
    for sc_name, sc in scenarios().items():
        for ctrl_name, entry in controllers().items():
            spec = FlightSpec(name=f"{sc_name}/{ctrl_name}", case=sc_name, seed=SEED,
                              plant=sc.plant, controller=entry.params,
                              trajectory=sc.trajectory)
            weights = (0.05 * rng.normal(size=(entry.params.rbf.network().n_features, 6))
                       if ctrl_name == WARM else None)
            out.append((spec, min(DURATION_S, sc.duration_s), weights))
    return out


def _batch_key(spec: FlightSpec, duration_s: float, warm: bool) -> tuple:
    """What one :func:`simulate_batch` call must share (its ValueError list)."""
    p, c = spec.plant, spec.controller
    dropouts = ((p.sensor.dropout_rate_hz, p.sensor.dropout_mean_s, p.sensor.dropout_seed)
                if p.sensor.dropout_rate_hz > 0 else None)
    return (repr(c), p.physics_rate_hz, p.sensor.rate_hz, p.sensor.delay_s, dropouts,
            p.ground_effect.model, duration_s, warm)


def fly_all() -> dict[str, np.ndarray]:
    """Name → positions (n, 3) of every golden flight, flown now (batched where the flights
    share what a batch must share; rows of a batch are independent)."""
    groups: dict[tuple, list] = {}
    for spec, duration, weights in _flights():
        groups.setdefault(_batch_key(spec, duration, weights is not None), []).append(
            (spec, duration, weights))
    flown = {}
    for group in groups.values():
        specs = [spec for spec, _, _ in group]
        weights = (np.stack([w for _, _, w in group]) if group[0][2] is not None else None)
        for record in simulate_batch(specs, group[0][1], initial_weights=weights).records:
            flown[record.name] = record.series["position_m"]
    return flown


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record", action="store_true", help="(re)write the golden file")
    args = parser.parse_args()
    if not args.record:
        parser.error("nothing to do: pass --record to (re)write " + str(GOLDEN))
    flown = fly_all()
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                            cwd=GOLDEN.parent).stdout.strip()
    meta = json.dumps({"commit": commit, "duration_s": DURATION_S, "seed": SEED})
    np.savez_compressed(GOLDEN, __meta__=np.array(meta), **flown)
    print(f"{len(flown)} golden flights written to {GOLDEN} (commit {commit[:10]})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
