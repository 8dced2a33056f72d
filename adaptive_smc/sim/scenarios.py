"""Flight scenarios of the controller comparison: the paper's two environments and beyond.

A :class:`Scenario` is an environment (the truth plant, including sensing), a reference and a
duration; the controller is chosen separately (:mod:`.controllers`), so every controller flies
exactly the same scenario. The paper's environments come from the shipped case files
(``config/case1_open_nonadaptive.yaml`` for open space, ``config/case2_wall_nonadaptive.yaml``
for the wall), and every other scenario changes one thing of one of them:

========================= ==================================================================
``open-dip``              paper §IV.B, case 1: open space, periodic dip into ground effect
``wall-dip``              paper §IV.B, cases 2/3: the same next to the wall (x = 0.8 m)
``takeoff-landing``       stand on the landing gear, climb to 0.3 m (in ground effect), hover,
                          descend and touch down (:class:`~adaptive_smc.core.trajectories.
                          TakeoffLanding`, :mod:`~adaptive_smc.core.plant.ground_contact`)
``wall-hover-<gap>``      hover at 1 m with a rotor-tip-to-wall gap of 0.15, 0.30, 0.45, 0.60 m
``gusts``                 hover at 1 m in open space in a 3 m/s wind with Dryden-like gusts
``along-wall``            a 3-D figure-eight along the wall, in and out of ground effect, the
                          distance swinging (:class:`~adaptive_smc.core.trajectories.AlongWall`)
``mass-0.8``/``mass-1.2`` ``wall-dip`` with the true mass ×0.8 / ×1.2 (the controllers keep the
                          nominal 0.8-kg model)
``vicon-dropouts``        ``wall-dip`` with odometry outages (Gilbert–Elliott bursts, 2 per s,
                          mean 50 ms: ≈ 9 % of the samples lost, the command held meanwhile)
``vicon-dropouts-long``   the same loss in longer bursts: 1 per s, mean 100 ms
``vicon-latency``         ``wall-dip`` with 30 ms of added transport delay
========================= ==================================================================

Wall distance. The sweep is in *rotor-tip gap*: distance from the wall plane to the tip of the
nearest rotor disc of the level vehicle at its reference, ``gap = d_centre − l − R`` (arm
l = 0.25 m, rotor radius R = 0.127 m). The paper's case (wall 0.8 m from the centre) has a gap
of 0.42 m. The wall model (:mod:`~adaptive_smc.core.aerodynamics.wall_effect`) evaluates hub
distances below ``min_distance_m`` = 0.3 m at 0.3 m, i.e. gaps below 0.17 m: at 0.15 m the
suction, inflow loss and wall turbulence are those of a 0.17-m gap — the model's strongest, not
its extrapolation — while the crash check (rotor disc touching the wall) uses the true distance,
so 0.15 m of drift toward the wall is a crash.

Gusts: MIL-F-8785C's low-altitude model (also MIL-HDBK-1797) for a 15-kt wind at 20 ft (moderate)
gives σ_w = 0.1 W_20 ≈ 0.77 m/s and, at 1 m height, σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4
≈ 1.5 m/s (h in ft); the gust time constant τ = L/V with L_u ≈ h/(0.177 + 0.000823 h)^1.2 ≈ 7 m
and V ≈ 3 m/s is ≈ 2 s. The vehicle feels the air only through its linear rotor drag
(0.1 N·s/m), so the gusts are a mild disturbance for this plant (σ ≈ 0.2 m/s²).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cache

import numpy as np

from ..core.aerodynamics.turbulence import GustParams
from ..core.plant.ground_contact import GroundContactParams
from ..core.plant.sensors import DropoutSchedule, SensorParams
from ..core.plant.simulator import PlantParams
from ..core.trajectories import AlongWall, Hover, TakeoffLanding, Trajectory
from ..params.case_file import load_case
from ..resources import paper_case_files

GROUPS = ("paper", "ground", "wall", "wind", "model", "sensing")
"""Scenario groups: the paper's environments; ground effect with touchdowns; wall distance and
paths along the wall; wind; a model (mass) error; odometry dropouts and latency."""

WALL_GAPS_M = (0.15, 0.30, 0.45, 0.60)
"""Rotor-tip-to-wall gaps of the hover sweep [m]."""

MASS_FACTORS = (0.8, 1.2)
"""True mass / the controllers' model mass of the mass-error scenarios."""

HOVER_HEIGHT_M = 1.0
"""Height of the hover scenarios [m] (out of ground effect: +1.5 % at 1 m)."""

DROPOUTS = {"vicon-dropouts": (2.0, 0.05), "vicon-dropouts-long": (1.0, 0.1)}
"""Dropout scenarios: (outages per second, mean outage length [s]); both lose ≈ 9 % of the
samples, in bursts of 5 and of 10 samples on average."""

DROPOUT_SEED = 0
ADDED_LATENCY_S = 0.03


@dataclass(frozen=True)
class Scenario:
    """One environment + reference + duration, flown by every controller.

    Attributes:
        name: identifier (letters, digits, ``.``, ``-``).
        description: one line for tables.
        plant: the truth plant, sensing included.
        trajectory: the reference.
        duration_s: flight length [s].
        group: what the scenario varies, one of :data:`GROUPS`.
    """

    name: str
    description: str
    plant: PlantParams
    trajectory: Trajectory
    duration_s: float
    group: str

    @property
    def near_wall(self) -> bool:
        """Whether the scenario has a wall."""
        return self.plant.wall.enabled


def wall_x_for_gap_m(gap_m: float, plant: PlantParams, centre_x_m: float = 0.0) -> float:
    """x of a wall (normal −x) whose plane is ``gap_m`` from the nearest rotor tip of the level
    vehicle centred at ``centre_x_m`` (rotor 1 on +x): ``centre + l + R + gap`` [m]."""
    v = plant.vehicle
    return centre_x_m + v.arm_length_m + v.rotor_radius_m + gap_m


def _hover(plant: PlantParams, **changes) -> tuple[PlantParams, Hover]:
    """``plant`` starting at rest at the hover point, and the hover reference."""
    position = (0.0, 0.0, HOVER_HEIGHT_M)
    return replace(plant, initial_position_m=position, **changes), Hover(position_m=position)


def _start_at(plant: PlantParams, trajectory: Trajectory) -> PlantParams:
    """``plant`` starting at the reference's first point (at rest, level)."""
    start = trajectory.sample(np.zeros(1)).position_m[0]
    return replace(plant, initial_position_m=tuple(float(v) for v in start))


def longest_outage_s(sensor: SensorParams, duration_s: float) -> float:
    """Longest run of lost samples of ``sensor``'s dropout schedule within ``duration_s`` [s]
    (the schedule is the same for every flight of a scenario)."""
    schedule = DropoutSchedule(sensor)
    longest = run = 0
    for _ in range(round(duration_s * sensor.rate_hz)):
        run = run + 1 if schedule.lost() else 0
        longest = max(longest, run)
    return longest / sensor.rate_hz


@cache
def scenarios() -> dict[str, Scenario]:
    """Every scenario by name, in table order (see the module docstring)."""
    case_open, case_wall = (load_case(p) for p in paper_case_files()[:2])
    open_plant, wall_plant = case_open.plant, case_wall.plant
    dip = case_wall.trajectory
    out = [
        Scenario("open-dip", "paper case 1: open space, periodic dip into ground effect",
                 open_plant, case_open.trajectory, case_open.duration_s, "paper"),
        Scenario("wall-dip", "paper cases 2/3: the periodic dip 0.42 m (tip gap) from the wall",
                 wall_plant, dip, case_wall.duration_s, "paper"),
    ]
    landing = TakeoffLanding()
    gear = GroundContactParams(enabled=True, gear_height_m=landing.ground_z_m)
    out.append(Scenario(
        "takeoff-landing", "take off from the gear, hover at 0.3 m in ground effect, land",
        _start_at(replace(open_plant, ground_contact=gear), landing), landing,
        landing.touchdown_s + 4.0, "ground"))
    for gap in WALL_GAPS_M:
        wall = replace(wall_plant.wall, point_m=(wall_x_for_gap_m(gap, wall_plant), 0.0))
        plant, hover = _hover(wall_plant, wall=wall)
        out.append(Scenario(f"wall-hover-{gap:.2f}", f"hover at 1 m, rotor tip {gap:.2f} m "
                            "from the wall", plant, hover, 40.0, "wall"))
    gusts = GustParams(enabled=True, mean_wind_mps=(3.0, 0.0, 0.0),
                       intensity_mps=(1.5, 1.5, 0.77), correlation_time_s=2.0)
    plant, hover = _hover(open_plant, gusts=gusts)
    out.append(Scenario("gusts", "hover at 1 m in a 3 m/s wind with gusts (σ 1.5 m/s)",
                        plant, hover, 40.0, "wind"))
    along = AlongWall(wall_point_m=wall_plant.wall.point_m, wall_normal=wall_plant.wall.normal)
    out.append(Scenario("along-wall", "3-D figure-eight along the wall, tip gap 0.32–0.52 m, "
                        "0.3–0.9 m high", _start_at(wall_plant, along), along, 40.0, "wall"))
    for factor in MASS_FACTORS:
        vehicle = replace(wall_plant.vehicle, mass_kg=wall_plant.vehicle.mass_kg * factor)
        out.append(Scenario(f"mass-{factor:.1f}", f"wall-dip, true mass ×{factor:.1f} "
                            "(controllers keep the nominal model)",
                            replace(wall_plant, vehicle=vehicle), dip, case_wall.duration_s,
                            "model"))
    for name, (rate_hz, mean_s) in DROPOUTS.items():
        sensor = replace(wall_plant.sensor, dropout_rate_hz=rate_hz, dropout_mean_s=mean_s,
                         dropout_seed=DROPOUT_SEED)
        lost = DropoutSchedule(sensor).lost_fraction
        longest = longest_outage_s(sensor, case_wall.duration_s)
        out.append(Scenario(name, f"wall-dip, odometry outages {rate_hz:g}/s of mean "
                            f"{1000 * mean_s:.0f} ms (≈ {100 * lost:.0f} % lost, longest "
                            f"{1000 * longest:.0f} ms; command held)",
                            replace(wall_plant, sensor=sensor), dip, case_wall.duration_s,
                            "sensing"))
    sensor = replace(wall_plant.sensor, delay_s=wall_plant.sensor.delay_s + ADDED_LATENCY_S)
    out.append(Scenario("vicon-latency", f"wall-dip, +{1000 * ADDED_LATENCY_S:.0f} ms "
                        "odometry latency", replace(wall_plant, sensor=sensor), dip,
                        case_wall.duration_s, "sensing"))
    return {s.name: s for s in out}
