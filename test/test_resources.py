"""Finding the shipped files and resolving a launch argument's params file."""

from __future__ import annotations

from pathlib import Path

import pytest

from adaptive_smc.resources import PAPER_CASES, config_dir, resolve_params_file


def test_a_bare_shipped_case_name_resolves_with_or_without_its_suffix():
    directory = config_dir()
    for name in PAPER_CASES:
        assert resolve_params_file("case", name, directory) == directory / f"{name}.yaml"
        assert resolve_params_file("case", f"{name}.yaml", directory) == \
            directory / f"{name}.yaml"


def test_an_existing_path_is_taken_as_given(tmp_path: Path):
    mine = tmp_path / "my_case.yaml"
    mine.write_text("controller:\n  ros__parameters: {}\n")
    assert resolve_params_file("case", str(mine), config_dir()) == mine.resolve()


@pytest.mark.parametrize("value", ["case3_wall_adaptiv", "config/case9.yaml", "",
                                   "/nonexistent/case3_wall_adaptive.yaml"])
def test_anything_else_is_one_line_naming_the_argument_and_the_shipped_cases(value: str):
    with pytest.raises(ValueError) as error:
        resolve_params_file("case", value, config_dir())
    message = str(error.value)
    assert "\n" not in message
    assert message.startswith(f"case:={value}: no such params file")
    for name in PAPER_CASES:
        assert name in message


def test_the_mavlink_directory_lists_its_own_files():
    with pytest.raises(ValueError, match="sitl_px4"):
        resolve_params_file("params", "sitl_px5", config_dir() / "mavlink")
