"""SET_ATTITUDE_TARGET contents from the controller's command (ENU/FLU in, NED/FRD out).

The controller publishes, with one stamp, ``cmd/attitude`` (attitude reference world←base_link,
ENU←FLU) and ``cmd/wrench`` (``force.z`` = collective thrust [N]). :class:`CommandPairer`
matches the two by stamp; :func:`attitude_target` turns a pair into the message's fields:

* ``q`` — the reference converted ENU←FLU → NED←FRD (:mod:`.frames`; yaw_ned = π/2 − yaw_enu)
  and normalised in double precision, so the float32 on the wire is a unit quaternion to
  ~1e-7 (ArduPilot refuses non-unit quaternions);
* ``thrust`` — the collective thrust through the configured :class:`~.thrust_model.ThrustModel`
  into [0, 1], clipped values counted by the :class:`~.thrust_model.ThrottleCounter`, never
  silently;
* ``type_mask`` — attitude mode: the three body-rate *ignore* bits set together (ArduPilot
  refuses a mix); body-rate mode: ATTITUDE_IGNORE with all three rates used. THROTTLE_IGNORE is
  never set: PX4 does not count such a setpoint as offboard proof-of-life.

MAVLink: https://mavlink.io/en/messages/common.html#SET_ATTITUDE_TARGET and
``ATTITUDE_TARGET_TYPEMASK``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..frames import attitude_enu_flu_to_ned_frd, flu_to_frd
from ..thrust_model import ThrottleCounter

BODY_ROLL_RATE_IGNORE = 1
BODY_PITCH_RATE_IGNORE = 2
BODY_YAW_RATE_IGNORE = 4
THROTTLE_IGNORE = 64
ATTITUDE_IGNORE = 128
RATES_IGNORE = BODY_ROLL_RATE_IGNORE | BODY_PITCH_RATE_IGNORE | BODY_YAW_RATE_IGNORE

ATTITUDE_MODES = ("attitude", "body_rate")
SETPOINT_MODES = (*ATTITUDE_MODES, "position")
"""``setpoint.mode``: attitude targets (two kinds) or position targets (:mod:`.position_target`)."""
IDENTITY_WXYZ = (1.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class AttitudeTarget:
    """The fields of one SET_ATTITUDE_TARGET (without time and target ids).

    Attributes:
        type_mask: ``ATTITUDE_TARGET_TYPEMASK`` bits.
        q_wxyz: attitude NED←FRD (identity when ignored).
        body_rates_frd_radps: roll, pitch, yaw rate in FRD [rad/s] (zeros when ignored).
        throttle: normalised collective thrust in [0, 1].
        clipped: the thrust was outside what the model can give and was clipped.
    """

    type_mask: int
    q_wxyz: tuple[float, float, float, float]
    body_rates_frd_radps: tuple[float, float, float]
    throttle: float
    clipped: bool


class CommandError(ValueError):
    """A command that cannot become a setpoint (non-finite, zero quaternion)."""


def _unit(q: np.ndarray) -> tuple[float, float, float, float]:
    norm = float(np.linalg.norm(q))
    if not math.isfinite(norm) or norm < 1e-6:
        raise CommandError(f"attitude quaternion {q.tolist()} is not a rotation")
    w, x, y, z = (float(c) for c in q / norm)
    return (w, x, y, z)


def _throttle(counter: ThrottleCounter, thrust_n: float,
              voltage_v: float | None) -> tuple[float, bool]:
    if not math.isfinite(thrust_n):
        raise CommandError(f"thrust {thrust_n} N is not finite")
    return counter.throttle(thrust_n, voltage_v)


def attitude_target(q_enu_flu_wxyz, thrust_n: float, counter: ThrottleCounter,
                    voltage_v: float | None = None) -> AttitudeTarget:
    """Attitude + thrust setpoint (all rate bits ignored)."""
    q = np.asarray(q_enu_flu_wxyz, dtype=float)
    if q.shape != (4,) or not np.all(np.isfinite(q)):
        raise CommandError(f"attitude quaternion {q.tolist()} is not 4 finite numbers")
    q_ned = _unit(attitude_enu_flu_to_ned_frd(q))  # the map keeps the norm: normalise once
    throttle, clipped = _throttle(counter, thrust_n, voltage_v)
    return AttitudeTarget(RATES_IGNORE, q_ned, (0.0, 0.0, 0.0), throttle, clipped)


def body_rate_target(rates_flu_radps, thrust_n: float, counter: ThrottleCounter,
                     voltage_v: float | None = None) -> AttitudeTarget:
    """Body-rate + thrust setpoint (attitude ignored; all three rates used together)."""
    rates = np.asarray(rates_flu_radps, dtype=float)
    if rates.shape != (3,) or not np.all(np.isfinite(rates)):
        raise CommandError(f"body rates {rates.tolist()} are not 3 finite numbers")
    r = flu_to_frd(rates)
    throttle, clipped = _throttle(counter, thrust_n, voltage_v)
    return AttitudeTarget(ATTITUDE_IGNORE, IDENTITY_WXYZ,
                          (float(r[0]), float(r[1]), float(r[2])), throttle, clipped)


@dataclass(frozen=True)
class PairedCommand:
    """One controller command: attitude reference and collective thrust of one stamp."""

    stamp_ns: int
    q_enu_flu_wxyz: tuple[float, float, float, float]
    thrust_n: float


class CommandPairer:
    """Matches ``cmd/attitude`` and ``cmd/wrench`` messages by stamp (either may come first).

    Only the newest of each is kept: a message whose partner never comes is overwritten by the
    next one and counted in :attr:`unpaired`; a message older than the last pair is counted in
    :attr:`late` and dropped.
    """

    def __init__(self) -> None:
        self._waiting: dict[str, tuple[int, object]] = {}  # "attitude" / "thrust" → (stamp, value)
        self._last_pair_ns = -1
        self.unpaired = 0
        self.late = 0

    def add_attitude(self, stamp_ns: int, q_wxyz: tuple) -> PairedCommand | None:
        """Offer an attitude reference; the pair if its thrust is already here."""
        return self._add("attitude", stamp_ns, tuple(q_wxyz))

    def add_thrust(self, stamp_ns: int, thrust_n: float) -> PairedCommand | None:
        """Offer a collective thrust; the pair if its attitude is already here."""
        return self._add("thrust", stamp_ns, float(thrust_n))

    def _add(self, kind: str, stamp_ns: int, value: object) -> PairedCommand | None:
        if stamp_ns <= self._last_pair_ns:
            self.late += 1
            return None
        if kind in self._waiting:
            self.unpaired += 1
        self._waiting[kind] = (stamp_ns, value)
        return self._match()

    def _match(self) -> PairedCommand | None:
        attitude, thrust = self._waiting.get("attitude"), self._waiting.get("thrust")
        if attitude is None or thrust is None:
            return None
        if attitude[0] != thrust[0]:  # the older one's partner will never come
            del self._waiting["attitude" if attitude[0] < thrust[0] else "thrust"]
            self.unpaired += 1
            return None
        self._waiting.clear()
        self._last_pair_ns = attitude[0]
        return PairedCommand(attitude[0], attitude[1], thrust[1])
