"""The plant node's ``mavlink.*`` parameters: the MAVLink vehicle double (``command.source:
mavlink``; ``docs/vehicle-double.md``).

Leaves of :class:`~adaptive_smc.mavlink.double.params.VehicleDoubleParams`, declared under the
``mavlink.`` prefix (the node declares them with the plant's own, :data:`PLANT_NODE_SCHEMA`),
all read-only (the autopilot's identity, link and timing are fixed for a
run; ArduPilot's GUID_OPTIONS and the other onboard parameters change over MAVLink instead).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..core.plant.simulator import PlantParams
from ..mavlink.double.params import AUTOPILOTS, VehicleDoubleParams
from .nodes import PLANT_SCHEMA, NodeSchema
from .schema import ParameterError, ParamSpec


def _seconds(description: str, high: float = 600.0) -> ParamSpec:
    return ParamSpec(description, low=0.0, high=high, read_only=True)


DOUBLE_SPECS: dict[str, ParamSpec] = {
    "url": ParamSpec("MAVLink connection: udpin:/udpout:/tcp:/tcpin:HOST:PORT or a serial "
                     "device (default: send to the bridge, like PX4 SITL)", read_only=True),
    "autopilot": ParamSpec("autopilot to imitate", choices=AUTOPILOTS, read_only=True),
    "system_id": ParamSpec("MAVLink system id (component id is 1)", low=1, high=255,
                           read_only=True),
    "wait_for_client": ParamSpec("send nothing until a first MAVLink message arrives; the boot "
                                 "clock starts then (ArduCopter SITL waits for its client)",
                                 read_only=True),
    "boot_ready_s": _seconds("ArduPilot: boot → 'ArduPilot Ready' [s]", 60.0),
    "mode_reset_s": ParamSpec("ArduPilot: 'ArduPilot Ready' → back in its boot mode (STABILIZE) "
                              "once, an earlier mode request lost [s]; < 0 = never", low=-1.0,
                              high=60.0, read_only=True),
    "ekf_ready_delay_s": _seconds("boot → estimator ready, arming allowed [s] (ArduCopter "
                                  "SITL ≈ 25)"),
    "gps_position_delay_s": _seconds("boot → position from the vehicle's own GPS, no mocap "
                                     "needed [s] (SITL 10–40); 0 = no GPS"),
    "ground_wait_s": _seconds("arming → earliest take-off [s] (ArduCopter SITL ≈ 4)", 60.0),
    "auto_disarm_s": _seconds("armed on the ground this long → disarm [s] (DISARM_DELAY, "
                              "COM_DISARM_PRFLT); ArduPilot also after a touchdown"),
    "land_disarm_s": _seconds("PX4 COM_DISARM_LAND: landed after a flight this long → disarm "
                              "[s]; 0 = never", 60.0),
    "guided_timeout_s": ParamSpec("ArduPilot GUID_TIMEOUT: no setpoint → level, hold "
                                  "altitude [s]", low=0.1, high=5.0, read_only=True),
    "guided_options": ParamSpec("ArduPilot GUID_OPTIONS at boot (8: thrust is thrust, not a "
                                "climb rate)", low=0, high=2**31 - 1, read_only=True),
    "offboard_loss_timeout_s": ParamSpec("PX4 COM_OF_LOSS_T: no proof of life → failsafe [s]",
                                         low=0.0, high=60.0, read_only=True),
    "offboard_stream_s": _seconds("PX4: setpoint stream needed before OFFBOARD is accepted "
                                  "[s]", 60.0),
    "thrust_max_n": ParamSpec("simulated propulsion: total thrust at throttle 1 [N]", low=0.0,
                              high=1e4, low_exclusive=True, read_only=True),
    "thrust_model_factor": ParamSpec("simulated propulsion: PX4 THR_MDL_FAC k of "
                                     "f(u) = (1-k) u + k u² [-]", low=0.0, high=1.0,
                                     read_only=True),
    "signing_key": ParamSpec("MAVLink 2 signing passphrase or 64 hex digits ('' = off)",
                             read_only=True),
    "signing_key_file": ParamSpec("file with the signing key ('' = none)", read_only=True),
}


def _check(p: VehicleDoubleParams) -> None:
    from ..mavlink.link import LinkError, validate_url  # pymavlink only when checked

    try:
        validate_url(p.url, "mavlink.url")
    except LinkError as exc:
        raise ParameterError(str(exc)) from None
    if p.auto_disarm_s <= p.ground_wait_s:
        raise ParameterError(f"mavlink.auto_disarm_s: {p.auto_disarm_s:g} must be > "
                             f"mavlink.ground_wait_s ({p.ground_wait_s:g}), or the vehicle "
                             "disarms before it may take off")


VEHICLE_DOUBLE_SCHEMA = NodeSchema(
    "plant", VehicleDoubleParams(), {f"mavlink.{k}": v for k, v in DOUBLE_SPECS.items()},
    prefix_map={"mavlink.": ""}, check=_check)
"""The ``mavlink.*`` table alone (docs, tests)."""


@dataclass(frozen=True)
class PlantNodeParams:
    """Everything the plant node declares from tables: the plant and its vehicle double."""

    plant: PlantParams = field(default_factory=PlantParams)
    mavlink: VehicleDoubleParams = field(default_factory=VehicleDoubleParams)


def _check_node(p: PlantNodeParams) -> None:
    if PLANT_SCHEMA.check is not None:
        PLANT_SCHEMA.check(p.plant)
    _check(p.mavlink)


PLANT_NODE_SCHEMA = NodeSchema(
    "plant", PlantNodeParams(), {**PLANT_SCHEMA.specs, **VEHICLE_DOUBLE_SCHEMA.specs},
    prefix_map={"mavlink.": "mavlink.", "": "plant."}, check=_check_node)
"""The plant node's table: :data:`.nodes.PLANT_SCHEMA` plus the ``mavlink.*`` parameters."""
