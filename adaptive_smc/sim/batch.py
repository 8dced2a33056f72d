"""Closed-loop simulation of B flights at once: plant ↔ odometry ↔ controller.

The loop mirrors the live ROS system (``plant`` → ``odom`` → ``controller`` → ``cmd/wrench``):
every odometry period the plant is measured; after the transport delay the controller answers
that sample (its command carries the sample's stamp) and the rotor commands are held until the
next answer. A sample lost to the sensor's dropout schedule
(:class:`~adaptive_smc.core.plant.sensors.DropoutSchedule`) is not answered at all: the
controller runs no step and the previous command stays on the rotors, as in the live system.
All flights advance together along the batch axis, which is where the speed is.

The controller may be any of :data:`ControllerSpec` (one kind per batch): the ASMC
(:class:`~adaptive_smc.core.controllers.asmc.ControllerParams`) or the PX4-style cascaded PID
(:class:`~adaptive_smc.core.controllers.cascaded_pid.CascadedPIDParams`). Only the ASMC has
network weights (``initial_weights``, ``BatchResult.final_weights``).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..core.controllers.asmc import AdaptiveSlidingModeController, ControllerParams
from ..core.controllers.cascaded_pid import CascadedPIDController, CascadedPIDParams
from ..core.controllers.interface import Controller, ControlOutput, ReferenceSample, VehicleState
from ..core.plant.sensors import DropoutSchedule, Odometry
from ..core.plant.simulator import BatchPlant, PlantParams
from ..core.trajectories import ReferenceTrack, Trajectory
from ..flight_record import FlightRecord, wall_meta

ControllerSpec = ControllerParams | CascadedPIDParams
"""Parameters of any controller the loop can fly."""


@dataclass(frozen=True)
class FlightSpec:
    """One flight to simulate."""

    name: str
    case: str
    seed: int
    plant: PlantParams
    controller: ControllerSpec
    trajectory: Trajectory


@dataclass
class BatchResult:
    """Records of a batch plus per-flight outcome flags.

    ``weights_norm`` and ``final_weights`` are None when the controller has no network (PID).
    """

    records: list[FlightRecord]
    crashed: np.ndarray          # (B,) bool
    saturated_fraction: np.ndarray  # (B,) fraction of samples with a clipped rotor
    weights_norm: np.ndarray | None  # (B,) Frobenius norm of λ̂ at the end
    final_weights: np.ndarray | None  # (B, N, 6)


def controller_label(params: ControllerSpec) -> str:
    """What a record's ``formulation`` says: the ASMC formulation, or ``pid``."""
    return params.formulation if isinstance(params, ControllerParams) else "pid"


def build_controller(params: list[ControllerSpec]) -> Controller:
    """The batched controller for one parameter set per flight (all of one kind).

    One flight and a batch run the same compiled loop, so a flight gives bit-identical results
    alone or in a batch.

    Raises:
        ValueError: the batch mixes controller kinds, or a kind is unknown.
    """
    kinds = {type(p) for p in params}
    if len(kinds) != 1:
        raise ValueError("simulate_batch: one controller kind per batch, got "
                         + ", ".join(sorted(k.__name__ for k in kinds)))
    kind = kinds.pop()
    if kind is ControllerParams:
        return AdaptiveSlidingModeController(params)
    if kind is CascadedPIDParams:
        return CascadedPIDController(params)
    raise ValueError(f"simulate_batch: unknown controller parameters {kind.__name__}")


def _stack_tracks(tracks: list[ReferenceTrack]) -> ReferenceTrack:
    return ReferenceTrack(*(np.stack([getattr(t, f) for t in tracks], axis=1)
                            for f in ("position_m", "velocity_mps", "acceleration_mps2",
                                      "yaw_rad", "yaw_rate_radps")))


def _shared(flights: list[FlightSpec], what: str, get: Callable[[FlightSpec], object]):
    """The value of ``get`` common to every flight of the batch (ValueError otherwise)."""
    values = {get(f) for f in flights}
    if len(values) != 1:
        raise ValueError(f"simulate_batch: {what} differs across the batch")
    return values.pop()


def simulate_batch(flights: list[FlightSpec], duration_s: float,
                   progress: Callable[[float], None] | None = None,
                   initial_weights: np.ndarray | None = None) -> BatchResult:
    """Fly every flight for ``duration_s`` [s] and return their records.

    Args:
        flights: flights sharing physics rate, odometry rate, delay, dropout schedule and
            controller kind (and, for the ASMC, formulation, network and model).
        duration_s: flight length [s].
        progress: called with the fraction done (0…1) about once per simulated second.
        initial_weights: optional (B, N, 6) warm-start weights λ̂(0) (ASMC only).

    Raises:
        ValueError: a shared setting differs across the batch, or ``initial_weights`` is given
            for a controller without weights.
    """
    plant = BatchPlant([f.plant for f in flights], [f.seed for f in flights])
    controller = build_controller([f.controller for f in flights])
    has_weights = isinstance(controller, AdaptiveSlidingModeController)
    if initial_weights is not None:
        if not has_weights:
            raise ValueError("simulate_batch: initial_weights given for a controller "
                             "without network weights")
        controller.weights = np.array(initial_weights, dtype=float)
    first = flights[0].plant
    ratio = first.physics_rate_hz / first.sensor.rate_hz
    per_sample = round(ratio)
    if abs(ratio - per_sample) > 1e-9:
        raise ValueError(f"physics_rate_hz {first.physics_rate_hz} must be a multiple of "
                         f"sensor.rate_hz {first.sensor.rate_hz}")
    delay_steps = _shared(flights, "sensor.delay_s",
                          lambda f: round(f.plant.sensor.delay_s * first.physics_rate_hz))
    _shared(flights, "the sensor dropout schedule",
            lambda f: (f.plant.sensor.dropout_rate_hz, f.plant.sensor.dropout_mean_s,
                       f.plant.sensor.dropout_seed) if f.plant.sensor.dropout_rate_hz > 0
            else None)
    dropouts = DropoutSchedule(first.sensor)  # shared: one schedule for the whole batch
    n = round(duration_s * first.sensor.rate_hz)
    b = len(flights)
    stamps_s = np.arange(n) / first.sensor.rate_hz
    same_traj = all(f.trajectory == flights[0].trajectory for f in flights)
    tracks = ([flights[0].trajectory.sample(stamps_s)] * b if same_traj
              else [f.trajectory.sample(stamps_s) for f in flights])
    ref = _stack_tracks(tracks)

    log = {key: np.empty((n, b, width)) for key, width in (
        ("position_m", 3), ("orientation_wxyz", 4), ("velocity_body_mps", 3),
        ("angular_velocity_body_radps", 3), ("force_body_n", 3), ("torque_body_nm", 3),
        ("attitude_reference_wxyz", 4), ("disturbance_estimate", 6), ("true_disturbance", 6),
        ("sliding_surface", 6))}
    saturated = np.zeros(b)
    lost_samples = 0
    out: ControlOutput | None = None  # the command on the rotors (the first sample is
    # always delivered, so it is set before any lost sample is logged)
    pending: deque = deque()
    next_report = 0
    total_steps = n * per_sample + delay_steps
    sample = step = 0
    while step < total_steps:
        if step % per_sample == 0 and sample < n:
            # the sample and the true disturbance go straight into the log's row
            odom = plant.measure(Odometry(log["position_m"][sample],
                                          log["orientation_wxyz"][sample],
                                          log["velocity_body_mps"][sample],
                                          log["angular_velocity_body_radps"][sample]))
            log["true_disturbance"][sample] = plant.true_disturbance
            pending.append((step + delay_steps, sample, odom, dropouts.lost()))
            sample += 1
        while pending and pending[0][0] == step:
            _, k, odom, lost = pending.popleft()
            if lost:
                lost_samples += 1
            else:
                state = VehicleState(odom.position_m, odom.velocity_world_mps(),
                                     odom.orientation_wxyz, odom.angular_velocity_body_radps)
                reference = ReferenceSample(ref.position_m[k], ref.velocity_mps[k],
                                            ref.acceleration_mps2[k], ref.yaw_rad[k],
                                            ref.yaw_rate_radps[k])
                out = controller.update(float(stamps_s[k]), state, reference)
                plant.set_rotor_command(out.rotor_thrust_n)
            _log_command(log, k, out)
            saturated += out.saturated
            if progress is not None and k >= next_report:
                progress(k / n)
                next_report += int(first.sensor.rate_hz)
        # Nothing happens between events (a sample taken, an answer delivered): the physics
        # steps up to the next one run in one kernel call.
        next_step = min(sample * per_sample if sample < n else total_steps,
                        pending[0][0] if pending else total_steps)
        plant.step(next_step - step)
        step = next_step
    if progress is not None:
        progress(1.0)

    stamp_ns = np.round(stamps_s * 1e9).astype(np.int64)
    records = []
    for i, f in enumerate(flights):
        series = {key: arr[:, i] for key, arr in log.items()}
        series["reference_position_m"] = ref.position_m[:, i]
        records.append(FlightRecord(
            name=f.name, case=f.case, formulation=controller_label(f.controller), seed=f.seed,
            stamp_ns=stamp_ns, series=series,
            meta={"crashed": bool(plant.crashed[i]),
                  "crash_cause": plant.crash_cause[i] or None,
                  "saturated_fraction": float(saturated[i] / max(n, 1)),
                  "odometry_lost_fraction": lost_samples / max(n, 1),
                  "odometry_velocity_rms_error_mps": float(
                      plant.odometry_velocity_rms_error_mps()[i]),
                  "adaptive": bool(getattr(f.controller, "adaptive", False)),
                  "wall": wall_meta(f.plant.wall)}))
    weights = controller.weights.copy() if has_weights else None
    return BatchResult(records=records, crashed=plant.crashed.copy(),
                       saturated_fraction=saturated / max(n, 1),
                       weights_norm=None if weights is None
                       else np.linalg.norm(weights, axis=(1, 2)),
                       final_weights=weights)


def _log_command(log: dict[str, np.ndarray], k: int, out: ControlOutput) -> None:
    """The command on the rotors into row ``k`` of the log, beside sample ``k`` (delivered or
    lost: the vehicle's measured error counts either way) and the true disturbance, which the
    loop wrote when it took the sample."""
    force = log["force_body_n"][k]
    force[:, :2] = 0.0
    force[:, 2] = out.thrust_n
    log["torque_body_nm"][k] = out.torque_nm
    log["attitude_reference_wxyz"][k] = out.attitude_reference_wxyz
    log["disturbance_estimate"][k] = out.disturbance_estimate
    log["sliding_surface"][k] = out.sliding_surface
