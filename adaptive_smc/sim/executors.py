"""Where a sweep's flights run: this process, a local process pool, or a Dask cluster.

``experiment`` and ``compare`` hand independent batches of flights (and bag writes) to a
``concurrent.futures`` executor:

* ``workers`` 1 and no cluster — this process, one after the other (:class:`InlineExecutor`);
* ``workers`` > 1 — a local :class:`~concurrent.futures.ProcessPoolExecutor` (the default:
  2 workers, one per core here);
* ``cluster`` — an *existing* Dask distributed scheduler at that address
  (``tcp://host:8786``), through ``distributed.Client.get_executor()``: a
  ``concurrent.futures`` executor whose tasks run on the cluster's workers, so the sweep code
  is the same for all three. The workers need this package importable (same version).

Why Dask distributed and not Ray (docs/design.md): pure Python on PyPI (no compiled object
store or raylet), a scheduler and workers started by two commands (``dask scheduler``,
``dask worker ADDRESS``), and the standard ``concurrent.futures`` interface, so results are
gathered the same way as from the local pool — and are identical to it, because a batch's
flights are simulated by the same code in any process and the sweep's reductions do not
depend on the order in which batches finish.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor

from ..analysis.analyze import pool_context


class ClusterError(RuntimeError):
    """The cluster cannot be used (Dask not installed, scheduler unreachable)."""


class InlineExecutor(Executor):
    """Runs each submitted call at once in this process (``workers`` = 1)."""

    def submit(self, fn, /, *args, **kwargs) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # delivered through the future, as a pool would
            future.set_exception(exc)
        return future


@contextlib.contextmanager
def flight_executor(workers: int, cluster: str | None = None,
                    connect_timeout_s: float = 20.0) -> Iterator[Executor]:
    """The executor for ``workers`` local processes or the Dask scheduler at ``cluster``
    (module docstring); shut down on exit.

    Raises:
        ClusterError: ``cluster`` given but Dask distributed is not installed or the
            scheduler does not answer within ``connect_timeout_s``.
    """
    if cluster is None:
        if workers <= 1:
            yield InlineExecutor()
            return
        with ProcessPoolExecutor(max_workers=workers, mp_context=pool_context()) as pool:
            try:
                yield pool
            except BaseException:  # e.g. Ctrl-C: drop what has not started
                pool.shutdown(wait=True, cancel_futures=True)
                raise
        return
    try:
        from distributed import Client
    except ImportError as exc:
        raise ClusterError(f"--cluster needs Dask distributed (pip install "
                           f"'dask[distributed]'): {exc}") from None
    try:
        client = Client(cluster, timeout=connect_timeout_s)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ClusterError(f"--cluster: no Dask scheduler answers at {cluster!r} "
                           f"({type(exc).__name__}: {exc})") from None
    try:
        yield client.get_executor(pure=False)
    finally:
        client.close()
