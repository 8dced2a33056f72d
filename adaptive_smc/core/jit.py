"""Compiled kernels: the one place that configures numba for the package.

Every model and law that runs per step (rigid body, environment, controllers, sensors) is a
function decorated with :func:`kernel`: numba compiles it to machine code on its first call
and caches the result on disk, so later processes load it instead of compiling
(docs/design.md, "Compiled inner loop"). The same compiled function serves the headless
simulation, the ROS nodes and the vehicle double; there is no interpreted copy beside it.

Compilation settings, chosen for reproducibility:

* ``fastmath=False`` — IEEE-754 semantics, no reassociation: a kernel's result does not depend
  on the compiler's vectoriser, so golden flights stay reproducible.
* ``error_model="numpy"`` — a division by zero gives ±inf/NaN as NumPy does (no exception in
  the inner loop); the models guard their denominators themselves.
* ``nogil=True`` — a node's executor thread does not hold the GIL while a kernel runs.

The cache lives outside the package (a colcon install tree may be read-only):
``$ADAPTIVE_SMC_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/adaptive_smc`` (default
``~/.cache/adaptive_smc``), in a sub-directory named after a digest of every kernel module's
source and the numba version. numba's own cache checks only the *defining* file's timestamp,
not the files of the kernels it calls; the digest makes any source change a fresh, empty
cache, so a stale entry can only cost compile time, never run old code. An unwritable cache
directory makes numba compile in memory (slower start, same results).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import numba

_PACKAGE_ROOT = Path(__file__).resolve().parents[1]
F = TypeVar("F", bound=Callable)


def _kernel_sources() -> list[Path]:
    """Every module of the package's pure core (where the kernels live)."""
    return sorted((_PACKAGE_ROOT / "core").rglob("*.py"))


def cache_dir() -> Path:
    """Where compiled kernels are cached (module docstring)."""
    explicit = os.environ.get("ADAPTIVE_SMC_CACHE_DIR")
    base = (Path(explicit) if explicit else
            Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "adaptive_smc")
    digest = hashlib.sha256()
    for path in _kernel_sources():
        digest.update(path.relative_to(_PACKAGE_ROOT).as_posix().encode())
        digest.update(path.read_bytes())
    digest.update(numba.__version__.encode())
    return base / f"numba-{digest.hexdigest()[:16]}"


STALE_CACHE_AGE_S = 14 * 86400.0
"""Caches of other source versions untouched this long are removed [s]."""


def _prune_siblings(path: Path) -> None:
    """Remove other versions' caches not used for :data:`STALE_CACHE_AGE_S` (each source
    change makes a new one; a developer switching branches keeps the recent ones)."""
    now = time.time()
    for old in path.parent.glob("numba-*"):
        try:
            if old != path and now - old.stat().st_mtime > STALE_CACHE_AGE_S:
                shutil.rmtree(old, ignore_errors=True)
        except OSError:
            continue


def _configure() -> str:
    """Point numba's cache at :func:`cache_dir` unless the user chose one; the directory in
    use ("" when compiling in memory)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return os.environ["NUMBA_CACHE_DIR"]
    path = cache_dir()
    try:
        path.mkdir(parents=True, exist_ok=True)
        os.utime(path)
    except OSError as exc:  # compile in memory instead
        print(f"adaptive_smc: kernel cache {path} not writable ({exc}); compiling in memory",
              file=sys.stderr)
        return ""
    _prune_siblings(path)
    numba.config.CACHE_DIR = str(path)
    os.environ["NUMBA_CACHE_DIR"] = str(path)  # for child processes (they share it)
    return str(path)


CACHE_DIR = _configure()
"""The kernel cache in use ("" when compiling in memory)."""

KERNEL_OPTIONS = {"cache": bool(CACHE_DIR), "nogil": True, "fastmath": False,
                  "error_model": "numpy"}
"""Options of every compiled kernel (module docstring)."""


def kernel(fn: F) -> F:
    """Compile ``fn`` with :data:`KERNEL_OPTIONS` (lazily, on its first call)."""
    return numba.njit(**KERNEL_OPTIONS)(fn)
