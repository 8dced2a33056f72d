"""SET_ATTITUDE_TARGET as PX4 and ArduCopter read it: used, dropped or rejected, and what it asks.

The wire message is NED/FRD; the :class:`FlightTarget` it becomes is ENU/FLU (:mod:`.frames`),
what the onboard controller (:mod:`.flight`) flies. The two autopilots differ:

ArduCopter (``ArduCopter/GCS_MAVLink_Copter.cpp``, ``handle_message_set_attitude_target``, in this
order):

* outside GUIDED / GUIDED_NOGPS (``in_guided_mode()``) the message is ignored, silently;
* THROTTLE_IGNORE (type_mask bit 6), a quaternion whose squared norm is not within 1e-3 of 1
  (``Quaternion::is_unit_length``), or body-rate ignore bits that are neither all set nor all
  clear are *invalid input*: the handler calls ``mode_guided.init(true)``, which drops the
  current target — the vehicle levels and holds altitude (:meth:`FlightTarget.hold`);
* ``thrust`` is a climb rate unless ``GUID_OPTIONS`` bit 3 (8) is set
  (``ModeGuided::set_attitude_target_provides_thrust``): 0.5 holds altitude, above 0.5 climbs at
  up to ``WPNAV_SPEED_UP`` (``(thrust − 0.5) · 2 · WPNAV_SPEED_UP``), below descends at up to
  ``WPNAV_SPEED_DN``;
* with all three body rates given they are a feed-forward to the attitude target; with the
  attitude ignored the rates alone are flown.

PX4 (``src/modules/mavlink/mavlink_receiver.cpp``, ``handle_message_set_attitude_target``):

* a message with a non-finite field is ignored;
* a valid message with the thrust used is offboard *proof of life* whatever the mode — that is
  how the stream exists before OFFBOARD is entered; one with THROTTLE_IGNORE is not (and is not
  flown);
* ``thrust`` is normalised thrust in [0, 1]; the quaternion is normalised, not checked; with an
  attitude the body rates are not used; with ATTITUDE_IGNORE the rates are flown (ignored axes
  zero);
* it is flown only in OFFBOARD.

Both: a message with a non-finite field is rejected here (ArduPilot's ``constrain_float`` would
turn a NaN thrust into 0.5; that quirk is not imitated).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...core.rotations import euler_zyx_to_quat
from ..frames import attitude_ned_frd_to_enu_flu, frd_to_flu

THROTTLE_IGNORE = 64
ATTITUDE_IGNORE = 128
RATE_IGNORE_BITS = (1, 2, 4)
GUID_OPTIONS_THRUST_AS_THRUST = 8
UNIT_NORM_TOLERANCE = 1e-3
"""ArduPilot ``Quaternion::is_unit_length``: |‖q‖² − 1| < 1e-3."""


@dataclass(frozen=True)
class FlightTarget:
    """What the onboard controller flies (ENU/FLU).

    Attributes:
        attitude_wxyz: attitude reference world←body; None = body-rate mode.
        body_rates_radps: body-rate setpoint (rate mode) or feed-forward (attitude mode), FLU.
        throttle: normalised collective thrust in [0, 1] (thrust semantics); None = climb-rate
            semantics.
        climb_rate_mps: world-up climb rate [m/s] (climb-rate semantics).
    """

    attitude_wxyz: np.ndarray | None
    body_rates_radps: np.ndarray = field(default_factory=lambda: np.zeros(3))
    throttle: float | None = None
    climb_rate_mps: float = 0.0

    @classmethod
    def hold(cls, yaw_rad: float, climb_rate_mps: float = 0.0) -> FlightTarget:
        """Level at heading ``yaw_rad`` (ENU) with the given climb rate (0: hold altitude)."""
        return cls(euler_zyx_to_quat(np.array([0.0, 0.0, yaw_rad])),
                   climb_rate_mps=climb_rate_mps)

    def asks_lift(self, takeoff_throttle: float = 0.0) -> bool:
        """Whether a vehicle on the ground takes off on it: a throttle above
        ``takeoff_throttle`` (:mod:`.landing`), or a climb."""
        if self.throttle is not None:
            return self.throttle > takeoff_throttle
        return self.climb_rate_mps > 0.0


@dataclass(frozen=True)
class Verdict:
    """The fate of one SET_ATTITUDE_TARGET.

    Attributes:
        outcome: ``used`` (a new target), ``dropped`` (valid, not flown) or ``rejected``
            (invalid input).
        reason: why it was dropped or rejected ("" when used).
        target: the target (``used``; PX4 also for a valid ``dropped`` one, so that entering
            OFFBOARD flies the stream that is already there).
        proof_of_life: counts as PX4 offboard proof of life.
        reset_guided: ArduPilot's ``mode_guided.init(true)``: the current target is dropped.
    """

    outcome: str
    reason: str = ""
    target: FlightTarget | None = None
    proof_of_life: bool = False
    reset_guided: bool = False


def _finite(msg) -> bool:
    values = [*msg.q, msg.thrust, msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate]
    return all(math.isfinite(v) for v in values)


def _rates(msg) -> np.ndarray:
    return frd_to_flu([msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate])


def _attitude(q_ned_frd: np.ndarray) -> np.ndarray:
    return attitude_ned_frd_to_enu_flu(q_ned_frd / np.linalg.norm(q_ned_frd))


def read_ardupilot(msg, in_guided: bool, guided_options: int, speed_up_mps: float,
                   speed_down_mps: float) -> Verdict:
    """ArduCopter's reading of SET_ATTITUDE_TARGET ``msg`` (module docstring).

    Args:
        msg: the pymavlink message.
        in_guided: the vehicle is in GUIDED or GUIDED_NOGPS.
        guided_options: ``GUID_OPTIONS``.
        speed_up_mps, speed_down_mps: ``WPNAV_SPEED_UP`` / ``WPNAV_SPEED_DN`` in m/s.
    """
    if not in_guided:
        return Verdict("dropped", "not in GUIDED or GUIDED_NOGPS")
    if not _finite(msg):
        return Verdict("rejected", "non-finite field", reset_guided=True)
    mask = msg.type_mask
    if mask & THROTTLE_IGNORE:
        return Verdict("rejected", "throttle ignored", reset_guided=True)
    q = np.asarray(msg.q, dtype=float)
    use_attitude = not mask & ATTITUDE_IGNORE
    if use_attitude and abs(float(q @ q) - 1.0) >= UNIT_NORM_TOLERANCE:
        return Verdict("rejected", "non-unit quaternion", reset_guided=True)
    ignored = [bool(mask & bit) for bit in RATE_IGNORE_BITS]
    if any(ignored) and not all(ignored):
        return Verdict("rejected", "mixed body-rate ignore bits", reset_guided=True)
    rates = np.zeros(3) if all(ignored) else _rates(msg)
    if guided_options & GUID_OPTIONS_THRUST_AS_THRUST:
        throttle, climb = max(0.0, min(1.0, msg.thrust)), 0.0
    else:
        u = max(0.0, min(1.0, msg.thrust))
        throttle = None
        climb = 2.0 * (u - 0.5) * (speed_up_mps if u > 0.5 else speed_down_mps)
    target = FlightTarget(_attitude(q) if use_attitude else None, rates, throttle, climb)
    return Verdict("used", target=target)


def read_px4(msg, in_offboard: bool) -> Verdict:
    """PX4's reading of SET_ATTITUDE_TARGET ``msg`` (module docstring).

    Args:
        msg: the pymavlink message.
        in_offboard: the vehicle is in OFFBOARD.
    """
    if not _finite(msg):
        return Verdict("rejected", "non-finite field")
    mask = msg.type_mask
    if mask & THROTTLE_IGNORE:
        return Verdict("dropped", "throttle ignored (not proof of life)")
    q = np.asarray(msg.q, dtype=float)
    use_attitude = not mask & ATTITUDE_IGNORE
    if use_attitude and float(q @ q) == 0.0:
        return Verdict("rejected", "zero quaternion")
    ignored = [bool(mask & bit) for bit in RATE_IGNORE_BITS]
    if not use_attitude and all(ignored):
        return Verdict("dropped", "neither attitude nor body rates")
    if use_attitude:
        target = FlightTarget(_attitude(q), np.zeros(3), max(0.0, min(1.0, msg.thrust)))
    else:
        rates = np.where(ignored, 0.0, _rates(msg))
        target = FlightTarget(None, rates, max(0.0, min(1.0, msg.thrust)))
    if not in_offboard:
        return Verdict("dropped", "not in OFFBOARD", target=target, proof_of_life=True)
    return Verdict("used", target=target, proof_of_life=True)
