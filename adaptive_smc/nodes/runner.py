"""Start a node, spin it, and end cleanly on SIGINT/SIGTERM (no traceback, exit 0).

rclpy's own signal handling shuts the context down under a spinning executor, which can
then fail with "context is not valid" from inside the wait set. Instead the package
installs its own SIGINT/SIGTERM handlers that only set a flag; the executor spins in short
slices and the node is closed, destroyed and rclpy shut down in order. The executor is rclpy's
``EventsExecutor`` (in Jazzy's ``rclpy.experimental``): measured in ``benchmarks/bench_nodes.py``
it cuts the odometry→command latency by ≈ 25 % (p50) against the single-threaded executor.
A refused start-up parameter ends the process with one line naming it and exit status 2.

Once the node is built, everything the start-up created (imports, numba's loaded kernels, the
node) is moved out of the garbage collector's reach (``gc.freeze``): a full collection walks
every tracked object, and in the controller process (≈ 145 000 of them) it took 49 ms — a
stall of 25 control periods at 500 Hz, every ~40 s, seen as the 80-ms latency maximum of
``benchmarks/bench_nodes.py``. The objects of the running node are still collected.
"""

from __future__ import annotations

import gc
import signal
import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from ..core.rotations import load_kernels
from ..params.schema import ParameterError

EXIT_BAD_PARAMETER = 2


def run(make_node: Callable[[], Node], name: str, argv: Sequence[str] | None = None) -> int:
    """``rclpy.init``, build the node ``name``, spin until SIGINT/SIGTERM, shut down cleanly."""
    stop = []
    previous = {sig: signal.signal(sig, lambda *_: stop.append(True))
                for sig in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(args=list(sys.argv if argv is None else argv),
               signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        load_kernels()  # the rotations' kernels, before the first message needs them
        try:
            node = make_node()
        except ParameterError as exc:
            print(f"[ERROR] [{name}] parameter refused: {exc}", file=sys.stderr)
            return EXIT_BAD_PARAMETER
        gc.collect()
        gc.freeze()
        executor = EventsExecutor()
        executor.add_node(node)
        while not stop and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
        executor.shutdown(timeout_sec=1.0)
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0
