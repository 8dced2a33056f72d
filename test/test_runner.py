"""The node runner (:mod:`adaptive_smc.nodes.runner`) in a real process: it spins a node, ends
it cleanly on SIGINT, and takes the start-up's objects out of the garbage collector's reach
before spinning (a full collection over them stalled the controller for 49 ms)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

from ros_harness import RosSession

NODE = textwrap.dedent("""
    import gc, os, signal
    from rclpy.node import Node
    from adaptive_smc.nodes.runner import run

    class Probe(Node):
        def __init__(self):
            super().__init__("probe")
            self.create_timer(0.05, self.report)

        def report(self):
            print("frozen", gc.get_freeze_count(), flush=True)
            os.kill(os.getpid(), signal.SIGINT)

    raise SystemExit(run(Probe, "probe", ["probe"]))
""")


def test_runner_spins_freezes_the_start_up_objects_and_ends_on_sigint(
        ros_session: RosSession, tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, "-c", NODE], env=ros_session.env, capture_output=True,
                          text=True, timeout=60, cwd=os.fspath(tmp_path))
    assert done.returncode == 0, done.stderr[-2000:]
    frozen = [int(line.split()[1]) for line in done.stdout.splitlines()
              if line.startswith("frozen")]
    assert frozen, done.stdout
    # rclpy, numpy, numba and the package: tens of thousands of objects, none of them scanned
    # by the collector while the node spins.
    assert frozen[0] > 10_000
