"""One flight as time series: what a bag holds and what the metrics and figures read.

A :class:`FlightRecord` is the common currency between the headless simulator
(:mod:`adaptive_smc.sim`), the bag writer/reader (:mod:`adaptive_smc.bag`) and the analysis
(:mod:`adaptive_smc.analysis`). Every array has one row per odometry sample (the controller is
event-driven: one command answers one odometry sample and carries its stamp), so all series
share the time base ``stamp_ns``.

Frames (REP-103): world = ENU, z up; body = ``base_link``, FLU. Quaternions are
``[w, x, y, z]`` (Hamilton), rotating body vectors into the world frame.

Topic ↔ field map (message types from ROS 2 common_interfaces; see ``docs/interfaces.md``):

============================== ============================== =====================================
topic                          type                           fields
============================== ============================== =====================================
``/odom``                      nav_msgs/Odometry              position_m, orientation_wxyz,
                                                              velocity_body_mps,
                                                              angular_velocity_body_radps
``/cmd/wrench``                geometry_msgs/WrenchStamped    force_body_n (force.z = collective
                                                              thrust), torque_body_nm
``/cmd/attitude``              geometry_msgs/QuaternionStamped attitude_reference_wxyz
``/controller/reference``      geometry_msgs/PoseStamped      reference_position_m,
                                                              attitude_reference_wxyz
``/controller/disturbance_estimate`` geometry_msgs/AccelStamped disturbance_estimate
``/plant/true_disturbance``    geometry_msgs/AccelStamped     true_disturbance
``/controller/sliding_surface`` geometry_msgs/TwistStamped    sliding_surface
============================== ============================== =====================================

The 6-vectors ``disturbance_estimate``/``true_disturbance`` are ordered
``[x, y, z, φ, θ, ψ]``: the first three in m/s² (world ENU), the last three in rad/s²
(Euler-angle accelerations, the paper's δ_φ, δ_θ, δ_ψ of Eq. (9)–(11)). ``sliding_surface`` is
S of Eq. (15), ordered the same way, in m/s and rad/s.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # its module compiles kernels: a bag reader or writer needs none of them
    from adaptive_smc.core.aerodynamics.wall_effect import WallParams

#: Series that a complete record holds, with their per-sample shape.
SERIES_SHAPES: dict[str, tuple[int, ...]] = {
    "position_m": (3,),
    "orientation_wxyz": (4,),
    "velocity_body_mps": (3,),
    "angular_velocity_body_radps": (3,),
    "reference_position_m": (3,),
    "attitude_reference_wxyz": (4,),
    "force_body_n": (3,),
    "torque_body_nm": (3,),
    "disturbance_estimate": (6,),
    "true_disturbance": (6,),
    "sliding_surface": (6,),
}


@dataclass
class FlightRecord:
    """Time series of one flight, one row per odometry sample.

    Attributes:
        name: unique flight name, e.g. ``"case3_wall_adaptive/flight03"``.
        case: flight-case name (the YAML's ``case.name``).
        formulation: ``"paper"`` or ``"cascaded"`` (brief §4), or ``""`` if unknown.
        seed: turbulence/noise seed of this flight (``-1`` if unknown).
        stamp_ns: (n,) int64 odometry stamps [ns], sim time from the flight start.
        series: the arrays named in :data:`SERIES_SHAPES`, each (n, k) float64. A series
            a bag did not contain is absent from the dict.
        meta: free-form JSON-able metadata (vehicle, case parameters, …).
    """

    name: str
    case: str
    formulation: str
    seed: int
    stamp_ns: np.ndarray
    series: dict[str, np.ndarray] = field(default_factory=dict)
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.stamp_ns = np.asarray(self.stamp_ns, dtype=np.int64)
        n = self.stamp_ns.shape[0]
        for key, value in self.series.items():
            if key not in SERIES_SHAPES:
                raise ValueError(f"FlightRecord.series: unknown series {key!r}; "
                                 f"allowed: {sorted(SERIES_SHAPES)}")
            arr = np.asarray(value, dtype=np.float64)
            if arr.shape != (n, *SERIES_SHAPES[key]):
                raise ValueError(f"FlightRecord.series[{key!r}]: shape {arr.shape}, "
                                 f"expected {(n, *SERIES_SHAPES[key])}")
            self.series[key] = arr

    @property
    def t_s(self) -> np.ndarray:
        """Sample times [s] relative to the first sample."""
        if self.stamp_ns.size == 0:
            return np.zeros(0)
        return (self.stamp_ns - self.stamp_ns[0]) * 1e-9

    def __len__(self) -> int:
        return int(self.stamp_ns.shape[0])

    def header(self) -> dict:
        """The scalar fields (everything except the arrays), for JSON metadata."""
        return {f.name: getattr(self, f.name) for f in fields(self)
                if f.name not in ("stamp_ns", "series")}


def wall_meta(wall: WallParams) -> dict | None:
    """A case's wall for a flight's ``meta["wall"]`` (the bag's scene draws it): its plane's
    point (x, y) [m] and normal, world ENU; None when the case has no wall."""
    return ({"point_m": list(wall.point_m), "normal": list(wall.normal)} if wall.enabled
            else None)
