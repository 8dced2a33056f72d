"""Where the package's installed files (flight-case YAMLs) are.

Search order: the ament index (a colcon install, or the venv the bootstrap registered —
``AMENT_PREFIX_PATH``), then ``<sys.prefix>/share/adaptive_smc`` (a plain pip install), then the
source tree (running from a checkout).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

PACKAGE = "adaptive_smc"
PAPER_CASES = ("case1_open_nonadaptive", "case2_wall_nonadaptive", "case3_wall_adaptive")
"""The paper's three flight cases (§IV.B), the experiment's embedded default."""


def _share_candidates() -> list[Path]:
    candidates = [Path(p) / "share" / PACKAGE
                  for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    candidates.append(Path(sys.prefix) / "share" / PACKAGE)
    candidates.append(Path(__file__).resolve().parents[1])  # source checkout
    return candidates


def config_dir() -> Path:
    """Directory holding the shipped case files."""
    for share in _share_candidates():
        if (share / "config" / f"{PAPER_CASES[0]}.yaml").is_file():
            return share / "config"
    raise FileNotFoundError("adaptive_smc: shipped config/ not found (looked in "
                            + ", ".join(str(p) for p in _share_candidates()) + ")")


def paper_case_files() -> list[Path]:
    """The three paper case files, in order."""
    directory = config_dir()
    return [directory / f"{name}.yaml" for name in PAPER_CASES]


def resolve_params_file(argument: str, value: str, directory: Path) -> Path:
    """The params file a launch argument names: an existing file as given, or a bare name
    (with or without ``.yaml``) of a file in ``directory`` (the installed ``config/``).

    Raises ``ValueError`` with one line naming the argument, the value and what is allowed —
    a launch must stop on it, not run its nodes on their built-in defaults.
    """
    given = Path(value).expanduser()
    if given.is_file():
        return given.resolve()
    if given.name == value:  # a bare name: looked up among the shipped files
        for candidate in (directory / value, directory / f"{value}.yaml"):
            if candidate.is_file():
                return candidate
    shipped = sorted(p.stem for p in directory.glob("*.yaml"))
    raise ValueError(f"{argument}:={value}: no such params file; give a path to a params YAML "
                     f"or one of {', '.join(shipped)} (in {directory})")
