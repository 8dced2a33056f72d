"""Ground contact on landing gear: touchdown, standing on the ground, and hard landings.

Without landing gear (the default, ``enabled = False``) any rotor hub below the ground plane
is a crash (:mod:`.simulator`), which is right for flights that must never touch the ground.
Take-off and landing need the vehicle to stand on its gear, so with ``enabled`` the plant
uses a kinematic contact — perfectly inelastic, with sticking friction — the ground model of
lightweight multirotor simulators (jMAVSim, ``DynamicObject.update``: on the ground the
velocity is stopped and the height clamped to the ground level):

* the gear touches when the body origin is less than ``gear_height_m`` above the ground plane
  (rigid gear below a level body; its tilt is ignored for the geometry);
* a touchdown faster than ``max_touchdown_speed_mps`` downwards, or with the body tilted by more
  than ``max_touchdown_tilt_rad``, is a **hard landing** — a crash, like a rotor striking the
  ground;
* otherwise the vehicle stands: height clamped to the gear, linear and angular velocity zero,
  attitude levelled keeping its heading; a step that begins and ends standing keeps its
  horizontal position (the sticking friction: a horizontal force within the step — turbulence
  near the ground — moved it ≈ 0.2 mm/s otherwise, 9 mm over a SITL boot on the ground;
  :func:`.simulator.step_flights` holds it). It lifts off as soon as the thrust (ground effect
  included) exceeds its weight, since then the next integration step carries it above the gear.

The two limits are **assumed**: 1.5 m/s is about twice PX4's default landing descent speed
(``MPC_LAND_SPEED`` = 0.7 m/s), i.e. clearly a fall rather than a landing; 0.5 rad (29°) of
tilt at contact puts the rotors of a 0.25-m-arm vehicle within a few centimetres of the ground.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..jit import kernel
from ..rotations import euler_from_quaternion

AIRBORNE, STANDING, HARD_LANDING = range(3)
"""Outcomes of :func:`resolve_ground_contact`."""


@dataclass(frozen=True)
class GroundContactParams:
    """Landing gear and what counts as a hard landing.

    Attributes:
        enabled: the vehicle has landing gear (else any ground contact is a crash).
        gear_height_m: height of the body origin above the ground when standing [m].
        max_touchdown_speed_mps: fastest downward speed of a touchdown that is not a crash [m/s].
        max_touchdown_tilt_rad: largest body tilt (angle of body z from world z) at a
            touchdown that is not a crash [rad].
    """

    enabled: bool = False
    gear_height_m: float = 0.1
    max_touchdown_speed_mps: float = 1.5
    max_touchdown_tilt_rad: float = 0.5


@kernel
def body_tilt_rad(x: float, y: float) -> float:
    """Angle between body z and world z [rad] of a unit quaternion ``[w, x, y, z]`` world←body
    (only its x and y components matter)."""
    return math.acos(min(max(1.0 - 2.0 * (x * x + y * y), -1.0), 1.0))


@kernel
def resolve_ground_contact(state: np.ndarray, ground_height_m: float, gear_height_m: float,
                           max_speed_mps: float, max_tilt_rad: float) -> int:
    """Apply the contact law (module docstring) to one flight with landing gear after an
    integration step.

    Args:
        state: (17,) rigid-body state, world ENU / body FLU; set standing in place (height
            clamped to the gear, velocities zero, attitude levelled keeping the heading ψ).
        ground_height_m, gear_height_m, max_speed_mps, max_tilt_rad: the flight's ground plane
            and :class:`GroundContactParams`.

    Returns:
        :data:`AIRBORNE`, :data:`STANDING` or :data:`HARD_LANDING` (a crash; state unchanged).
    """
    contact_z = ground_height_m + gear_height_m
    if not state[2] < contact_z:
        return AIRBORNE
    if -state[5] > max_speed_mps or body_tilt_rad(state[7], state[8]) > max_tilt_rad:
        return HARD_LANDING
    yaw = euler_from_quaternion(state[6], state[7], state[8], state[9])[2]  # ZYX heading ψ
    state[6], state[7], state[8], state[9] = math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)
    state[2] = contact_z
    state[3:6] = 0.0    # v
    state[10:13] = 0.0  # ω
    return STANDING
