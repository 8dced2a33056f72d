"""Compare candidate adaptation laws on the figures of the adaptation-quality issue.

Every candidate is the shipped case-3 controller (``config/case3_wall_adaptive.yaml``) in the
``cascaded`` formulation (and, for the constant-disturbance check, ``paper`` too) with its
``adaptation`` / ``rbf`` changed as the candidate says. Printed per candidate (mean over
``--flights`` seeds 0…n−1 of the comparison's scenarios, the same flights every candidate):

* Lemma-2 setting (quiet hover, constant force and moments — ``paper``: the force along z only,
  as in ``test_adaptation.py`` — 60 s): steady-state mean |e| over the last 10 s, worst axis
  [mm], per formulation;
* mass ×0.8 / ×1.2 (``mass-0.8``, ``mass-1.2``): z 1-norm [mm], and the PID's in the same run;
* near the wall (``wall-dip`` vs ``open-dip`` and the non-adaptive ``smc`` on ``wall-dip``):
  x / y 1-norm [mm], reduction vs the non-adaptive ``smc`` near the wall (case 2), ratio to
  the non-adaptive ``smc`` in open space (case 1);
* the estimate's Pearson correlation with the true disturbance on ``wall-dip``, x / y / z;
* failed flights of the candidate (crash, divergence) per scenario, over all of the above
  (``--robustness``: over every comparison scenario).

Usage: ``python scripts/adaptation_study.py [--flights 6] [--candidates a,b,...]``
(``--list`` prints the candidates; names contain no comma). Flights run on a local process pool.
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np

from adaptive_smc.core.aerodynamics.ground_effect import GroundEffectParams
from adaptive_smc.core.aerodynamics.turbulence import TurbulenceParams
from adaptive_smc.core.controllers.asmc import ControllerParams
from adaptive_smc.core.metrics import disturbance_tracking, flight_failed, tracking_error_1norm
from adaptive_smc.core.plant.sensors import SensorParams
from adaptive_smc.core.plant.simulator import PlantParams
from adaptive_smc.core.trajectories import Hover
from adaptive_smc.sim.batch import FlightSpec, simulate_batch
from adaptive_smc.sim.controllers import controllers
from adaptive_smc.sim.scenarios import scenarios

SCENARIOS = ("wall-dip", "mass-0.8", "mass-1.2")
"""Scenarios of the accuracy columns; with ``--robustness`` every comparison scenario is
flown too and the failed flights are counted over all of them."""
QUIET = PlantParams(ground_effect=GroundEffectParams(model="none"),
                    turbulence=TurbulenceParams(enabled=False),
                    sensor=SensorParams(position_noise_m=0.0, attitude_noise_rad=0.0,
                                        gyro_noise_radps=0.0),
                    drag_nspm=(0.0, 0.0, 0.0), initial_position_m=(0.0, 0.0, 1.0),
                    constant_force_world_n=(0.3, -0.2, 1.0),
                    constant_torque_body_nm=(0.01, -0.01, 0.005))
LEMMA2_S = 60.0


def _adapt(base: ControllerParams, **changes) -> ControllerParams:
    return replace(base, adaptation=replace(base.adaptation, **changes))


def candidates() -> dict[str, ControllerParams]:
    """Name → cascaded controller parameters: the law before the adaptation-quality issue
    (σ-modification 0.05, no bias neuron) and the candidates, each a change of it."""
    shipped = controllers()["asmc-cascaded"].params
    base = replace(_adapt(shipped, leakage="sigma", sigma_modification=0.05,
                          rate=(6.0, 6.0, 6.0, 10.0, 10.0, 2.0), bias_rate=(0.0,) * 6,
                          prediction_weight=(0.0,) * 6), rbf=replace(shipped.rbf, bias=False))

    def biased(rates: tuple[float, ...], sigma_e: float) -> ControllerParams:
        return replace(_adapt(base, leakage="e_modification", sigma_modification=sigma_e,
                              bias_rate=rates), rbf=replace(base.rbf, bias=True))

    table = {"sigma 0.05 (before)": base,
             "switching-sigma": _adapt(base, leakage="switching_sigma")}
    for sigma_e in (0.05, 0.1, 0.25, 0.3, 0.35, 0.5):
        table[f"e-mod {sigma_e:g}"] = _adapt(base, leakage="e_modification",
                                             sigma_modification=sigma_e)
        table[f"e-mod {sigma_e:g} + bias z 6"] = biased((0.0, 0.0, 6.0, 0.0, 0.0, 0.0), sigma_e)
    for sigma in (0.05, 0.1, 0.2):
        table[f"layer-sigma {sigma:g} + bias z 6"] = replace(
            biased((0.0, 0.0, 6.0, 0.0, 0.0, 0.0), sigma),
            adaptation=replace(biased((0.0, 0.0, 6.0, 0.0, 0.0, 0.0), sigma).adaptation,
                               leakage="layer_sigma"))
    table["sigma 0.05 + bias z 6"] = replace(_adapt(base, bias_rate=(0.0, 0.0, 6.0, 0.0, 0.0,
                                                                     0.0)),
                                             rbf=replace(base.rbf, bias=True))
    table["shipped (case 3 file)"] = shipped

    def composite(kappa: float, radps: float, order: int, rate: float = 6.0,
                  bias_xy: float = 6.0) -> ControllerParams:
        return _adapt(shipped, prediction_weight=(kappa,) * 3 + (0.0,) * 3,
                      prediction_filter_radps=radps, prediction_filter_order=order,
                      rate=(rate,) * 3 + shipped.adaptation.rate[3:],
                      bias_rate=(bias_xy, bias_xy) + shipped.adaptation.bias_rate[2:])

    for kappa, radps, order, rate, bias_xy in (
            (1.0, 5.0, 1, 6.0, 0.0), (10.0, 20.0, 1, 6.0, 6.0), (10.0, 20.0, 2, 6.0, 6.0),
            (10.0, 30.0, 2, 6.0, 6.0), (10.0, 30.0, 3, 6.0, 0.0), (10.0, 30.0, 3, 6.0, 6.0),
            (5.0, 30.0, 3, 12.0, 6.0), (5.0, 40.0, 3, 12.0, 6.0), (2.5, 35.0, 3, 24.0, 6.0),
            (10.0, 40.0, 4, 6.0, 6.0), (1.25, 30.0, 3, 48.0, 3.0), (1.25, 30.0, 3, 48.0, 6.0),
            (1.0, 30.0, 3, 64.0, 3.0), (1.5, 40.0, 4, 40.0, 3.0)):
        name = f"composite {kappa:g} s W{order} {radps:g} rad/s gamma {rate:g}"
        table[name + (f" + bias x/y {bias_xy:g}" if bias_xy else "")] = composite(
            kappa, radps, order, rate, bias_xy)
    return table


def _fly(job: tuple[str, str, ControllerParams | object, int, PlantParams, object, float]):
    name, scenario, params, seed, plant, trajectory, duration = job
    spec = FlightSpec(f"{name}/{scenario}/{seed}", scenario, seed, plant, params, trajectory)
    record = simulate_batch([spec], duration).records[0]
    norms = tracking_error_1norm(record)
    row = {"failed": flight_failed(record), **{k: norms[k] for k in ("x", "y", "z")}}
    if scenario == "lemma2":
        err = np.abs(record.series["position_m"] - record.series["reference_position_m"])[-1000:]
        row["steady_mm"] = float(err.mean(axis=0).max() * 1e3)
    elif scenario == "wall-dip" and "disturbance_estimate" in record.series:
        stats = disturbance_tracking(record)
        row.update({f"r_{k}": stats[k]["correlation"] for k in ("x", "y", "z")})
    return name, scenario, row


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--flights", type=int, default=6, help="seeds per scenario")
    parser.add_argument("--candidates", default="", help="comma-separated names (default all)")
    parser.add_argument("--list", action="store_true", help="print the candidates and exit")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    parser.add_argument("--robustness", action="store_true",
                        help="fly every comparison scenario too (failures column)")
    args = parser.parse_args(argv)
    table = candidates()
    if args.list:
        print("\n".join(table))
        return 0
    chosen = [c for c in args.candidates.split(",") if c] or list(table)
    unknown = [c for c in chosen if c not in table]
    if unknown:
        parser.error(f"--candidates: unknown {unknown}; allowed: {list(table)}")
    sc = scenarios()
    jobs = []
    for name in chosen:
        params = table[name]
        flown = list(sc) if args.robustness else SCENARIOS
        for seed in range(args.flights):
            for scenario in flown:
                jobs.append((name, scenario, params, seed, sc[scenario].plant,
                             sc[scenario].trajectory, sc[scenario].duration_s))
        for formulation in ("paper", "cascaded"):
            # paper: Δ̂_x, Δ̂_y reach only the slack inputs, so its Lemma 2 force is along z
            plant = QUIET if formulation == "cascaded" else replace(
                QUIET, constant_force_world_n=(0.0, 0.0, 1.0))
            jobs.append((name, "lemma2", replace(params, formulation=formulation), 1, plant,
                         Hover(position_m=(0.0, 0.0, 1.0)), LEMMA2_S))
    for reference, scenario in (("pid", "mass-0.8"), ("pid", "mass-1.2"), ("smc", "wall-dip"),
                                ("smc", "open-dip")):
        for seed in range(args.flights):
            jobs.append((reference, scenario, controllers()[reference].params, seed,
                         sc[scenario].plant, sc[scenario].trajectory, sc[scenario].duration_s))
    rows: dict[tuple[str, str], list[dict]] = {}
    with ProcessPoolExecutor(args.jobs) as pool:
        for done, (name, scenario, row) in enumerate(pool.map(_fly, jobs), start=1):
            rows.setdefault((name, scenario), []).append(row)
            if done % 20 == 0 or done == len(jobs):
                print(f"{done}/{len(jobs)} flights", file=sys.stderr, flush=True)
    print(file=sys.stderr)

    def mean(name: str, scenario: str, key: str) -> float:
        return float(np.nanmean([r[key] for r in rows[name, scenario]]))

    smc_x, smc_y = mean("smc", "wall-dip", "x"), mean("smc", "wall-dip", "y")
    ox, oy = mean("smc", "open-dip", "x"), mean("smc", "open-dip", "y")
    print(f"reference: pid z mass-0.8 {mean('pid', 'mass-0.8', 'z') * 1e3:.1f} mm, mass-1.2 "
          f"{mean('pid', 'mass-1.2', 'z') * 1e3:.1f} mm; smc wall-dip x / y "
          f"{smc_x * 1e3:.1f} / {smc_y * 1e3:.1f} mm ({args.flights} flights each)")
    print("| candidate | Lemma 2 steady paper / cascaded [mm] | z mass-0.8 / 1.2 [mm] | "
          "wall x / y [mm] | red. x / y vs case 2 | x / y vs case 1 | r x / y / z | failed |")
    print("|---|---|---|---|---|---|---|---|")
    for name in chosen:
        steady = [r["steady_mm"] for r in rows[name, "lemma2"]]
        wx, wy = mean(name, "wall-dip", "x"), mean(name, "wall-dip", "y")
        failures = {key[1]: sum(r["failed"] for r in rs) for key, rs in rows.items()
                    if key[0] == name}
        failed = ", ".join(f"{k} {v}" for k, v in failures.items() if v) or "0"
        print(f"| {name} | {steady[0]:.2f} / {steady[1]:.2f} | "
              f"{mean(name, 'mass-0.8', 'z') * 1e3:.1f} / {mean(name, 'mass-1.2', 'z') * 1e3:.1f}"
              f" | {wx * 1e3:.1f} / {wy * 1e3:.1f} | {1 - wx / smc_x:+.0%} / {1 - wy / smc_y:+.0%}"
              f" | {wx / ox:.2f} / {wy / oy:.2f} | "
              + " / ".join(f"{mean(name, 'wall-dip', f'r_{k}'):.3f}" for k in "xyz")
              + f" | {failed} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
