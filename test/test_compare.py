"""The controller comparison: any controller in the batched loop, failures reported by kind and
never averaged in, the warm start, the ``compare`` command (help, usage errors, outputs and the
compare.json schema)."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from test_cli import assert_usage_error, run_cli

from adaptive_smc.analysis.comparison import (
    flight_row,
    format_comparison,
    summarize_cell,
)
from adaptive_smc.core.controllers.asmc import ControllerParams
from adaptive_smc.core.controllers.cascaded_pid import CascadedPIDParams
from adaptive_smc.core.metrics import failure_kind
from adaptive_smc.core.plant.simulator import PlantParams
from adaptive_smc.core.trajectories import Hover
from adaptive_smc.core.vehicle import VehicleParams
from adaptive_smc.flight_record import FlightRecord
from adaptive_smc.params.case_file import load_case
from adaptive_smc.resources import paper_case_files
from adaptive_smc.sim.batch import FlightSpec, simulate_batch
from adaptive_smc.sim.compare import (
    RESULT_FILE,
    CompareSettings,
    _mean_weights,
    run_compare,
)
from adaptive_smc.sim.controllers import TRAINING_FLIGHTS, controllers
from adaptive_smc.sim.scenarios import scenarios

HOVER = PlantParams(initial_position_m=(0.0, 0.0, 1.0))
CELL_KEYS = {"flights", "failures", "failure_kinds", "succeeded", "error_1norm", "error_rms_m",
             "thrust_deviation_rms_n", "torque_rms_nm", "saturation_fraction",
             "saturated_error_1norm"}


def hover_spec(controller, seed: int = 0, plant: PlantParams = HOVER) -> FlightSpec:
    return FlightSpec(f"hover/{seed}", "hover", seed, plant, controller, Hover())


# --------------------------------------------------------------------------- the loop


def test_pid_flies_in_the_batched_loop_and_has_no_weights() -> None:
    result = simulate_batch([hover_spec(CascadedPIDParams(), s) for s in (0, 1)], 3.0)
    assert result.final_weights is None and result.weights_norm is None
    assert not result.crashed.any()
    for record in result.records:
        assert record.formulation == "pid" and record.meta["adaptive"] is False
        error = record.series["position_m"][-100:] - record.series["reference_position_m"][-100:]
        assert np.abs(error).max() < 0.05


def test_pid_flight_does_not_depend_on_its_batch() -> None:
    alone = simulate_batch([hover_spec(CascadedPIDParams(), 5)], 1.0).records[0]
    pair = simulate_batch([hover_spec(CascadedPIDParams(), s) for s in (4, 5)], 1.0).records[1]
    for key, series in alone.series.items():
        np.testing.assert_array_equal(pair.series[key], series, err_msg=key)


def test_a_batch_of_mixed_controller_kinds_is_refused() -> None:
    with pytest.raises(ValueError, match="one controller kind"):
        simulate_batch([hover_spec(CascadedPIDParams()), hover_spec(ControllerParams())], 0.1)
    with pytest.raises(ValueError, match="initial_weights"):
        simulate_batch([hover_spec(CascadedPIDParams())], 0.1,
                       initial_weights=np.zeros((1, 40, 6)))


# --------------------------------------------------------------------------- failures


def test_a_crashing_flight_is_counted_by_kind_and_left_out_of_the_means() -> None:
    """A vehicle too heavy for its rotors (2.5 × 0.8 kg > 18 N of thrust) falls: crash-ground."""
    heavy = dataclasses.replace(HOVER, vehicle=VehicleParams(mass_kg=2.0))
    specs = [hover_spec(CascadedPIDParams(), 0), hover_spec(CascadedPIDParams(), 1, heavy)]
    records = simulate_batch(specs, 1.5).records
    rows = [flight_row(r, s.plant.vehicle) for r, s in zip(records, specs)]
    assert [row["failure"] for row in rows] == [None, "crash-ground"]
    cell = summarize_cell(rows)
    assert (cell["failures"], cell["succeeded"], cell["failure_kinds"]) == (
        1, 1, {"crash-ground": 1})
    assert cell["error_1norm"] == rows[0]["error_1norm"]
    assert cell["saturated_error_1norm"] == {"x": None, "y": None, "z": None}
    table = format_comparison({"hover": {"pid": cell}})
    assert "1/2 crash-ground 1" in table


def synthetic(n: int = 100, error_m: float = 0.01, thrust_n: float = 7.85,
              meta: dict | None = None) -> FlightRecord:
    position = np.zeros((n, 3))
    position[:, 0] = error_m
    force = np.zeros((n, 3))
    force[:, 2] = thrust_n
    series = {"position_m": position, "reference_position_m": np.zeros((n, 3)),
              "force_body_n": force, "torque_body_nm": np.zeros((n, 3))}
    return FlightRecord(name="s/f", case="s", formulation="pid", seed=0,
                        stamp_ns=np.arange(n) * 10_000_000, series=series, meta=meta or {})


@pytest.mark.parametrize(("record", "kind"), [
    (synthetic(), None),
    (synthetic(meta={"crashed": True, "crash_cause": "wall"}), "crash-wall"),
    (synthetic(meta={"crashed": True, "crash_cause": "ground"}), "crash-ground"),
    (synthetic(meta={"crashed": True, "crash_cause": "non-finite"}), "diverged"),
    (synthetic(error_m=6.0), "diverged"),
    (synthetic(error_m=math.nan), "diverged"),
    (synthetic(thrust_n=20.0), "saturated"),  # 5 N per rotor > 4.5 N, all the time
], ids=["ok", "wall", "ground", "non-finite", "far", "nan", "saturated"])
def test_failure_kind(record: FlightRecord, kind: str | None) -> None:
    assert failure_kind(record) == kind


def test_saturated_flights_are_failures_whose_tracking_is_kept_apart() -> None:
    rows = [flight_row(synthetic(error_m=e, thrust_n=20.0), VehicleParams()) for e in (0.1, 0.3)]
    cell = summarize_cell([*rows, flight_row(synthetic(error_m=0.02), VehicleParams())])
    assert cell["failure_kinds"] == {"saturated": 2}
    assert cell["error_1norm"]["x"] == pytest.approx(0.02)
    assert cell["saturated_error_1norm"]["x"] == pytest.approx(0.2)


def test_a_cell_where_every_flight_failed_shows_no_numbers() -> None:
    row = flight_row(synthetic(meta={"crashed": True, "crash_cause": "wall"}), VehicleParams())
    cell = summarize_cell([row, row])
    assert cell["error_1norm"] == {"x": None, "y": None, "z": None}
    assert cell["error_rms_m"] is None and cell["failure_kinds"] == {"crash-wall": 2}
    assert "—" in format_comparison({"s": {"pid": cell}}, markdown=True)


# --------------------------------------------------------------------------- registries


def test_controllers_keep_the_nominal_model_and_the_paper_case() -> None:
    table = controllers()
    assert list(table)[:1] == ["pid"] and len(table) == 6
    assert all(entry.params.vehicle == VehicleParams() for entry in table.values())
    case3 = load_case(paper_case_files()[2]).controller
    assert table["asmc-paper"].params == dataclasses.replace(case3, formulation="paper")
    assert table["asmc-cascaded-pos"].params.rbf.input == "velocity_position"
    assert not table["smc"].params.adaptive
    assert [e.name for e in table.values() if e.warm_start] == ["asmc-cascaded-warm"]


def test_mean_warm_start_weights_skip_failed_training_flights() -> None:
    a, b = np.ones((3, 6)), 3 * np.ones((3, 6))
    np.testing.assert_array_equal(_mean_weights([a, None, b], (3, 6)), 2 * np.ones((3, 6)))
    np.testing.assert_array_equal(_mean_weights([None], (3, 6)), np.zeros((3, 6)))


@pytest.fixture(scope="module")
def everything() -> dict:
    """Every controller on every scenario, one short flight each, in this process."""
    return run_compare(CompareSettings(flights=1, duration_scale=0.01, jobs=1))


def test_every_scenario_and_controller_builds_and_flies(everything: dict) -> None:
    assert list(everything["results"]) == list(scenarios())
    for scenario, by_controller in everything["results"].items():
        assert list(by_controller) == list(controllers())
        for controller, cell in by_controller.items():
            assert set(cell) == CELL_KEYS
            assert cell["flights"] == 1, (scenario, controller)
            assert cell["failures"] == 0, (scenario, controller, cell)
            assert all(v is not None for v in cell["error_1norm"].values())


def test_warm_start_starts_from_the_training_flights_weights(everything: dict) -> None:
    settings = everything["settings"]
    assert settings["training_seeds"] == [1, 2, 3, 4][:TRAINING_FLIGHTS]
    assert not set(settings["training_seeds"]) & set(settings["evaluation_seeds"])
    for scenario, training in everything["training"].items():
        assert training["used"] == TRAINING_FLIGHTS and training["mean_weights_norm"] > 0.0
        cold = everything["flights"][scenario]["asmc-cascaded"][0]
        warm = everything["flights"][scenario]["asmc-cascaded-warm"][0]
        assert cold["seed"] == warm["seed"] == 0
        assert cold["error_1norm"] != warm["error_1norm"], scenario


# --------------------------------------------------------------------------- the command


def test_compare_help_lists_controllers_and_scenarios() -> None:
    result = run_cli("compare", "--help")
    assert result.returncode == 0, result.stderr
    for name in [*controllers(), *scenarios()]:
        assert name in result.stdout


@pytest.mark.parametrize(("args", "names"), [
    (["--flights", "0"], ["--flights", "1…1000"]),
    (["--controllers", "lqr"], ["--controllers", "lqr", "pid"]),
    (["--scenarios", "moon"], ["--scenarios", "moon", "wall-dip"]),
    (["--duration-scale", "0"], ["--duration-scale"]),
    (["--jobs", "0"], ["--jobs"]),
], ids=["flights", "controller", "scenario", "scale", "jobs"])
def test_compare_usage_errors(tmp_path: Path, args: list[str], names: list[str]) -> None:
    assert_usage_error(run_cli("compare", "--out", tmp_path / "out", *args), *names)
    assert not (tmp_path / "out").exists()


def test_compare_unwritable_out_names_the_path(tmp_path: Path) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("", encoding="utf-8")
    assert_usage_error(run_cli("compare", "--out", blocker / "out", "--flights", "1"),
                       "--out", str(blocker / "out"), only_line=False)


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = tmp_path_factory.mktemp("compare")
    (out / RESULT_FILE).write_text("stale", encoding="utf-8")
    result = run_cli("compare", "--flights", "2", "--duration-scale", "0.02", "--out", out,
                     "--controllers", "pid", "asmc-cascaded-warm", "--scenarios", "wall-dip",
                     "takeoff-landing", "vicon-dropouts", "--jobs", "2")
    return {"out": out, "result": result}


def test_compare_command_writes_table_figure_and_json(cli_run: dict) -> None:
    result, out = cli_run["result"], cli_run["out"]
    assert result.returncode == 0, result.stderr
    assert "simulate [" in result.stderr and "Traceback" not in result.stderr
    assert "takeoff-landing" in result.stdout and "1-norm z [m]" in result.stdout
    table = (out / "compare.md").read_text(encoding="utf-8")
    assert sum(line.startswith("| wall-dip") for line in table.splitlines()) == 2
    assert (out / "figures" / "compare.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_compare_json_schema(cli_run: dict) -> None:
    doc = json.loads((cli_run["out"] / RESULT_FILE).read_text(encoding="utf-8"))
    assert doc["schema"] == "adaptive_smc.compare/1"
    assert doc["settings"]["evaluation_seeds"] == [0, 1]
    assert doc["settings"]["training_seeds"] == [2, 3, 4, 5][:TRAINING_FLIGHTS]
    assert list(doc["controllers"]) == ["pid", "asmc-cascaded-warm"]
    assert list(doc["scenarios"]) == ["wall-dip", "takeoff-landing", "vicon-dropouts"]
    assert doc["scenarios"]["wall-dip"]["near_wall"] is True
    assert doc["scenarios"]["wall-dip"]["duration_s"] == pytest.approx(80.0 * 0.02)
    for scenario in doc["scenarios"]:
        for controller in doc["controllers"]:
            assert set(doc["results"][scenario][controller]) == CELL_KEYS
            rows = doc["flights"][scenario][controller]
            assert [r["seed"] for r in rows] == [0, 1]
            assert {"error_1norm", "error_rms_m", "failure", "saturation_fraction"} <= set(rows[0])
    lost = doc["flights"]["vicon-dropouts"]["pid"][0]["odometry_lost_fraction"]
    assert 0.0 < lost < 0.5
    assert doc["wall_time_s"] > 0.0 and doc["sim_time_s"] > 0.0


def test_the_docs_section_renders_from_a_comparison(everything: dict) -> None:
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    from compare_section import COMPARE_HEADING, render_section

    text = render_section(everything)
    assert text.startswith(COMPARE_HEADING)
    assert "**Verdict: " in text and "| wall-hover-0.15 |" in text
    assert "### Mass error" in text and "### Failures" in text
