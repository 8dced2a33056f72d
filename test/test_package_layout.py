"""The package is a correct ROS 2 ament_python package, not only a pip project.

* ``package.xml`` parses, is format 3, declares ``ament_python`` and the real exec_depends;
* ``setup.cfg`` sends console scripts to ``lib/adaptive_smc`` (where ``ros2 run`` looks);
* a real ``colcon build`` of a copy of this tree in a temporary workspace installs the
  layout ``ros2 run`` / ``ros2 launch`` rely on, and the installed workspace's
  ``setup.bash`` makes the package findable in the ament index;
* the ROS packages named in ``package.xml`` resolve in the current environment.
"""

from __future__ import annotations

import ast
import configparser
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "adaptive_smc"

# Executables `colcon build` must install to install/adaptive_smc/lib/adaptive_smc/.
# Extend this together with setup.py's EXECUTABLES table (a test below checks they agree).
EXPECTED_EXECUTABLES: tuple[str, ...] = ("adaptive-smc", "plant", "controller", "recorder",
                                          "mavlink_bridge", "mocap_odometry", "scene")

# ROS packages the nodes import (all from common_interfaces / rcl_interfaces + rclpy).
ROS_EXEC_DEPENDS = (
    "rclpy",
    "builtin_interfaces",
    "std_msgs",
    "std_srvs",
    "geometry_msgs",
    "nav_msgs",
    "sensor_msgs",
    "diagnostic_msgs",
    "rosgraph_msgs",
)
# Python libraries, as rosdep keys (docs/install.md says how they were checked).
PYTHON_EXEC_DEPENDS = (
    "python3-numpy",
    "python3-numba",
    "python3-yaml",
    "python3-matplotlib",
    "python3-pymavlink-pip",
    "python3-serial",
    "python3-rosbags-pip",
)

COLCON_TIMEOUT_S = 120
# Not copied into the temporary workspace: local state at the top of the checkout, and
# caches anywhere.
TOP_LEVEL_SKIP = {".git", ".venv", "build", "install", "log", "results", ".bootstrap.lock"}
ANYWHERE_SKIP = shutil.ignore_patterns(
    "__pycache__", "*.egg-info", ".pytest_cache", ".ruff_cache", ".hypothesis"
)


def _copy_ignore(directory: str, names: list[str]) -> set[str]:
    skip = set(ANYWHERE_SKIP(directory, names))
    if Path(directory) == ROOT:
        skip |= TOP_LEVEL_SKIP & set(names)
    return skip


def _manifest() -> ET.Element:
    return ET.parse(ROOT / "package.xml").getroot()


def _texts(root: ET.Element, tag: str) -> list[str]:
    return [(e.text or "").strip() for e in root.findall(tag)]


def _setup_py_executables() -> dict[str, str]:
    """The EXECUTABLES table of setup.py, read without running setup()."""
    tree = ast.parse((ROOT / "setup.py").read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, ast.Assign | ast.AnnAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if any(isinstance(t, ast.Name) and t.id == "EXECUTABLES" for t in targets):
                return ast.literal_eval(node.value)
    raise AssertionError("setup.py has no EXECUTABLES table")


def _source_version() -> str:
    for line in (ROOT / PACKAGE / "__init__.py").read_text(encoding="utf-8").splitlines():
        if line.startswith("__version__"):
            return line.split("=", 1)[1].strip().strip("\"'")
    raise AssertionError("no __version__ in adaptive_smc/__init__.py")


# --- package.xml / setup.cfg / resource marker ----------------------------------------


def test_package_xml_is_format3_ament_python():
    root = _manifest()
    assert root.tag == "package"
    assert root.get("format") == "3"
    assert _texts(root, "name") == [PACKAGE]
    assert _texts(root, "version") == [_source_version()], "package.xml and __version__ differ"
    assert _texts(root, "license") == ["Apache-2.0"]
    assert root.find("maintainer") is not None and root.find("maintainer").get("email")
    assert _texts(root, "export/build_type") == ["ament_python"]


def test_package_xml_exec_and_test_depends():
    root = _manifest()
    exec_depends = set(_texts(root, "exec_depend")) | set(_texts(root, "depend"))
    missing = [d for d in (*ROS_EXEC_DEPENDS, *PYTHON_EXEC_DEPENDS) if d not in exec_depends]
    assert not missing, f"package.xml lacks <exec_depend> for {missing}"
    assert "python3-pytest" in _texts(root, "test_depend")


def test_package_xml_validates_with_catkin_pkg():
    """The parser colcon-ros/rosdep/bloom use accepts the manifest without warnings."""
    catkin_pkg = pytest.importorskip("catkin_pkg.package", reason="catkin_pkg not installed")
    warnings: list[str] = []
    pkg = catkin_pkg.parse_package(str(ROOT / "package.xml"), warnings=warnings)
    pkg.validate(warnings=warnings)
    assert pkg.package_format == 3
    assert pkg.name == PACKAGE
    assert not warnings, warnings


def test_setup_cfg_puts_scripts_where_ros2_run_looks():
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg", encoding="utf-8")
    assert cfg.get("develop", "script_dir") == f"$base/lib/{PACKAGE}"
    assert cfg.get("install", "install_scripts") == f"$base/lib/{PACKAGE}"


def test_resource_marker_exists():
    assert (ROOT / "resource" / PACKAGE).is_file()


def test_expected_executables_match_setup_py():
    assert set(_setup_py_executables()) == set(EXPECTED_EXECUTABLES), (
        "setup.py EXECUTABLES and EXPECTED_EXECUTABLES here must list the same executables"
    )


# --- ROS packages of package.xml are available here ------------------------------------


@pytest.mark.ros
def test_ros_exec_depends_resolve_in_ament_index():
    """Every ROS exec_depend is in the ament index and its Python module imports."""
    ament = pytest.importorskip("ament_index_python", reason="no ROS 2 (ament_index_python)")
    if not os.environ.get("AMENT_PREFIX_PATH"):
        pytest.skip("AMENT_PREFIX_PATH not set (source ROS, or run through `make test`)")
    packages = ament.get_packages_with_prefixes()
    missing = [p for p in ROS_EXEC_DEPENDS if p not in packages]
    assert not missing, f"not in the ament index ({os.environ['AMENT_PREFIX_PATH']}): {missing}"
    import rclpy  # noqa: F401

    for pkg in ROS_EXEC_DEPENDS[1:]:
        __import__(f"{pkg}.msg" if pkg != "std_srvs" else f"{pkg}.srv")


@pytest.mark.ros
def test_bootstrapped_venv_is_an_ament_prefix_for_the_package():
    """pip-only path: scripts/bootstrap.sh registers the editable install in the venv's
    ament index, so share/ lookups and lib/<pkg>/<exe> resolve as in a colcon workspace."""
    prefix = Path(sys.prefix)
    if not (prefix / ".bootstrap-stamp").is_file():
        pytest.skip("not running in the venv made by scripts/bootstrap.sh")
    if str(prefix) not in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        pytest.skip("AMENT_PREFIX_PATH does not include the venv (run through `make test`)")
    packages = pytest.importorskip("ament_index_python.packages")
    share = Path(packages.get_package_share_directory(PACKAGE))
    assert (share / "package.xml").samefile(ROOT / "package.xml")
    for name in EXPECTED_EXECUTABLES:
        assert os.access(prefix / "bin" / name, os.X_OK), f"bin/{name} missing"
        assert os.access(prefix / "lib" / PACKAGE / name, os.X_OK), f"lib/{PACKAGE}/{name}"


# --- a real colcon build ----------------------------------------------------------------


def _colcon() -> str | None:
    """colcon from this interpreter's environment first (the venv), else from PATH."""
    beside = Path(sys.executable).parent / "colcon"
    if beside.is_file() and os.access(beside, os.X_OK):
        return str(beside)
    return shutil.which("colcon")


def _clean_env(tmp: Path) -> dict[str, str]:
    env = {
        k: v
        for k, v in os.environ.items()
        if not k.startswith(("COLCON_", "AMENT_", "PYTHON"))
        and k not in ("_ROS_WHEELS_BOOTSTRAP_COMPLETE", "LD_LIBRARY_PATH")
    }
    env["COLCON_HOME"] = str(tmp / "colcon_home")  # ignore a user's ~/.colcon/defaults.yaml
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


@pytest.fixture(scope="module")
def colcon_workspace(tmp_path_factory) -> Path:
    colcon = _colcon()
    if colcon is None:
        pytest.skip("colcon is not installed (pip install colcon-core colcon-ros)")
    ws = tmp_path_factory.mktemp("colcon_ws")
    src = ws / "src" / PACKAGE
    shutil.copytree(ROOT, src, ignore=_copy_ignore, symlinks=True)
    cmd = [
        colcon,
        "--log-base",
        str(ws / "log"),
        "build",
        "--base-paths",
        str(ws / "src"),
        "--build-base",
        str(ws / "build"),
        "--install-base",
        str(ws / "install"),
    ]
    proc = subprocess.run(
        cmd,
        cwd=ws,
        env=_clean_env(ws),
        capture_output=True,
        text=True,
        timeout=COLCON_TIMEOUT_S,
        check=False,
    )
    assert proc.returncode == 0, f"colcon build failed:\n{proc.stdout}\n{proc.stderr}"
    assert f"Finished <<< {PACKAGE}" in proc.stdout, proc.stdout
    return ws


@pytest.mark.slow
def test_colcon_installs_executables_to_lib_package(colcon_workspace):
    lib = colcon_workspace / "install" / PACKAGE / "lib" / PACKAGE
    for name in EXPECTED_EXECUTABLES:
        exe = lib / name
        assert exe.is_file(), f"{exe} missing; lib/{PACKAGE} holds {sorted(os.listdir(lib))}"
        assert os.access(exe, os.X_OK), f"{exe} is not executable"


@pytest.mark.slow
def test_colcon_installs_share_files(colcon_workspace):
    share = colcon_workspace / "install" / PACKAGE / "share"
    assert (share / PACKAGE / "package.xml").read_bytes() == (ROOT / "package.xml").read_bytes()
    assert (share / "ament_index" / "resource_index" / "packages" / PACKAGE).is_file()
    for pattern, sub in (("*.yaml", "config"), ("*.yaml", "config/mavlink"),
                         ("*.json", "config/foxglove"), ("*.launch.py", "launch")):
        for f in sorted((ROOT / sub).glob(pattern)):
            assert (share / PACKAGE / sub / f.name).is_file(), f"{sub}/{f.name} not installed"


@pytest.mark.slow
def test_colcon_installs_python_package(colcon_workspace):
    pyver = f"python{sys.version_info.major}.{sys.version_info.minor}"
    site = colcon_workspace / "install" / PACKAGE / "lib" / pyver / "site-packages"
    assert (site / PACKAGE / "__init__.py").is_file()
    assert not (site / "test").exists(), "the test/ directory must not be installed as a package"


@pytest.mark.slow
def test_sourced_workspace_finds_package_like_ros2_run(colcon_workspace):
    """Source the workspace, then resolve executables the way `ros2 run` does (ament index
    prefix + lib/<package>/<exe>); run the CLI's --help once adaptive_smc/cli.py exists.

    colcon-core writes install/setup.sh; setup.bash comes from the colcon-bash extension
    (part of colcon-common-extensions on a ROS machine) and sources the same hooks."""
    install = colcon_workspace / "install"
    probe = (
        "import os, sys\n"
        "from ament_index_python.packages import get_package_prefix, "
        "get_package_share_directory\n"
        f"prefix = get_package_prefix('{PACKAGE}')\n"
        f"assert prefix == {str(install / PACKAGE)!r}, prefix\n"
        f"share = get_package_share_directory('{PACKAGE}')\n"
        "assert os.path.isfile(os.path.join(share, 'package.xml'))\n"
        f"for exe in {list(EXPECTED_EXECUTABLES)!r}:\n"
        f"    path = os.path.join(prefix, 'lib', '{PACKAGE}', exe)\n"
        "    assert os.access(path, os.X_OK), path\n"
        "import adaptive_smc\n"
        f"assert adaptive_smc.__file__.startswith({str(install)!r}), adaptive_smc.__file__\n"
    )
    script = f'. "{install}/setup.sh" && python3 -c "$PROBE"'
    if (ROOT / PACKAGE / "cli.py").is_file():
        script += f' && "{install}/{PACKAGE}/lib/{PACKAGE}/adaptive-smc" --help >/dev/null'
    env = _clean_env(colcon_workspace)
    env["PROBE"] = probe
    proc = subprocess.run(
        ["bash", "-c", script],
        cwd=colcon_workspace,  # not the repo root: '' on sys.path would shadow the install
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert proc.returncode == 0, f"{proc.stdout}\n{proc.stderr}"
