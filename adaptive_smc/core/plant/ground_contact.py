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
  attitude levelled keeping its heading. It lifts off as soon as the thrust (ground effect
  included) exceeds its weight, since then the next integration step carries it above the gear.

The two limits are **assumed**: 1.5 m/s is about twice PX4's default landing descent speed
(``MPC_LAND_SPEED`` = 0.7 m/s), i.e. clearly a fall rather than a landing; 0.5 rad (29°) of
tilt at contact puts the rotors of a 0.25-m-arm vehicle within a few centimetres of the ground.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .rigid_body import OMEGA, QUAT, VEL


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


@dataclass
class ContactResult:
    """Outcome of :func:`resolve_ground_contact` for B flights.

    Attributes:
        state: (B, 17) state after the contact (a copy where anything changed).
        standing: (B,) the vehicle stands on its gear.
        hard_landing: (B,) the gear touched too fast or too tilted (a crash).
    """

    state: np.ndarray
    standing: np.ndarray
    hard_landing: np.ndarray


def body_tilt_rad(orientation_wxyz: np.ndarray) -> np.ndarray:
    """Angle between body z and world z (B,) [rad] of quaternions (B, 4) world←body."""
    _, x, y, _ = orientation_wxyz.T
    return np.arccos(np.clip(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0))


def resolve_ground_contact(state: np.ndarray, ground_height_m: np.ndarray,
                           enabled: np.ndarray, gear_height_m: np.ndarray,
                           max_speed_mps: np.ndarray, max_tilt_rad: np.ndarray) -> ContactResult:
    """Apply the contact law (module docstring) to a state (B, 17) after an integration step.

    Args:
        state: (B, 17) rigid-body state, world ENU / body FLU.
        ground_height_m, gear_height_m, max_speed_mps, max_tilt_rad: (B,) per flight.
        enabled: (B,) bool, flights with landing gear.
    """
    contact_z = ground_height_m + gear_height_m
    touching = enabled & (state[:, 2] < contact_z)
    if not np.any(touching):
        none = np.zeros(state.shape[0], dtype=bool)
        return ContactResult(state, none, none)
    hard = touching & ((-state[:, 5] > max_speed_mps)
                       | (body_tilt_rad(state[:, QUAT]) > max_tilt_rad))
    standing = touching & ~hard
    out = state.copy()
    w, x, y, z = out[standing, QUAT].T
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))  # ZYX heading ψ
    out[standing, 6] = np.cos(0.5 * yaw)
    out[standing, 7:9] = 0.0
    out[standing, 9] = np.sin(0.5 * yaw)
    out[standing, 2] = contact_z[standing]
    out[standing, VEL] = 0.0
    out[standing, OMEGA] = 0.0
    return ContactResult(out, standing, hard)
