"""Build script for the ``adaptive_smc`` ROS 2 ``ament_python`` package.

The same file serves two install paths (see docs/install.md):

* ROS-native: ``colcon build`` runs this with setuptools; ``setup.cfg`` sends the console
  scripts to ``lib/adaptive_smc`` where ``ros2 run`` looks for them.
* pip-only: ``scripts/bootstrap.sh`` (``make test`` / ``make experiment``) installs the
  package into ``.venv`` with pip, which puts the same console scripts in ``.venv/bin``.
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "adaptive_smc"

# ---------------------------------------------------------------------------------------
# Executables. One line per executable: "<name>": "<module>:<function>".
# The name is what `ros2 run adaptive_smc <name>` and `.venv/bin/<name>` call.
# Keep test/test_package_layout.py::EXPECTED_EXECUTABLES in step with this table.
# ---------------------------------------------------------------------------------------
EXECUTABLES = {
    "adaptive-smc": "adaptive_smc.cli:main",
    "plant": "adaptive_smc.nodes.plant:main",
    "controller": "adaptive_smc.nodes.controller:main",
    "recorder": "adaptive_smc.nodes.recorder:main",
    "mavlink_bridge": "adaptive_smc.nodes.mavlink_bridge:main",
    "mocap_odometry": "adaptive_smc.nodes.mocap_odometry:main",
    "scene": "adaptive_smc.nodes.scene:main",
}


def _read_version() -> str:
    """Single source of truth: ``adaptive_smc/__init__.py``'s ``__version__``."""
    with open(f"{PACKAGE}/__init__.py", encoding="utf-8") as f:
        for line in f:
            if line.startswith("__version__"):
                return line.split("=", 1)[1].strip().strip("\"'")
    raise RuntimeError("__version__ not found in adaptive_smc/__init__.py")


setup(
    name=PACKAGE,
    version=_read_version(),
    packages=find_packages(exclude=["test", "test.*", "benchmarks", "benchmarks.*"]),
    include_package_data=False,
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", sorted(glob("config/*.yaml"))),
        (f"share/{PACKAGE}/config/mavlink", sorted(glob("config/mavlink/*.yaml"))),
        (f"share/{PACKAGE}/config/foxglove", sorted(glob("config/foxglove/*.json"))),
        (f"share/{PACKAGE}/launch", sorted(glob("launch/*.launch.py"))),
    ],
    # Runtime Python deps are pinned in requirements.lock (pip path) and declared as
    # rosdep keys in package.xml (ROS path); they are not repeated here so that
    # `colcon build` never tries to pip-install anything.
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="adaptive_smc maintainers",
    maintainer_email="maintainers@adaptive-smc.invalid",
    description=(
        "Neural-network adaptive sliding-mode control of a quadrotor near walls: "
        "controller, simulator, experiment, ROS 2 nodes and MAVLink bridge."
    ),
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": [f"{name} = {target}" for name, target in EXECUTABLES.items()],
    },
)
