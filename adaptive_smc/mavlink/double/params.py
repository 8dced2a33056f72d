"""Configuration of the MAVLink vehicle double (:mod:`.vehicle_double`): a simulated autopilot.

Pure Python (no pymavlink): the plant node declares these as ``mavlink.*`` ROS parameters
(:data:`adaptive_smc.params.vehicle_double.VEHICLE_DOUBLE_SCHEMA`). The long delays default to
what a real autopilot does (sources in ``docs/vehicle-double.md``); tests and demos shorten them.

The simulated vehicle's **true propulsion** is :func:`thrust_model`: collective thrust
``T(u) = T_max f(u)`` with PX4's thrust curve ``f(u) = (1 − k) u + k u²`` (``THR_MDL_FAC = k``;
k = 0 linear, k = 1 quadratic) and, by default, ``T_max`` = 4 × the default rotor maximum of
4.5 N = 18 N, linear. A bridge flying the double must configure the same model (linear, 18 N)
or its thrust commands are scaled wrongly — exactly as on a real vehicle whose thrust curve was
not identified.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ...core.vehicle import VehicleParams
from ..autopilot import PROFILES
from ..thrust_model import ThrustModel

AUTOPILOTS = tuple(PROFILES)
"""The autopilots the double can imitate: every profile of :mod:`.autopilot`."""


@dataclass(frozen=True)
class VehicleDoubleParams:
    """What the simulated autopilot is and how it behaves.

    Attributes:
        url: MAVLink connection (:func:`.link.validate_url`); the default sends to where the
            bridge listens, like PX4 SITL's offboard link (``udpout:127.0.0.1:14540``).
        autopilot: ``px4`` or ``ardupilot`` (identity, mode numbers, rules imitated).
        system_id: our MAVLink system id (component id is always 1, MAV_COMP_ID_AUTOPILOT1).
        wait_for_client: send nothing until the first MAVLink message from a peer arrives; the
            boot clock (``time_boot_ms``, every delay "after boot") starts then (ArduCopter SITL
            waits for its first client). False: boot when the double starts (PX4).
        boot_ready_s: ArduPilot: boot → "ArduPilot Ready", the end of its initialisation [s].
        mode_reset_s: ArduPilot: "ArduPilot Ready" → it puts itself back into its boot mode
            (STABILIZE) once, discarding a mode requested before [s]; negative = never.
        ekf_ready_delay_s: time after boot until the estimator is ready and arming is allowed
            [s] (ArduCopter SITL: ≈ 25 s).
        gps_position_delay_s: time after boot from which the estimator has a position from the
            vehicle's own GPS, without mocap [s] (SITL: 10–40 s); 0 = no GPS (position only from
            mocap).
        ground_wait_s: after arming, time on the ground (spool-up, take-off checks) before the
            vehicle flies [s] (ArduCopter SITL: ≈ 4 s; PX4 ``COM_SPOOLUP_TIME`` is 1 s).
        auto_disarm_s: armed on the ground this long without lifting off → disarm [s]
            (ArduPilot ``DISARM_DELAY``, PX4 ``COM_DISARM_PRFLT``: 10 s); ArduPilot also after a
            touchdown.
        land_disarm_s: PX4 ``COM_DISARM_LAND``: landed this long after a flight → disarm [s]
            (2 s).
        guided_timeout_s: ArduPilot ``GUID_TIMEOUT`` [s]: no attitude target for this long →
            level and hold altitude.
        guided_options: ArduPilot ``GUID_OPTIONS`` at boot (bit 3, value 8: SET_ATTITUDE_TARGET
            thrust is thrust, not a climb rate); PARAM_SET changes it at run time.
        offboard_loss_timeout_s: PX4 ``COM_OF_LOSS_T`` [s]: no offboard proof of life for this
            long → offboard-loss failsafe.
        offboard_stream_s: PX4 switches to OFFBOARD only after proof of life has streamed for
            this long [s] (PX4 docs: "more than a second").
        thrust_max_n: total thrust at throttle 1 of the simulated propulsion [N].
        thrust_model_factor: k of ``f(u) = (1 − k) u + k u²`` (PX4 ``THR_MDL_FAC``), 0…1.
        signing_key: MAVLink 2 signing passphrase or 64 hex digits ("" = no signing, unless
            ``signing_key_file``); prefer the file, parameters are readable by anyone.
        signing_key_file: file with the signing key ("" = none).
    """

    url: str = "udpout:127.0.0.1:14540"
    autopilot: str = "px4"
    system_id: int = 1
    wait_for_client: bool = False
    boot_ready_s: float = 3.0
    mode_reset_s: float = 1.0
    ekf_ready_delay_s: float = 25.0
    gps_position_delay_s: float = 0.0
    ground_wait_s: float = 4.0
    auto_disarm_s: float = 10.0
    land_disarm_s: float = 2.0
    guided_timeout_s: float = 3.0
    guided_options: int = 0
    offboard_loss_timeout_s: float = 1.0
    offboard_stream_s: float = 1.0
    thrust_max_n: float = 18.0
    thrust_model_factor: float = 0.0
    signing_key: str = ""
    signing_key_file: str = ""


def thrust_model(params: VehicleDoubleParams, vehicle: VehicleParams) -> ThrustModel:
    """The simulated propulsion as a :class:`ThrustModel` (module docstring).

    Its ``hover_throttle`` is the throttle that lifts the true vehicle's weight.

    Raises:
        ValueError: ``thrust_max_n`` cannot lift the vehicle.
    """
    k = params.thrust_model_factor
    if k == 0.0:
        curve, coefficients = "linear", ()
    elif k == 1.0:
        curve, coefficients = "quadratic", ()
    else:
        curve, coefficients = "polynomial", (0.0, 1.0 - k, k)
    if params.thrust_max_n <= vehicle.hover_thrust_n:
        raise ValueError(f"mavlink.thrust_max_n: {params.thrust_max_n:g} N cannot lift the "
                         f"vehicle's {vehicle.hover_thrust_n:.3f} N weight")
    model = ThrustModel(0.5, params.thrust_max_n, curve, coefficients)
    hover, _ = model.throttle_from_thrust(vehicle.hover_thrust_n)
    return dataclasses.replace(model, hover_throttle=hover)
