"""Launch files stay valid without a ROS install: they compile, and every executable they start
is one that setup.py installs (launch/launch_ros are not on PyPI, so they are not imported)."""

from __future__ import annotations

import ast
import py_compile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAUNCH_FILES = sorted((ROOT / "launch").glob("*.launch.py"))


def _installed_executables() -> set[str]:
    tree = ast.parse((ROOT / "setup.py").read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == "EXECUTABLES" for t in node.targets):
            return set(ast.literal_eval(node.value))
    raise AssertionError("setup.py has no EXECUTABLES table")


def _launched(path: Path) -> set[tuple[str, str]]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Call) and getattr(node.func, "id", "") == "Node":
            kw = {k.arg: k.value for k in node.keywords}
            found.add((ast.literal_eval(kw["package"]), ast.literal_eval(kw["executable"])))
    return found


def test_there_is_a_flight_case_launch_file():
    assert (ROOT / "launch" / "flight_case.launch.py") in LAUNCH_FILES


@pytest.mark.parametrize("path", LAUNCH_FILES, ids=lambda p: p.name)
def test_launch_file_compiles_and_starts_installed_executables(path: Path):
    py_compile.compile(str(path), doraise=True)
    launched = _launched(path)
    assert launched, f"{path.name} starts no Node"
    executables = _installed_executables()
    for package, executable in launched:
        assert package == "adaptive_smc"
        assert executable in executables, f"{path.name}: {executable} is not installed"


@pytest.mark.parametrize("path", LAUNCH_FILES, ids=lambda p: p.name)
def test_launch_file_resolves_its_params_argument_before_any_node_starts(path: Path):
    """The params file reaches the nodes only through ``resolve_params_file`` inside an
    OpaqueFunction: a launch argument passed straight to ``parameters=`` let a wrong case name
    through (launch_ros warned "not a file" and the nodes flew their built-in defaults)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call)]
    assert any(getattr(c.func, "id", "") == "OpaqueFunction" for c in calls)
    resolved = [c for c in calls if getattr(c.func, "id", "") == "resolve_params_file"]
    assert len(resolved) == 1
    argument = ast.literal_eval(resolved[0].args[0])
    configs = [c for c in calls if getattr(c.func, "id", "") == "LaunchConfiguration"
               and ast.literal_eval(c.args[0]) == argument]
    assert len(configs) == 1 and configs[0] in list(ast.walk(resolved[0])), \
        f"{path.name}: {argument} is read somewhere other than through resolve_params_file"
