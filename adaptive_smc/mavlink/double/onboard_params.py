"""The simulated autopilot's own parameters, as the MAVLink parameter protocol exposes them.

PARAM_REQUEST_READ / PARAM_REQUEST_LIST / PARAM_SET are answered with PARAM_VALUE
(https://mavlink.io/en/services/parameter.html). Only the parameters whose behaviour the double
imitates exist; their values take effect at once (the flight logic reads them from here).
Integers are sent C-cast into the float ``param_value`` (``MAV_PARAM_TYPE_INT32``, 8 → 8.0), as
ArduPilot does (PX4 would send them byte-wise; the one PX4 parameter here is a float).

ArduPilot (``ArduCopter/Parameters.cpp``, ``libraries/AC_WPNav/AC_WPNav.cpp``):

* ``GUID_OPTIONS`` (int) — bit 3 (8): SET_ATTITUDE_TARGET thrust is thrust, not a climb rate;
* ``GUID_TIMEOUT`` [s] — no attitude target for this long → level, hold altitude (range 0.1–5);
* ``WPNAV_SPEED_UP`` / ``WPNAV_SPEED_DN`` [cm/s] — climb / descent rate that thrust 1 / 0 means
  in climb-rate mode (defaults 250 / 150).

PX4 (``src/modules/commander/commander_params.c``): ``COM_OF_LOSS_T`` [s] — offboard
proof-of-life timeout (range 0–60).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .params import VehicleDoubleParams

MAV_PARAM_TYPE_INT32 = 6
MAV_PARAM_TYPE_REAL32 = 9


@dataclass
class OnboardParameter:
    """One parameter: name (≤ 16 characters), value, integer or float, allowed range."""

    name: str
    value: float
    integer: bool
    low: float
    high: float

    @property
    def mav_type(self) -> int:
        """Its ``MAV_PARAM_TYPE``."""
        return MAV_PARAM_TYPE_INT32 if self.integer else MAV_PARAM_TYPE_REAL32


class OnboardParameters:
    """Name → :class:`OnboardParameter`, in a fixed order (the PARAM_VALUE ``param_index``)."""

    def __init__(self, entries: list[OnboardParameter]) -> None:
        self._entries = entries
        self._by_name = {p.name: p for p in entries}

    @classmethod
    def for_autopilot(cls, params: VehicleDoubleParams) -> OnboardParameters:
        """The table of ``params.autopilot``, initial values from ``params``."""
        if params.autopilot == "ardupilot":
            return cls([
                OnboardParameter("GUID_OPTIONS", float(params.guided_options), True, 0, 2**31 - 1),
                OnboardParameter("GUID_TIMEOUT", params.guided_timeout_s, False, 0.1, 5.0),
                OnboardParameter("WPNAV_SPEED_UP", 250.0, False, 10.0, 1000.0),
                OnboardParameter("WPNAV_SPEED_DN", 150.0, False, 10.0, 500.0),
            ])
        return cls([OnboardParameter("COM_OF_LOSS_T", params.offboard_loss_timeout_s, False,
                                     0.0, 60.0)])

    def __len__(self) -> int:
        return len(self._entries)

    def __iter__(self):
        return iter(self._entries)

    def index(self, name: str) -> int:
        """Position of ``name`` in the table (``KeyError`` if unknown)."""
        return self._entries.index(self._by_name[name])

    def find(self, name: str = "", index: int = -1) -> OnboardParameter | None:
        """The parameter called ``name``, or (``index`` ≥ 0) at ``index``; None if none."""
        if index >= 0:
            return self._entries[index] if index < len(self._entries) else None
        return self._by_name.get(name)

    def get(self, name: str) -> float:
        """Current value of ``name`` (``KeyError`` if unknown)."""
        return self._by_name[name].value

    def set(self, name: str, value: float) -> OnboardParameter | None:
        """Set ``name`` (rounded for integers, clamped to its range, as the autopilots do);
        the parameter, or None when the name is unknown or the value not finite."""
        param = self._by_name.get(name)
        if param is None or not math.isfinite(value):
            return None
        value = float(round(value)) if param.integer else float(value)
        param.value = min(max(value, param.low), param.high)
        return param
