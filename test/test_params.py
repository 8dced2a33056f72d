"""Parameter tables and case files (adaptive_smc.params): every tunable has a spec, the shipped
cases load cleanly, bad values are refused with a message naming section.parameter and what is
allowed, unknown keys warn, and a missing file names its path."""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from adaptive_smc.core.plant.simulator import PlantParams
from adaptive_smc.params.case_file import CaseFileError, load_case
from adaptive_smc.params.nodes import (
    CONTROLLER_SCHEMA,
    PLANT_SCHEMA,
    ControllerNodeParams,
    NodeSchema,
)
from adaptive_smc.params.schema import ParameterError, coerce, flatten, missing_specs

CONFIG_DIR = Path(__file__).resolve().parents[1] / "config"
CONFIG_FILES = sorted(CONFIG_DIR.glob("*.yaml"))
SCHEMAS = {"plant": PLANT_SCHEMA, "controller": CONTROLLER_SCHEMA}


def internal_specs(schema: NodeSchema) -> dict[str, Any]:
    """The schema's specs keyed by the path inside its root dataclass."""
    out = {}
    for name, spec in schema.specs.items():
        for declared, internal in schema.prefix_map.items():
            if name.startswith(declared):
                name = internal + name[len(declared):]
                break
        out[name] = spec
    return out


def nested(values: dict[str, Any]) -> dict[str, Any]:
    """Dotted names → nested mapping (how a ROS 2 params YAML writes them)."""
    out: dict[str, Any] = {}
    for name, value in values.items():
        *parents, leaf = name.split(".")
        node = out
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = list(value) if isinstance(value, tuple) else value
    return out


def write_case(tmp_path: Path, sections: dict[str, dict], name: str = "case.yaml") -> Path:
    """A case file with ``{section: ros__parameters mapping}``."""
    path = tmp_path / name
    doc = {section: {"ros__parameters": params} for section, params in sections.items()}
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


# --- every leaf has a spec -------------------------------------------------------------------

@pytest.mark.parametrize("root,schema", [(PlantParams(), PLANT_SCHEMA),
                                         (ControllerNodeParams(), CONTROLLER_SCHEMA)],
                         ids=["plant", "controller"])
def test_every_leaf_has_a_spec_and_every_spec_a_leaf(root: Any, schema: NodeSchema) -> None:
    specs = internal_specs(schema)
    assert missing_specs(root, specs) == []
    assert sorted(set(specs) - set(flatten(root))) == []


@pytest.mark.parametrize("schema", SCHEMAS.values(), ids=SCHEMAS.keys())
def test_every_default_satisfies_its_own_spec(schema: NodeSchema) -> None:
    for name, default in schema.defaults().items():
        assert coerce(name, default, default, schema.specs[name]) == default, name
        assert schema.specs[name].description, f"{name}: no description"


def test_missing_specs_detects_an_undescribed_leaf() -> None:
    specs = dict(internal_specs(PLANT_SCHEMA))
    del specs["wall.suction_coefficient"]
    assert missing_specs(PlantParams(), specs) == ["wall.suction_coefficient"]


def test_a_file_spelling_out_every_default_loads_to_the_defaults(tmp_path: Path) -> None:
    path = write_case(tmp_path, {node: nested(schema.defaults())
                                 for node, schema in SCHEMAS.items()})
    case = load_case(path)
    assert case.warnings == ()
    assert case.plant == PlantParams()
    assert case.controller == ControllerNodeParams().controller
    assert case.trajectory == ControllerNodeParams().reference.trajectory()


# --- the shipped cases -----------------------------------------------------------------------

def test_config_directory_holds_the_three_paper_cases() -> None:
    assert [p.stem for p in CONFIG_FILES] == ["case1_open_nonadaptive", "case2_wall_nonadaptive",
                                              "case3_wall_adaptive"]


@pytest.mark.parametrize("path", CONFIG_FILES, ids=[p.name for p in CONFIG_FILES])
def test_shipped_case_loads_without_warnings(path: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        case = load_case(path)
    assert case.warnings == ()
    assert case.name == path.stem
    assert case.duration_s == pytest.approx(80.0)
    assert case.plant.wall.enabled == ("wall" in path.stem)
    assert case.controller.adaptive == ("_adaptive" in path.stem)


# --- refused values --------------------------------------------------------------------------

def doubled(*case: Any) -> Any:
    """A case once broken by a doubled 'controller.controller.' prefix (fixed; kept as a
    regression test)."""
    return pytest.param(*case, id=f"{case[2]}={case[1]!r}")


BAD_VALUES = [
    # (section, ros__parameters, parameter named in the message, allowed values in the message)
    ("plant", {"wall": {"suction_coefficient": "strong"}}, "plant.wall.suction_coefficient",
     "[0, 10]"),
    ("plant", {"vehicle": {"mass_kg": True}}, "plant.vehicle.mass_kg", "(0, 100]"),
    ("plant", {"vehicle": {"mass_kg": math.nan}}, "plant.vehicle.mass_kg", "(0, 100]"),
    ("plant", {"sensor": {"rate_hz": 0.5}}, "plant.sensor.rate_hz", "[1, 2000]"),
    ("plant", {"physics_rate_hz": 100.0}, "plant.physics_rate_hz", "[500, 20000]"),
    ("plant", {"initial_position_m": [0.0, 1.0]}, "plant.initial_position_m", "[-1000, 1000]"),
    ("plant", {"drag_nspm": [0.1, -0.1, 0.1]}, "plant.drag_nspm", "[0, 10]"),
    ("plant", {"ground_effect": {"model": "magic"}}, "plant.ground_effect.model",
     "none, cheeseman_bennett, sanchez_cuevas"),
    ("plant", {"turbulence": {"enabled": "yes"}}, "plant.turbulence.enabled", "true, false"),
    doubled("controller", {"formulation": "fancy"}, "controller.formulation", "paper, cascaded"),
    doubled("controller", {"rbf": {"n_neurons": 40.5}}, "controller.rbf.n_neurons", "[1, 1000]"),
    doubled("controller", {"rbf": {"input": "position"}}, "controller.rbf.input",
            "velocity, velocity_position"),
    doubled("controller", {"surface_slope": [2.0, 2.0, 2.0, 10.0, 10.0]},
            "controller.surface_slope", "(0, 100]"),
    doubled("controller", {"adaptation": {"rate": [1, 1, 1, 1, 1, -1]}},
            "controller.adaptation.rate", "[0, 10000]"),
    ("controller", {"reference": {"kind": "circle"}}, "controller.reference.kind",
     "periodic_dip, hover, step, lissajous"),
    ("experiment", {"duration_s": -1.0}, "experiment.duration_s", "(0, 86400]"),
    ("experiment", {"duration_s": "long"}, "experiment.duration_s", "(0, 86400]"),
]


@pytest.mark.parametrize("section,params,parameter,allowed", BAD_VALUES,
                         ids=[b[2] if isinstance(b, tuple) else b.id for b in BAD_VALUES])
def test_bad_value_is_refused_naming_parameter_and_allowed_values(
        tmp_path: Path, section: str, params: dict, parameter: str, allowed: str) -> None:
    path = write_case(tmp_path, {section: params})
    with pytest.raises(CaseFileError) as info:
        load_case(path)
    message = str(info.value)
    assert message.startswith(parameter), message
    assert allowed in message, message
    assert str(path) in message, message
    assert "\n" not in message


@pytest.mark.parametrize("section,params,parameter", [
    ("plant", {"vehicle": {"rotor_thrust_max_n": 1.0}}, "plant.vehicle.rotor_thrust_max_n"),
    ("plant", {"sensor": {"rate_hz": 300.0}}, "plant.sensor.rate_hz"),
    ("controller", {"reference": {"periodic_dip": {"z_low_m": 2.0}}},
     "controller.reference.periodic_dip.z_low_m"),
    ("experiment", {"case_name": "two words"}, "experiment.case_name"),
], ids=["cannot-lift", "rate-not-divisor", "dip-inverted", "case-name"])
def test_cross_field_checks_name_the_parameter(tmp_path: Path, section: str, params: dict,
                                               parameter: str) -> None:
    with pytest.raises(CaseFileError, match=f"^{parameter}"):
        load_case(write_case(tmp_path, {section: params}))


@pytest.mark.parametrize("values,name", [
    pytest.param({"formulation": "fancy"}, "formulation"),
    ({"reference.kind": "circle"}, "reference.kind"),
], ids=["top-level", "reference"])
def test_controller_node_errors_use_the_declared_name(values: dict, name: str) -> None:
    """What a ROS node reports for a refused ``ros2 param set``: the declared name."""
    with pytest.raises(ParameterError) as info:
        CONTROLLER_SCHEMA.build(values)
    assert str(info.value).startswith(f"{name}: "), str(info.value)


def test_schema_build_raises_parameter_error_for_unknown_names() -> None:
    with pytest.raises(ParameterError, match="no_such_thing"):
        PLANT_SCHEMA.build({"wall.no_such_thing": 1.0})


# --- unknown keys, missing files, bad documents ---------------------------------------------

def test_unknown_keys_are_warned_about_by_name(tmp_path: Path) -> None:
    path = write_case(tmp_path, {
        "experiment": {"case_name": "ok", "colour": "blue"},
        "plant": {"wall": {"enabled": True, "suction": 2.0}, "bogus_rate": 1},
        "controller": {"formulation": "cascaded", "gainz": 3},
        "some_other_node": {"x": 1},
    })
    case = load_case(path)
    text = "\n".join(case.warnings)
    for name in ("colour", "wall.suction", "bogus_rate", "gainz", "some_other_node"):
        assert name in text, (name, case.warnings)
    assert "'plant'" in text and "'controller'" in text and "'experiment'" in text
    # the known values still apply
    assert case.name == "ok" and case.plant.wall.enabled
    assert case.controller.formulation == "cascaded"


def test_missing_file_names_the_path(tmp_path: Path) -> None:
    path = tmp_path / "nowhere" / "case.yaml"
    with pytest.raises(CaseFileError, match="cannot read") as info:
        load_case(path)
    assert str(path) in str(info.value)


@pytest.mark.parametrize("text", ["plant: [unclosed", "- just\n- a list\n",
                                  "plant: 3\n", "plant:\n  ros__parameters: 4\n"],
                         ids=["bad-yaml", "not-a-mapping", "section-scalar", "params-scalar"])
def test_malformed_documents_name_the_path(tmp_path: Path, text: str) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(CaseFileError) as info:
        load_case(path)
    assert str(path) in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("kind", ["takeoff_landing", "along_wall"])
def test_the_comparison_trajectories_are_controller_references(kind: str) -> None:
    root = CONTROLLER_SCHEMA.build({"reference.kind": kind})
    track = root.reference.trajectory().sample(np.linspace(0.0, 20.0, 5))
    assert np.all(np.isfinite(track.position_m))
    with pytest.raises(ParameterError, match="wall_normal"):
        CONTROLLER_SCHEMA.build({"reference.kind": kind,
                                 "reference.along_wall.wall_normal": [0.0, 0.0]})
