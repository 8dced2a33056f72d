"""The kernel cache (adaptive_smc.core.jit): where it lives, that a source change gives a fresh
one, that an unwritable location only costs compile time, and `adaptive-smc compile`."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from adaptive_smc.core import jit

PROBE = ("from adaptive_smc.core.jit import CACHE_DIR, KERNEL_OPTIONS;"
         "from adaptive_smc.core.rotations import euler_from_quaternion as f;"
         "print(CACHE_DIR); print(KERNEL_OPTIONS['cache']); print(repr(f(1.0, 0.0, 0.0, 0.0)))")


def _probe(env_update: dict[str, str]) -> list[str]:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(env_update)
    done = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True,
                          text=True, timeout=120, check=True)
    return done.stdout.splitlines()


def test_the_cache_lives_under_the_chosen_directory_keyed_by_the_sources(tmp_path):
    cache, enabled, value = _probe({"ADAPTIVE_SMC_CACHE_DIR": str(tmp_path)})
    assert Path(cache).parent == tmp_path and Path(cache).name.startswith("numba-")
    assert enabled == "True" and value == "(0.0, 0.0, 0.0)"
    assert any(Path(cache).rglob("*.nbi")), "nothing was cached"


def test_an_unwritable_cache_location_compiles_in_memory_with_the_same_results(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    cache, enabled, value = _probe({"ADAPTIVE_SMC_CACHE_DIR": str(blocker / "below")})
    assert (cache, enabled, value) == ("", "False", "(0.0, 0.0, 0.0)")


def test_a_change_of_any_core_source_names_a_new_cache(tmp_path, monkeypatch):
    source = tmp_path / "core" / "model.py"
    source.parent.mkdir()
    source.write_text("A = 1\n")
    monkeypatch.setattr(jit, "_PACKAGE_ROOT", tmp_path)
    monkeypatch.setenv("ADAPTIVE_SMC_CACHE_DIR", str(tmp_path / "cache"))
    first = jit.cache_dir()
    assert jit.cache_dir() == first
    source.write_text("A = 2\n")
    assert jit.cache_dir() != first and jit.cache_dir().parent == first.parent


def test_caches_of_other_versions_unused_for_two_weeks_are_removed(tmp_path):
    current, recent, stale = (tmp_path / f"numba-{n}" for n in ("cur", "recent", "stale"))
    for d in (current, recent, stale):
        d.mkdir()
    old = os.stat(stale).st_mtime - jit.STALE_CACHE_AGE_S - 60
    os.utime(stale, (old, old))
    jit._prune_siblings(current)
    assert current.exists() and recent.exists() and not stale.exists()


MISSES = """
import importlib, pkgutil
import numba
import adaptive_smc.core
from adaptive_smc.sim.warm_up import compile_kernels
compile_kernels(workers=1)
misses = []
for info in pkgutil.walk_packages(adaptive_smc.core.__path__, "adaptive_smc.core."):
    module = importlib.import_module(info.name)
    for name, value in vars(module).items():
        if isinstance(value, numba.core.registry.CPUDispatcher) and value.__module__ == info.name:
            misses += [f"{info.name}.{name}{sig}" for sig in value.stats.cache_misses]
print(len(misses), *misses, sep="\\n")
"""


@pytest.mark.slow
def test_after_adaptive_smc_compile_a_new_process_compiles_nothing():
    """After ``adaptive-smc compile`` (its first flights in two processes writing one cache),
    a new process flying every scenario with every controller compiles no kernel at all: each
    one it calls is a cache hit (numba's own per-dispatcher statistics).

    On the cache the suite itself uses: ``make test`` has just filled it from empty (a clean
    clone's cache is empty: its key is the source version) with the same command, so compiling
    into a second, empty one here would only repeat those 12 s of both cores beside the other
    worker's wall-clock tests; run alone on an empty cache, this test compiles it itself."""
    env = dict(os.environ)
    done = subprocess.run([sys.executable, "-m", "adaptive_smc.cli", "compile"], env=env,
                          capture_output=True, text=True, timeout=600, check=True)
    assert "done in" in done.stdout
    again = subprocess.run([sys.executable, "-c", MISSES], env=env, capture_output=True,
                           text=True, timeout=600)
    assert again.returncode == 0, again.stderr[-2000:]
    count, *missed = again.stdout.split("\n")
    assert count == "0", f"compiled again after adaptive-smc compile: {missed}"
