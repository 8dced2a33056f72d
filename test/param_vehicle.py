"""A stand-in autopilot process for the parameter boot test: plain pymavlink (our
ScriptedAutopilot), run as ``python param_vehicle.py PORT``.

Like PX4 SITL it stores written parameters in its work directory (``params.json``, the role
of PX4's ``parameters.bson``) when told to (MAV_CMD_PREFLIGHT_STORAGE, param1 1) and loads them
at the next boot; its boot-time defaults are ``DEFAULTS`` — the hooks of a release that ignored
ours.
"""

from __future__ import annotations

import json
import signal
import struct
import sys
import threading
from pathlib import Path

from mavlink_endpoint import ScriptedAutopilot


def px4_int(value: int) -> float:
    return struct.unpack("<f", struct.pack("<i", value))[0]


DEFAULTS = {"EKF2_EV_CTRL": px4_int(0), "SYS_HAS_GPS": px4_int(1), "EKF2_EVP_NOISE": 0.1}
TYPES = {"EKF2_EVP_NOISE": 9}
STORE = Path("params.json")


def main() -> int:
    vehicle = ScriptedAutopilot(f"udpout:127.0.0.1:{sys.argv[1]}")
    vehicle.param_types.update(TYPES)
    vehicle.params.update(DEFAULTS)
    if STORE.exists():
        vehicle.params.update(json.loads(STORE.read_text()))

    def store(command) -> None:
        if command.command == 245 and command.param1 == 1:
            STORE.write_text(json.dumps({n: v for n, v in vehicle.params.items()
                                         if v != DEFAULTS.get(n)}))

    vehicle.on_command = store
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    stop.wait()
    vehicle.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
