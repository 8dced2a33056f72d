"""Wall effect: suction toward a vertical wall and moments from unequal rotor inflow.

No closed-form wall-effect law is standard, so this is an *assumed* model, shaped after what
experiments report and with every coefficient a parameter (see ``docs/models.md``):

* Near a vertical wall the recirculating downwash lowers the pressure between rotor and wall
  and the vehicle is sucked toward it. Yang et al. ("Wall Inspector: quadrotor control in
  wall-proximity through model compensation", arXiv:2509.21496, 2025) identify a suction force
  that grows with rotor speed (i.e. thrust) and with decreasing wall distance; the experimental
  study "Experimental evaluation of wall effect for small-scale multi-rotors" (Free University of
  Bozen-Bolzano) likewise reports forces and moments that grow as the distance shrinks.
* The rotor nearest the wall sees a disturbed inflow and loses thrust relative to the far
  rotor, which tilts the vehicle toward the wall (a moment the paper names δ_φ, δ_θ, Fig. 2).

Assumed law, per rotor i with hub distance ``d_i`` to the wall plane (clamped ≥ ``min_distance_m``)
and proximity ``p_i = (R / d_i)²`` (the inverse-square decay of the image-rotor models used for
the ground effect, applied sideways):

    thrust gain        k_i = 1 − c_inflow · p_i
    suction force      F_s = −n̂ · c_suction · Σ_i F_i p_i          (world, toward the wall)

``n̂`` is the wall's unit normal pointing into the free space. The turbulence model
(:mod:`.turbulence`) takes ``Σ_i p_i`` as its wall-proximity measure. Default coefficients are
*assumed*, not measured: calibrated (``docs/models.md``, "Calibration") as the strongest that
never sucked a non-adaptive flight into the wall, which makes the near-wall x/y error 3–7×
the open-space one.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..jit import kernel


@dataclass(frozen=True)
class WallParams:
    """A vertical wall and its aerodynamic coefficients.

    Attributes:
        enabled: whether the wall exists.
        point_m: (x, y) of any point on the wall plane, world ENU [m].
        normal: horizontal unit normal (x, y) pointing from the wall into the free space.
        suction_coefficient: c_suction (dimensionless).
        inflow_coefficient: c_inflow (dimensionless).
        min_distance_m: rotor-hub distances below this are evaluated at this distance [m].
    """

    enabled: bool = False
    point_m: tuple[float, float] = (0.8, 0.0)
    normal: tuple[float, float] = (-1.0, 0.0)
    suction_coefficient: float = 1.0
    inflow_coefficient: float = 0.03
    min_distance_m: float = 0.3


@kernel
def rotor_wall_distance_m(x_m: float, y_m: float, point_x_m: float, point_y_m: float,
                          normal_x: float, normal_y: float) -> float:
    """Signed distance of a rotor hub at (x, y) to the wall plane through ``point`` with unit
    normal ``normal`` (world ENU); positive on the free side [m]."""
    return (x_m - point_x_m) * normal_x + (y_m - point_y_m) * normal_y


@kernel
def wall_proximity(distance_m: float, rotor_radius_m: float, min_distance_m: float) -> float:
    """Proximity ``p_i = (R/d_i)²`` of one rotor, ``d_i`` clamped ≥ ``min_distance_m``."""
    d = max(distance_m, min_distance_m)
    return (rotor_radius_m / d) ** 2


@kernel
def wall_thrust_gain(proximity: float, inflow_coefficient: float) -> float:
    """Thrust gain ``k_i = 1 − c_inflow p_i`` of one rotor, kept ≥ 0."""
    return max(1.0 - inflow_coefficient * proximity, 0.0)


@kernel
def wall_suction_force_n(proximity_weighted_thrust_n: float, suction_coefficient: float,
                         normal_x: float, normal_y: float) -> tuple[float, float]:
    """Suction force ``F_s = −n̂ c_suction Σ_i F_i p_i`` (x, y) in world ENU [N], toward the
    wall and horizontal, from ``Σ_i F_i p_i`` (rotor thrusts times proximities) [N]."""
    magnitude = suction_coefficient * proximity_weighted_thrust_n
    return -normal_x * magnitude, -normal_y * magnitude
