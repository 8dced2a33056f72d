"""A simulated autopilot that speaks MAVLink like PX4 or ArduCopter: the vehicle double.

:class:`SimulatedAutopilot` owns a :class:`~.link.MavlinkLink` (source component 1,
MAV_COMP_ID_AUTOPILOT1) and a receiving thread that handles messages under a lock, runs the
autopilot's timers and streams telemetry (:mod:`.telemetry`). The physics loop calls
:meth:`SimulatedAutopilot.rotor_command` every step with the plant's true state and gets four
rotor thrusts from the onboard controller (:mod:`.flight`) flying the current target.

Imitated behaviour (sources and what is not imitated: ``docs/vehicle-double.md``):

* boot: with ``wait_for_client`` nothing is sent until a first MAVLink message arrives, and the
  boot clock starts then (ArduCopter SITL); a burst of boot STATUSTEXTs of mixed severity
  (:mod:`.boot`); ArduPilot puts itself back into its boot mode once, ``mode_reset_s`` after
  "ArduPilot Ready" (``boot_ready_s``);
* HEARTBEAT at 1 Hz with the autopilot's identity and mode numbers (:mod:`.autopilot`);
* arming (``MAV_CMD_COMPONENT_ARM_DISARM``) refused until the estimator is ready
  (``ekf_ready_delay_s`` after boot), with STATUSTEXT reasons; modes by ``MAV_CMD_DO_SET_MODE``
  and the SET_MODE message, answered with COMMAND_ACK (ArduPilot acks SET_MODE with command 11,
  the message id; PX4 with 176); modes that need a position estimate are refused without one;
* PX4: OFFBOARD refused unless setpoints have streamed (≥ 2 Hz) for ``offboard_stream_s``; a
  THROTTLE_IGNORE setpoint is no proof of life; loss of proof of life for ``COM_OF_LOSS_T`` →
  failsafe to Hold (AUTO.LOITER; AUTO.LAND without a position source);
* ArduPilot: setpoints only in GUIDED / GUIDED_NOGPS, climb-rate thrust unless
  ``GUID_OPTIONS`` bit 3, invalid setpoints reset the guided target (:mod:`.setpoint`);
  ``GUID_TIMEOUT`` → level and hold altitude; mocap used only after an EKF origin;
* after arming the vehicle stays on the ground ``ground_wait_s``, then takes off on the first
  target that asks for lift (:mod:`.landing`); a touchdown is detected like the autopilots'
  land detectors do; armed and on the ground for ``DISARM_DELAY`` (ArduPilot) /
  ``COM_DISARM_PRFLT`` before and ``COM_DISARM_LAND`` after a flight (PX4) → it disarms itself;
  EXTENDED_SYS_STATE carries the landed state;
* PARAM_REQUEST_READ / PARAM_REQUEST_LIST / PARAM_SET (:mod:`.onboard_params`);
* SET_MESSAGE_INTERVAL; LOCAL_POSITION_NED and ODOMETRY only while the estimator has a
  position source: mocap (ODOMETRY, VISION_POSITION_ESTIMATE or ATT_POS_MOCAP within the last
  :data:`POSITION_SOURCE_TIMEOUT_S`) or, with ``gps_position_delay_s``, GPS from that time after
  boot on.

Frames: NED/FRD on the wire, ENU/FLU inside (:mod:`.frames`).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...core.plant.rigid_body import QUAT
from ...core.rotations import quat_to_euler_zyx
from ...core.vehicle import VehicleParams
from ..autopilot import (
    ARDUPILOT,
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    MAV_MODE_FLAG_SAFETY_ARMED,
    PX4,
    AutopilotProfile,
)
from ..link import MavlinkLink
from . import telemetry as tm
from .flight import OnboardController
from .onboard_params import OnboardParameters
from .params import VehicleDoubleParams, thrust_model
from .setpoint import FlightTarget, read_ardupilot, read_px4

AUTOPILOT_COMPONENT = 1
"""MAV_COMP_ID_AUTOPILOT1."""
MAV_TYPE_QUADROTOR = 2
MAV_STATE_STANDBY, MAV_STATE_ACTIVE, MAV_STATE_CRITICAL = 3, 4, 5
MAV_MODE_FLAG_STABILIZE_ENABLED = 16
MAV_SEVERITY_CRITICAL, MAV_SEVERITY_WARNING, MAV_SEVERITY_INFO = 2, 4, 6
RESULT_ACCEPTED, RESULT_TEMPORARILY_REJECTED, RESULT_DENIED = 0, 1, 2
RESULT_UNSUPPORTED, RESULT_FAILED = 3, 4
CMD_DO_SET_MODE, CMD_ARM_DISARM, CMD_SET_MESSAGE_INTERVAL = 176, 400, 511
MSG_ID_SET_MODE = 11
MOCAP_MESSAGES = frozenset({"ODOMETRY", "VISION_POSITION_ESTIMATE", "ATT_POS_MOCAP"})
ROUTES = {  # message type: (handler, whether it names a target component)
    "COMMAND_LONG": ("_command", True), "COMMAND_INT": ("_command", True),
    "SET_MODE": ("_set_mode_message", False), "SET_ATTITUDE_TARGET": ("_attitude_target", True),
    "SET_GPS_GLOBAL_ORIGIN": ("_set_origin", False), "PARAM_REQUEST_READ": ("_parameter", True),
    "PARAM_REQUEST_LIST": ("_parameter", True), "PARAM_SET": ("_parameter", True)}

POSITION_SOURCE_TIMEOUT_S = 1.0
"""The estimator keeps a position source this long after the last mocap message [s]."""
PX4_MIN_STREAM_RATE_HZ = 2.0
"""A gap longer than 1/this breaks a PX4 setpoint stream (PX4 docs: "> 2 Hz")."""
RECEIVE_TIMEOUT_S = 0.05
"""Longest wait of the receiving thread between timer and telemetry checks [s]."""
WPNAV_CM_TO_M = 0.01


@dataclass(frozen=True)
class Rules:
    """What differs between the two autopilots, beyond the profile's numbers.

    Attributes:
        boot_mode: the mode after boot.
        offboard_modes: the modes that fly SET_ATTITUDE_TARGET.
        needs_position: modes refused without a position estimate.
        landing_modes: modes flown as a vertical descent at ``land_speed_mps``.
        land_speed_mps: descent rate of the landing modes [m/s] (ArduPilot ``LAND_SPEED`` 50
            cm/s, PX4 ``MPC_LAND_SPEED`` 0.7 m/s).
        arm_refused, mode_refused, interval_refused: MAV_RESULT of those refusals.
        set_mode_ack_command: ``command`` of the COMMAND_ACK answering a SET_MODE message.
        not_ready_texts: STATUSTEXTs of an arming refused before the estimator is ready.
        mocap_needs_origin: mocap is used only after SET_GPS_GLOBAL_ORIGIN (ArduPilot's EKF
            without GPS).
    """

    boot_mode: str
    offboard_modes: frozenset[str]
    needs_position: frozenset[str]
    landing_modes: frozenset[str]
    land_speed_mps: float
    arm_refused: int
    mode_refused: int
    interval_refused: int
    set_mode_ack_command: int
    not_ready_texts: tuple[str, ...]
    mocap_needs_origin: bool


RULES = {
    "ardupilot": Rules(
        boot_mode="STABILIZE", offboard_modes=ARDUPILOT.attitude_modes,
        needs_position=frozenset({"GUIDED", "LOITER", "AUTO", "RTL", "CIRCLE", "POSHOLD",
                                  "BRAKE"}),
        landing_modes=frozenset({"LAND"}), land_speed_mps=0.5,
        arm_refused=RESULT_FAILED, mode_refused=RESULT_FAILED, interval_refused=RESULT_DENIED,
        set_mode_ack_command=MSG_ID_SET_MODE,
        not_ready_texts=("PreArm: EKF attitude is bad", "PreArm: Need Alt Estimate"),
        mocap_needs_origin=True),
    "px4": Rules(
        boot_mode="POSCTL", offboard_modes=PX4.attitude_modes,
        needs_position=frozenset({"POSCTL", "AUTO.LOITER", "AUTO.MISSION", "AUTO.RTL",
                                  "AUTO.TAKEOFF"}),
        landing_modes=frozenset({"AUTO.LAND"}), land_speed_mps=0.7,
        arm_refused=RESULT_TEMPORARILY_REJECTED, mode_refused=RESULT_TEMPORARILY_REJECTED,
        interval_refused=RESULT_FAILED, set_mode_ack_command=CMD_DO_SET_MODE,
        not_ready_texts=("Preflight Fail: height estimate not valid",
                         "Arming denied: resolve system health failures first"),
        mocap_needs_origin=False),
}


@dataclass
class SetpointCounters:
    """SET_ATTITUDE_TARGET messages addressed to us, by fate."""

    received: int = 0
    used: int = 0
    dropped: int = 0
    rejected: int = 0


class SimulatedAutopilot:
    """The vehicle double (module docstring).

    Args:
        profile: which autopilot to be (:data:`.autopilot.PX4` / :data:`.autopilot.ARDUPILOT`).
        link: the MAVLink link (opened by :meth:`start`); its source ids should be
            (``params.system_id``, 1).
        vehicle: the TRUE vehicle (mass and inertia of the onboard loops, allocation).
        params: the double's configuration (``params.autopilot`` must name ``profile``).
        clock: monotonic time [s] (tests may inject one).

    Raises:
        ValueError: ``params.autopilot`` is not ``profile``, or the propulsion cannot lift the
            vehicle.
    """

    def __init__(self, profile: AutopilotProfile, link: MavlinkLink, vehicle: VehicleParams,
                 params: VehicleDoubleParams,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if params.autopilot != profile.name:
            raise ValueError(f"params.autopilot {params.autopilot!r} is not the profile "
                             f"{profile.name!r}")
        self.profile = profile
        self.params = params
        self.rules = RULES[profile.name]
        self._mode_names = {number: name for name, number in profile.modes.items()}
        self.onboard = OnboardParameters.for_autopilot(params)
        self.counters = SetpointCounters()
        self.mocap_ignored = 0
        """Mocap messages ignored because ArduPilot's EKF has no origin yet."""
        self._link = link
        self._vehicle = vehicle
        self._clock = clock
        self._control = OnboardController(vehicle, thrust_model(params, vehicle))
        self._schedule = tm.TelemetrySchedule()
        self._battery = tm.Battery()
        self._lock = threading.Lock()
        self._outbox: list = []
        self._boot_s = clock()
        self._state: np.ndarray | None = None
        self.mode = self.rules.boot_mode
        self.armed = False
        self.lifted = False
        """Took off since arming (the vehicle left the ground)."""
        self.failsafe = ""
        """Active failsafe ("" none, ``setpoint timeout``, ``offboard loss``)."""
        self._armed_at_s = 0.0
        self._target: FlightTarget | None = None
        self._target_at_s = 0.0
        self._latest: FlightTarget | None = None  # PX4: the stream's last valid target
        self._proof_last_s: float | None = None
        self._proof_since_s = 0.0
        self._origin: tuple[int, int, int] | None = None
        self._mocap_at_s: float | None = None
        self._thread: threading.Thread | None = None
        self._running = False

    # ----------------------------------------------------------------------- life cycle

    def start(self) -> None:
        """Open the link and start the receiving thread."""
        self._link.open()
        self._running = True
        self._thread = threading.Thread(target=self._run, name="vehicle-double", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the thread and close the link (idempotent)."""
        self._running = False
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        self._link.close()

    def _run(self) -> None:
        while self._running:
            timeout = min(max(self._schedule.next_due_s(self._clock()) - self._clock(), 0.0),
                          RECEIVE_TIMEOUT_S)
            try:
                messages = self._link.receive(timeout)
            except ConnectionError:  # a stream link whose peer went: wait for the next one
                time.sleep(RECEIVE_TIMEOUT_S)
                messages = []
            with self._lock:
                now = self._clock()
                for msg in messages:
                    self._handle(msg, now)
                self._update(now)
                self._stream(now)
                outgoing, self._outbox = self._outbox, []
            for msg in outgoing:
                self._link.send(msg)

    # ------------------------------------------------------------------ physics interface

    @property
    def engaged(self) -> bool:
        """Armed, in the offboard mode (OFFBOARD / GUIDED / GUIDED_NOGPS) and taken off after
        the ground wait: the offboard controller has the vehicle."""
        with self._lock:
            return self._engaged()

    def rotor_command(self, state: np.ndarray, dt_s: float) -> np.ndarray:
        """Rotor thrusts (4,) [N] for the true ``state`` (17,) (ENU/FLU), physics step ``dt_s``.

        Disarmed or on the ground: zero thrust. Also records the state for telemetry.
        """
        with self._lock:
            self._state = np.array(state, dtype=float)
            if not self.armed or not self.lifted:
                command = self._control.ground()
            else:
                command = self._control.rotor_thrusts(self._state, self._flight_target(), dt_s)
            if self.armed:
                self._battery.draw(self._control.thrust_n, self._vehicle.hover_thrust_n, dt_s)
            return command

    def status(self) -> dict[str, str]:
        """The double's state for diagnostics (key → value)."""
        with self._lock:
            c, link = self.counters, self._link.counters
            return {
                "autopilot": self.profile.name, "mode": self.mode, "armed": str(self.armed),
                "engaged": str(self._engaged()),
                "failsafe": self.failsafe or "none",
                "estimator_ready": str(self._ekf_ready(self._clock())),
                "position_source": str(self._has_position(self._clock())),
                "setpoints_received": str(c.received), "setpoints_used": str(c.used),
                "setpoints_dropped": str(c.dropped), "setpoints_rejected": str(c.rejected),
                "mocap_ignored": str(self.mocap_ignored),
                "link_accepted": str(link.accepted), "link_bad_data": str(link.bad_data),
                "link_signature_rejected": str(link.signature_rejected)}

    # --------------------------------------------------------------------------- state

    def _in_offboard(self) -> bool:
        return self.mode in self.rules.offboard_modes

    def _engaged(self) -> bool:
        return self.armed and self.lifted and self._in_offboard()

    def _ekf_ready(self, now: float) -> bool:
        return now - self._boot_s >= self.params.ekf_ready_delay_s

    def _has_position(self, now: float) -> bool:
        return (self._ekf_ready(now) and self._mocap_at_s is not None
                and now - self._mocap_at_s <= POSITION_SOURCE_TIMEOUT_S)

    def _yaw(self) -> float:
        return 0.0 if self._state is None else float(quat_to_euler_zyx(self._state[QUAT])[2])

    def _hold(self) -> FlightTarget:
        return FlightTarget.hold(self._yaw())

    def _flight_target(self) -> FlightTarget:
        """What the vehicle flies now, by mode."""
        if self._in_offboard() and self._target is not None:
            return self._target
        if self.mode in self.rules.landing_modes:
            return FlightTarget.hold(self._yaw(), -self.rules.land_speed_mps)
        return self._hold()

    def _time_boot_ms(self, now: float) -> int:
        return int((now - self._boot_s) * 1000.0) & 0xFFFFFFFF

    def _text(self, severity: int, text: str) -> None:
        self._outbox.append(self._link.mav.statustext_encode(severity, text.encode()[:50]))

    def _ack(self, msg, command: int, result: int) -> None:
        self._outbox.append(self._link.mav.command_ack_encode(
            command, result, target_system=msg.get_srcSystem(),
            target_component=msg.get_srcComponent()))

    def _for_us(self, target_system: int, target_component: int | None = None) -> bool:
        """MAVLink routing: addressed to our system (or broadcast) and component."""
        return (target_system in (0, self.params.system_id)
                and target_component in (None, 0, AUTOPILOT_COMPONENT))

    # ------------------------------------------------------------------------- timers

    def _update(self, now: float) -> None:
        """Take-off, auto-disarm and the setpoint failsafes."""
        if not self.armed:
            return
        since_arming = now - self._armed_at_s
        if not self.lifted:
            target = self._flight_target()
            if (since_arming >= self.params.ground_wait_s and self._in_offboard()
                    and target.asks_lift):
                self.lifted = True
            elif since_arming >= self.params.auto_disarm_s:
                self._disarm()
                self._text(MAV_SEVERITY_INFO, "Disarmed: no take-off (auto disarm)")
                return
        if not self._in_offboard():
            return
        if self.profile.name == "ardupilot":
            timeout = self.onboard.get("GUID_TIMEOUT")
            if self.failsafe == "" and now - self._target_at_s > timeout:
                self._target = self._hold()
                self.failsafe = "setpoint timeout"
        else:
            loss = self.onboard.get("COM_OF_LOSS_T")
            if self._proof_last_s is None or now - self._proof_last_s > loss:
                self.mode = "AUTO.LOITER" if self._has_position(now) else "AUTO.LAND"
                self.failsafe = "offboard loss"
                self._text(MAV_SEVERITY_CRITICAL,
                           f"Failsafe activated: no offboard signal, {self.mode}")

    def _disarm(self) -> None:
        self.armed = False
        self.lifted = False

    # ----------------------------------------------------------------------- telemetry

    def _stream(self, now: float) -> None:
        mav = self._link.mav
        for message_id in self._schedule.due(now):
            if message_id == tm.HEARTBEAT:
                self._outbox.append(self._heartbeat(mav))
            elif message_id == tm.SYS_STATUS:
                self._outbox.append(self._sys_status(mav, now))
            elif self._state is None:
                continue
            elif message_id == tm.ATTITUDE:
                self._outbox.append(tm.attitude_message(mav, self._time_boot_ms(now),
                                                        self._state))
            elif not self._has_position(now):
                continue
            elif message_id == tm.LOCAL_POSITION_NED:
                self._outbox.append(tm.local_position_message(mav, self._time_boot_ms(now),
                                                              self._state))
            elif message_id == tm.ODOMETRY:
                self._outbox.append(tm.odometry_message(mav, int((now - self._boot_s) * 1e6),
                                                        self._state))

    def _heartbeat(self, mav):
        base = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | MAV_MODE_FLAG_STABILIZE_ENABLED
        if self.armed:
            base |= MAV_MODE_FLAG_SAFETY_ARMED
        state = (MAV_STATE_CRITICAL if self.failsafe else
                 MAV_STATE_ACTIVE if self.armed else MAV_STATE_STANDBY)
        return mav.heartbeat_encode(MAV_TYPE_QUADROTOR, self.profile.mav_autopilot, base,
                                    self.profile.custom_mode(self.mode), state)

    def _sys_status(self, mav, now: float):
        sensors = 0x1 | 0x2 | 0x4 | 0x8  # 3D gyro, accelerometer, magnetometer, barometer
        ahrs, vision = 0x200000, 0x800
        present = sensors | ahrs | vision
        health = sensors | (ahrs if self._ekf_ready(now) else 0) | (
            vision if self._has_position(now) else 0)
        b = self._battery
        return mav.sys_status_encode(present, present, health, 0, round(b.voltage_v * 1000),
                                     round(b.current_a * 100), round(b.remaining * 100),
                                     0, 0, 0, 0, 0, 0)

    # ------------------------------------------------------------------------ messages

    def _handle(self, msg, now: float) -> None:
        kind = msg.get_type()
        if kind in MOCAP_MESSAGES:
            self._mocap(now)
            return
        route = ROUTES.get(kind)
        if route is None:
            return
        handler, addressed_to_component = route
        component = msg.target_component if addressed_to_component else None
        if self._for_us(msg.target_system, component):
            getattr(self, handler)(msg, now)

    def _command(self, msg, now: float) -> None:
        command = msg.command
        if command == CMD_ARM_DISARM:
            self._ack(msg, command, self._arm_disarm(msg.param1, now))
        elif command == CMD_DO_SET_MODE:
            result = self._request_mode(int(msg.param1), msg.param2, msg.param3, now)
            self._ack(msg, command, result)
        elif command == CMD_SET_MESSAGE_INTERVAL:
            ok = self._schedule.set_interval(int(msg.param1), msg.param2)
            self._ack(msg, command, RESULT_ACCEPTED if ok else self.rules.interval_refused)
        else:
            self._ack(msg, command, RESULT_UNSUPPORTED)

    def _arm_disarm(self, param1: float, now: float) -> int:
        if round(param1) == 0:
            self._disarm()
            return RESULT_ACCEPTED
        if self.armed:
            return RESULT_ACCEPTED
        if not self._ekf_ready(now):
            for text in self.rules.not_ready_texts:
                self._text(MAV_SEVERITY_CRITICAL, text)
            return self.rules.arm_refused
        self.armed, self.lifted, self._armed_at_s = True, False, now
        self.failsafe = ""
        return RESULT_ACCEPTED

    def _mode_named(self, custom_mode: int) -> str | None:
        return self._mode_names.get(custom_mode)

    def _request_mode(self, base_mode: int, param2: float, param3: float, now: float) -> int:
        """MAV_CMD_DO_SET_MODE semantics: param1 flags, param2 (and PX4 param3) the mode."""
        if not base_mode & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return RESULT_UNSUPPORTED
        if self.profile.name == "px4":
            custom = (int(param2) << 16) | (int(param3) << 24)
        else:
            custom = int(param2)
        return self._change_mode(self._mode_named(custom), now)

    def _set_mode_message(self, msg, now: float) -> None:
        if not msg.base_mode & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            self._ack(msg, self.rules.set_mode_ack_command, RESULT_UNSUPPORTED)
            return
        result = self._change_mode(self._mode_named(msg.custom_mode), now)
        self._ack(msg, self.rules.set_mode_ack_command, result)

    def _px4_offboard_available(self, now: float) -> bool:
        return (self._proof_last_s is not None
                and now - self._proof_last_s <= self.onboard.get("COM_OF_LOSS_T")
                and now - self._proof_since_s >= self.params.offboard_stream_s)

    def _change_mode(self, name: str | None, now: float) -> int:
        if name is None:
            return self.rules.mode_refused
        if name in self.rules.needs_position and not self._has_position(now):
            self._text(MAV_SEVERITY_WARNING, f"Mode change to {name} failed: requires position")
            return self.rules.mode_refused
        if name == "OFFBOARD" and not self._px4_offboard_available(now):
            self._text(MAV_SEVERITY_CRITICAL, "Switching to Offboard is currently not available")
            return self.rules.mode_refused
        if name != self.mode:
            self.mode = name
            self.failsafe = ""
            # ArduPilot enters guided holding level (angle_control_start); PX4 flies the stream.
            self._target = self._latest if name == "OFFBOARD" else self._hold()
            self._target_at_s = now
        return RESULT_ACCEPTED

    def _attitude_target(self, msg, now: float) -> None:
        self.counters.received += 1
        if self.profile.name == "ardupilot":
            speed = self.onboard.get("WPNAV_SPEED_UP") * WPNAV_CM_TO_M
            down = self.onboard.get("WPNAV_SPEED_DN") * WPNAV_CM_TO_M
            options = int(self.onboard.get("GUID_OPTIONS"))
            verdict = read_ardupilot(msg, self._in_offboard(), options, speed, down)
        else:
            verdict = read_px4(msg, self._in_offboard())
        if verdict.proof_of_life:
            gap = None if self._proof_last_s is None else now - self._proof_last_s
            if gap is None or gap > 1.0 / PX4_MIN_STREAM_RATE_HZ:
                self._proof_since_s = now
            self._proof_last_s = now
            self._latest = verdict.target
        if verdict.reset_guided:
            self._target, self._target_at_s = self._hold(), now
        if verdict.outcome == "used":
            self.counters.used += 1
            self._target, self._target_at_s = verdict.target, now
            if self.failsafe == "setpoint timeout":
                self.failsafe = ""
        elif verdict.outcome == "dropped":
            self.counters.dropped += 1
        else:
            self.counters.rejected += 1

    def _mocap(self, now: float) -> None:
        if self.rules.mocap_needs_origin and self._origin is None:
            self.mocap_ignored += 1
            return
        self._mocap_at_s = now

    def _set_origin(self, msg, _now: float) -> None:
        if self._origin is None:
            self._origin = (msg.latitude, msg.longitude, msg.altitude)
        lat, lon, alt = self._origin
        self._outbox.append(self._link.mav.gps_global_origin_encode(lat, lon, alt))

    def _param_value(self, name: str):
        param = self.onboard.find(name)
        return self._link.mav.param_value_encode(
            name.encode(), param.value, param.mav_type, len(self.onboard),
            self.onboard.index(name))

    def _parameter(self, msg, _now: float) -> None:
        kind = msg.get_type()
        if kind == "PARAM_REQUEST_LIST":
            self._outbox.extend(self._param_value(p.name) for p in self.onboard)
            return
        if kind == "PARAM_SET":
            param = self.onboard.set(msg.param_id, msg.param_value)
        else:
            param = self.onboard.find(msg.param_id, msg.param_index)
        if param is not None:
            self._outbox.append(self._param_value(param.name))


__all__ = ["RULES", "Rules", "SetpointCounters", "SimulatedAutopilot"]
