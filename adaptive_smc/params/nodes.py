"""The parameter tables of the nodes (``plant``, ``controller``) and of a flight case.

Names are the dotted leaves of the core dataclasses; see :mod:`.schema`. ``docs/parameters.md``
is generated from these tables (``adaptive-smc params --markdown``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from ..core.aerodynamics.ground_effect import GROUND_EFFECT_MODELS
from ..core.controllers.adaptation import LEAKAGES
from ..core.controllers.asmc import FORMULATIONS, NN_INPUTS, ControllerParams
from ..core.plant.simulator import PlantParams
from ..core.trajectories import (
    AlongWall,
    HoldThenDip,
    Hover,
    Lissajous,
    PeriodicDip,
    Step,
    TakeoffLanding,
)
from .schema import ParameterError, ParamSpec, build, coerce, flatten

REFERENCE_KINDS = ("periodic_dip", "hover", "step", "lissajous", "takeoff_landing", "along_wall",
                   "hold_dip")


@dataclass(frozen=True)
class ReferenceParams:
    """Which reference the controller tracks when no ``reference`` topic is published."""

    kind: str = "periodic_dip"
    periodic_dip: PeriodicDip = field(default_factory=PeriodicDip)
    hover: Hover = field(default_factory=Hover)
    step: Step = field(default_factory=Step)
    lissajous: Lissajous = field(default_factory=Lissajous)
    takeoff_landing: TakeoffLanding = field(default_factory=TakeoffLanding)
    along_wall: AlongWall = field(default_factory=AlongWall)
    hold_dip: HoldThenDip = field(default_factory=HoldThenDip)

    def trajectory(self) -> (PeriodicDip | Hover | Step | Lissajous | TakeoffLanding | AlongWall
                             | HoldThenDip):
        """The selected trajectory."""
        return getattr(self, self.kind)


@dataclass(frozen=True)
class ControllerNodeParams:
    """Controller node: the ASMC tunables (top level) plus its built-in reference."""

    controller: ControllerParams = field(default_factory=ControllerParams)
    reference: ReferenceParams = field(default_factory=ReferenceParams)


def _pos(description: str, high: float = 1e6, read_only: bool = False) -> ParamSpec:
    return ParamSpec(description, low=0.0, high=high, low_exclusive=True, read_only=read_only)


def _nonneg(description: str, high: float = 1e6, read_only: bool = False) -> ParamSpec:
    return ParamSpec(description, low=0.0, high=high, read_only=read_only)


def _any(description: str, bound: float = 1e3) -> ParamSpec:
    return ParamSpec(description, low=-bound, high=bound)


_BOOL = ParamSpec("switch")

VEHICLE_SPECS = {
    "mass_kg": _pos("mass m [kg]", 100.0, read_only=True),
    "arm_length_m": _pos("arm length l, centre to rotor hub [m]", 5.0, read_only=True),
    "inertia_kgm2": _pos("principal moments of inertia (J_x, J_y, J_z) [kg·m²]", 100.0, True),
    "moment_ratio_m": _pos("force-to-moment ratio ρ [m]", 1.0, read_only=True),
    "rotor_radius_m": _pos("propeller radius R [m]", 2.0, read_only=True),
    "rotor_thrust_min_n": _nonneg("lowest thrust per rotor [N]", 1e3, read_only=True),
    "rotor_thrust_max_n": _pos("highest thrust per rotor [N]", 1e3, read_only=True),
    "motor_time_constant_s": _pos("first-order motor lag τ_m [s]", 1.0, read_only=True),
}

PLANT_SPECS: dict[str, ParamSpec] = {
    **{f"vehicle.{k}": v for k, v in VEHICLE_SPECS.items()},
    "ground_effect.model": ParamSpec("ground-effect law", choices=GROUND_EFFECT_MODELS),
    "ground_effect.ground_height_m": _any("world z of the ground plane [m]"),
    "ground_effect.body_coefficient": _nonneg("K_b of Sanchez-Cuevas et al. 2017 [-]", 10.0),
    "ground_effect.max_gain": ParamSpec("clamp of T_IGE/T_OGE [-]", low=1.0, high=3.0),
    "ground_effect.min_height_m": _pos("rotor heights below this use this [m]", 1.0),
    "wall.enabled": ParamSpec("whether the vertical wall exists"),
    "wall.point_m": _any("(x, y) of a point on the wall plane, world ENU [m]"),
    "wall.normal": ParamSpec("wall normal (x, y) into the free space (normalised) [-]",
                             low=-1.0, high=1.0),
    "wall.suction_coefficient": _nonneg("suction coefficient c_suction [-]", 10.0),
    "wall.inflow_coefficient": _nonneg("inflow thrust-loss coefficient c_inflow [-]", 1.0),
    "wall.min_distance_m": _pos("hub distances below this use this [m]", 5.0),
    "turbulence.enabled": ParamSpec("near-wall/near-ground turbulence switch"),
    "turbulence.correlation_time_s": _pos("turbulence OU time constant [s]", 100.0),
    "turbulence.base_intensity": _nonneg(
        "σ_0 per axis (x, y, z m/s²; roll, pitch, yaw rad/s²)", 100.0),
    "turbulence.wall_intensity": _nonneg("σ_wall per axis, × Σ wall proximity", 100.0),
    "turbulence.ground_intensity": _nonneg("σ_ground per axis, × (ground gain − 1)", 100.0),
    "gusts.enabled": ParamSpec("wind gusts switch"),
    "gusts.mean_wind_mps": _any("mean wind, world ENU [m/s]", 30.0),
    "gusts.intensity_mps": _nonneg("gust σ per axis [m/s]", 20.0),
    "gusts.correlation_time_s": _pos("gust OU time constant L/V [s]", 1e3),
    "ground_contact.enabled": ParamSpec("landing gear: stand on the ground instead of crashing"),
    "ground_contact.gear_height_m": _pos("body origin above the ground when standing [m]", 2.0,
                                         read_only=True),
    "ground_contact.max_touchdown_speed_mps": _pos("fastest downward touchdown that is not a "
                                                   "crash [m/s]", 20.0),
    "ground_contact.max_touchdown_tilt_rad": _pos("largest tilt at touchdown that is not a "
                                                  "crash [rad]", math.pi),
    "drag_nspm": _nonneg("linear body drag (d_x, d_y, d_z) [N·s/m]", 10.0),
    "physics_rate_hz": ParamSpec("RK4 integration rate [Hz]", low=500.0, high=20000.0,
                                 read_only=True),
    "sensor.rate_hz": ParamSpec("odometry (Vicon) rate [Hz]", low=1.0, high=2000.0,
                                read_only=True),
    "sensor.position_noise_m": _nonneg("position noise σ_p [m]", 1.0),
    "sensor.attitude_noise_rad": _nonneg("attitude noise σ_att per axis [rad]", 1.0),
    "sensor.gyro_noise_radps": _nonneg("gyro noise σ_ω [rad/s]", 10.0),
    "sensor.delay_s": _nonneg("transport delay, measurement to controller [s]", 1.0,
                              read_only=True),
    "sensor.dropout_rate_hz": _nonneg("odometry outages per second (Gilbert–Elliott bursts; "
                                      "0 = none) [1/s]", 100.0, read_only=True),
    "sensor.dropout_mean_s": _pos("mean odometry outage length [s]", 60.0, read_only=True),
    "sensor.dropout_seed": ParamSpec("seed of the outage schedule", low=0, high=2**31 - 1,
                                     read_only=True),
    "sensor.pose_only": ParamSpec("the mocap gives the pose only: velocity and angular rate "
                                  "estimated from it (α–β trackers, as the mocap_odometry "
                                  "node) instead of the finite difference and the gyro",
                                  read_only=True),
    "initial_position_m": _any("start position, world ENU [m]"),
    "initial_yaw_rad": ParamSpec("start yaw [rad]", low=-math.pi, high=math.pi),
    "constant_force_world_n": _any("constant unknown force, world ENU [N]", 100.0),
    "constant_torque_body_nm": _any("constant unknown moment, body FLU [N·m]", 10.0),
}

_SIX = "(x, y, z, roll, pitch, yaw)"
CONTROLLER_SPECS: dict[str, ParamSpec] = {
    "formulation": ParamSpec("ASMC formulation (docs/control-law.md)", choices=FORMULATIONS,
                             read_only=True),
    "adaptive": ParamSpec("run the NN adaptation (flight case 3) or not (cases 1, 2)"),
    **{f"vehicle.{k}": v for k, v in VEHICLE_SPECS.items()},
    "surface_slope": _pos(f"K of S = ė + K e, {_SIX} [1/s]", 100.0),
    "reaching_gain": _nonneg(f"C1 {_SIX} [1/s]", 100.0),
    "switching_gain": _nonneg(f"C2 {_SIX} [m/s², rad/s²]", 100.0),
    "boundary_layer": _pos(f"Φ of sat(S/Φ) {_SIX} [m/s, rad/s]", 100.0),
    "tilt_kp": _nonneg("paper formulation: x/y position gain k_p [1/s²]", 100.0),
    "tilt_kd": _nonneg("paper formulation: x/y velocity gain k_d [1/s]", 100.0),
    "max_tilt_rad": _pos("limit of the tilt reference [rad]", 1.2),
    "min_tilt_cos": _pos("guard on cos φ cos θ in G⁻¹ [-]", 1.0),
    "rbf.n_neurons": ParamSpec("neurons N", low=1, high=1000, read_only=True),
    "rbf.input": ParamSpec("network input", choices=NN_INPUTS, read_only=True),
    "rbf.width": _pos("Gaussian width σ, normalised units [-]", 100.0, read_only=True),
    "rbf.velocity_range_mps": _pos("centre box half-width for velocities [m/s]", 100.0, True),
    "rbf.rate_range_radps": _pos("centre box half-width for Euler rates [rad/s]", 100.0, True),
    "rbf.position_low_m": ParamSpec("centre box low corner for position [m]", low=-1e3,
                                    high=1e3, read_only=True),
    "rbf.position_high_m": ParamSpec("centre box high corner for position [m]", low=-1e3,
                                     high=1e3, read_only=True),
    "rbf.bias": ParamSpec("a constant bias neuron after the N Gaussians (an integral of S "
                          "at adaptation.bias_rate)", read_only=True),
    "adaptation.rate": _nonneg(f"γ of λ̂̇ = γ H Sᵀ {_SIX}", 1e4),
    "adaptation.sigma_modification": _nonneg(
        "leak σ [1/s] (e_modification: per unit |S|)", 100.0),
    "adaptation.bias_rate": _nonneg(f"γ_b of the bias neuron (rbf.bias) {_SIX}", 1e4),
    "adaptation.prediction_weight": _nonneg(
        f"κ of composite adaptation (0: off; docs/control-law.md) {_SIX} [s]", 1e4),
    "adaptation.prediction_filter_radps": _pos("λ_f of the prediction filter W [rad/s]", 1e4),
    "adaptation.prediction_filter_order": ParamSpec(
        "stages n of the prediction filter W = (λ_f/(p + λ_f))ⁿ", low=1, high=4),
    "adaptation.leakage": ParamSpec("leak of the update law (docs/control-law.md)",
                                    choices=LEAKAGES),
    "adaptation.leak_start": ParamSpec("switching_sigma: no leak while ‖λ̂_j‖ ≤ this × λ_max",
                                       low=0.0, high=1.0, low_exclusive=True),
    "adaptation.weight_bound": _pos(f"projection bound ‖λ̂_j‖ ≤ λ_max {_SIX}", 1e6),
    "adaptation.dead_zone": ParamSpec("adapt on S − Φ sat(S/Φ) (dead zone) instead of S"),
    "max_dt_s": _pos("longest adaptation step integrated [s]", 1.0),
}

REFERENCE_SPECS: dict[str, ParamSpec] = {
    "kind": ParamSpec("reference trajectory", choices=REFERENCE_KINDS),
    "periodic_dip.x_m": _any("x reference [m]"),
    "periodic_dip.y_m": _any("y reference [m]"),
    "periodic_dip.z_low_m": _any("lowest height [m]"),
    "periodic_dip.z_high_m": _any("highest height [m]"),
    "periodic_dip.period_s": _pos("dip period [s]", 1e4),
    "periodic_dip.yaw_rad": _any("heading [rad]", math.pi),
    "hover.position_m": _any("hover position [m]"),
    "hover.yaw_rad": _any("heading [rad]", math.pi),
    "step.start_m": _any("start position [m]"),
    "step.end_m": _any("end position [m]"),
    "step.time_s": _nonneg("step start time [s]", 1e5),
    "step.rise_s": _pos("quintic rise time [s]", 1e3),
    "step.yaw_rad": _any("heading [rad]", math.pi),
    "lissajous.centre_m": _any("centre [m]"),
    "lissajous.amplitude_m": _nonneg("amplitude per axis [m]", 100.0),
    "lissajous.frequency_hz": _nonneg("frequency per axis [Hz]", 10.0),
    "lissajous.phase_rad": _any("phase per axis [rad]", 2 * math.pi),
    "lissajous.yaw_rad": _any("heading [rad]", math.pi),
    "takeoff_landing.x_m": _any("x position [m]"),
    "takeoff_landing.y_m": _any("y position [m]"),
    "takeoff_landing.ground_z_m": _any("standing height (gear over ground) [m]"),
    "takeoff_landing.hover_z_m": _any("hover height [m]"),
    "takeoff_landing.start_s": _nonneg("time on the ground before the climb [s]", 1e5),
    "takeoff_landing.climb_s": _pos("quintic climb time [s]", 1e3),
    "takeoff_landing.hover_s": _nonneg("hover time [s]", 1e5),
    "takeoff_landing.descent_s": _pos("quintic descent time [s]", 1e3),
    "takeoff_landing.yaw_rad": _any("heading [rad]", math.pi),
    "along_wall.wall_point_m": _any("(x, y) of a point on the wall plane, world ENU [m]"),
    "along_wall.wall_normal": ParamSpec("wall normal (x, y) into the free space [-]", low=-1.0,
                                        high=1.0),
    "along_wall.distance_m": _pos("centre distance from the wall [m]", 100.0),
    "along_wall.distance_amplitude_m": _nonneg("distance swing [m]", 100.0),
    "along_wall.distance_hz": _nonneg("distance swing frequency [Hz]", 10.0),
    "along_wall.along_amplitude_m": _nonneg("excursion along the wall [m]", 100.0),
    "along_wall.along_hz": _nonneg("along-wall frequency [Hz]", 10.0),
    "along_wall.height_m": _any("centre height [m]"),
    "along_wall.height_amplitude_m": _nonneg("height swing [m]", 100.0),
    "along_wall.height_hz": _nonneg("height frequency [Hz]", 10.0),
    "along_wall.yaw_rad": _any("heading [rad]", math.pi),
    "hold_dip.x_m": _any("x reference [m]"),
    "hold_dip.y_m": _any("y reference [m]"),
    "hold_dip.hold_z_m": _any("hold height [m]"),
    "hold_dip.hold_s": _nonneg("hold time [s]", 1e5),
    "hold_dip.transition_s": _pos("quintic from the hold to the dip's lowest point [s]", 1e3),
    "hold_dip.z_low_m": _any("lowest dip height [m]"),
    "hold_dip.z_high_m": _any("highest dip height [m]"),
    "hold_dip.period_s": _pos("dip period [s]", 1e4),
    "hold_dip.dip_s": _nonneg("dip duration [s]", 1e5),
    "hold_dip.yaw_rad": _any("heading [rad]", math.pi),
}


def _check_plant(p: PlantParams) -> None:
    v = p.vehicle
    if v.rotor_thrust_min_n >= v.rotor_thrust_max_n:
        raise ParameterError("vehicle.rotor_thrust_min_n: must be < vehicle.rotor_thrust_max_n "
                             f"({v.rotor_thrust_max_n:g})")
    if 4 * v.rotor_thrust_max_n <= v.hover_thrust_n:
        raise ParameterError(f"vehicle.rotor_thrust_max_n: {v.rotor_thrust_max_n:g} N cannot lift "
                             f"{v.mass_kg:g} kg; allowed: > {v.hover_thrust_n / 4:.3f}")
    if math.hypot(*p.wall.normal) < 1e-6:
        raise ParameterError("wall.normal: must not be the zero vector")
    ratio = p.physics_rate_hz / p.sensor.rate_hz
    if abs(ratio - round(ratio)) > 1e-9:
        raise ParameterError(f"sensor.rate_hz: {p.sensor.rate_hz:g} must divide physics_rate_hz "
                             f"({p.physics_rate_hz:g})")


def _check_controller(p: ControllerNodeParams) -> None:
    c = p.controller
    if any(lo >= hi for lo, hi in zip(c.rbf.position_low_m, c.rbf.position_high_m)):
        raise ParameterError("rbf.position_low_m: every element must be < rbf.position_high_m")
    if c.vehicle.rotor_thrust_min_n >= c.vehicle.rotor_thrust_max_n:
        raise ParameterError("vehicle.rotor_thrust_min_n: must be < vehicle.rotor_thrust_max_n")
    for name in ("periodic_dip", "hold_dip"):
        dip = getattr(p.reference, name)
        if dip.z_low_m >= dip.z_high_m:
            raise ParameterError(f"reference.{name}.z_low_m: must be < z_high_m "
                                 f"({dip.z_high_m:g})")
    if math.hypot(*p.reference.along_wall.wall_normal) < 1e-6:
        raise ParameterError("reference.along_wall.wall_normal: must not be the zero vector")


@dataclass(frozen=True)
class NodeSchema:
    """A node's parameter table: dotted names → specs, over a root dataclass.

    Attributes:
        node: node name (the YAML section).
        default: root dataclass with the defaults.
        specs: dotted name → spec, names as the node declares them.
        prefix_map: maps a declared-name prefix to the path inside ``default`` (the controller
            node declares ``formulation``, stored at ``controller.formulation``).
        check: cross-field validation of the built root.
    """

    node: str
    default: Any
    specs: Mapping[str, ParamSpec]
    prefix_map: Mapping[str, str] = field(default_factory=dict)
    check: Callable[[Any], None] | None = None

    def _internal(self, name: str) -> str:
        for declared, internal in self.prefix_map.items():  # first matching prefix wins
            if name.startswith(declared):
                return internal + name[len(declared):]
        return name

    def defaults(self) -> dict[str, Any]:
        """Declared name → default value."""
        inner = flatten(self.default)
        return {name: inner[self._internal(name)] for name in self.specs}

    def build(self, values: Mapping[str, Any], context: str = "") -> Any:
        """Validated root dataclass from declared-name ``values`` (unknown names raise)."""
        unknown = sorted(set(values) - set(self.specs))
        if unknown:
            raise ParameterError(f"{unknown[0]}: unknown parameter of node '{self.node}'"
                                 + (f" ({context})" if context else ""))
        where = f" ({context})" if context else ""
        defaults = self.defaults()
        internal = {}
        for name, value in values.items():  # validated under the declared name
            try:
                internal[self._internal(name)] = coerce(name, value, defaults[name],
                                                        self.specs[name])
            except ParameterError as exc:
                raise ParameterError(f"{exc}{where}") from None
        internal_specs = {self._internal(k): s for k, s in self.specs.items()}
        root = build(self.default, internal, internal_specs, context)
        if self.check is not None:
            try:
                self.check(root)
            except ParameterError as exc:
                raise ParameterError(f"{exc}" + (f" ({context})" if context else "")) from None
        return root

    def split_known(self, values: Mapping[str, Any]) -> tuple[dict[str, Any], list[str]]:
        """(known values, sorted unknown names)."""
        known = {k: v for k, v in values.items() if k in self.specs}
        return known, sorted(k for k in values if k not in self.specs)


PLANT_SCHEMA = NodeSchema("plant", PlantParams(), PLANT_SPECS, check=_check_plant)
CONTROLLER_SCHEMA = NodeSchema(
    "controller", ControllerNodeParams(),
    {**CONTROLLER_SPECS, **{f"reference.{k}": v for k, v in REFERENCE_SPECS.items()}},
    prefix_map={"reference.": "reference.", "": "controller."}, check=_check_controller)

__all__ = ["CONTROLLER_SCHEMA", "PLANT_SCHEMA", "ControllerNodeParams", "NodeSchema",
           "ReferenceParams"]
