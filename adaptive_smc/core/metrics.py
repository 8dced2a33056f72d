"""Flight metrics: tracking error, control effort, saturation and disturbance estimation.

Pure NumPy (no ROS, no plotting). Every function takes a
:class:`~adaptive_smc.flight_record.FlightRecord` — one row per odometry sample, world ENU
positions in m, body FLU wrench in N and N·m — and returns plain floats, so the results go
straight into JSON.

Conventions:

* Tracking error ``e = p − p_r`` [m] from the series ``position_m`` (measured odometry, what
  the controller saw, as the paper's Vicon data) and ``reference_position_m``.
* Averages are over samples. Odometry comes at a fixed rate, so a sample mean is the time
  mean over the flight.
* Rows holding NaN in any of the series a metric reads are ignored (a bag row with no matching
  message is NaN; see :func:`adaptive_smc.bag.read_flight_bag`). A metric with no usable row,
  or whose series the record lacks, is NaN.

The headline metric is the paper's *absolute error 1-norm* of Fig. 9 (Kim et al., "Adaptive
control for a VTOL UAV operating near a wall"): per axis, the mean of ``|e|`` over the flight,
i.e. the discrete 1-norm ``‖e‖₁`` divided by the number of samples, in m.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from adaptive_smc.core.vehicle import VehicleParams, rotor_thrusts_from_wrench
from adaptive_smc.flight_record import FlightRecord

#: Position axes, in the column order of the position series.
AXES: tuple[str, str, str] = ("x", "y", "z")

#: Components of the 6-vector disturbance series: x, y, z [m/s²], roll, pitch, yaw [rad/s²].
DISTURBANCE_COMPONENTS: tuple[str, ...] = ("x", "y", "z", "roll", "pitch", "yaw")

#: Tracking error beyond which a flight counts as diverged [m].
DIVERGED_ERROR_M = 5.0

#: Tolerance on the rotor limits when counting saturated samples [N].
SATURATION_TOLERANCE_N = 1e-9

#: Fraction of a flight with a clipped rotor beyond which :func:`failure_kind` calls it
#: ``saturated``: for a fifth of the flight the controller's law is not what the motors do.
SATURATED_FAILURE_FRACTION = 0.2

#: What :func:`failure_kind` returns, most severe first.
FAILURE_KINDS: tuple[str, ...] = ("crash-ground", "crash-wall", "diverged", "saturated")

_NAN = float("nan")


# --------------------------------------------------------------------------- helpers


def _series(record: FlightRecord, name: str) -> np.ndarray | None:
    """The (n, k) series ``name`` of ``record``, or None if the record lacks it."""
    return record.series.get(name)


def _valid_rows(*arrays: np.ndarray) -> np.ndarray:
    """(n,) mask of the rows that hold no NaN in any of ``arrays`` (each (n, k))."""
    mask = np.ones(arrays[0].shape[0], dtype=bool)
    for array in arrays:
        mask &= ~np.isnan(array).any(axis=1)
    return mask


def _per_axis(values: np.ndarray | None) -> dict[str, float]:
    """``{"x": v[0], "y": v[1], "z": v[2]}`` as floats (all NaN when ``values`` is None)."""
    if values is None:
        return dict.fromkeys(AXES, _NAN)
    return {axis: float(value) for axis, value in zip(AXES, values)}


def tracking_error(record: FlightRecord) -> np.ndarray | None:
    """Tracking error ``p − p_r`` (m, 3) [m] over the rows without NaN, world ENU.

    Returns None if the record lacks ``position_m`` or ``reference_position_m``.
    Non-finite values other than NaN (an exploded simulation's ±inf) are kept.
    """
    position = _series(record, "position_m")
    reference = _series(record, "reference_position_m")
    if position is None or reference is None:
        return None
    rows = _valid_rows(position, reference)
    return position[rows] - reference[rows]


def _error_statistic(record: FlightRecord, statistic) -> dict[str, float]:
    """``statistic`` (a reduction over axis 0 of |e|) per axis; NaN without usable rows."""
    error = tracking_error(record)
    if error is None or error.shape[0] == 0:
        return _per_axis(None)
    return _per_axis(statistic(np.abs(error)))


def flight_duration_s(record: FlightRecord) -> float:
    """Time the samples cover [s]: n samples × the median sample period (0 for n < 2).

    For a simulated flight of n samples at a fixed odometry rate this is the flight length
    (e.g. 8000 samples at 100 Hz → 80 s), one period more than the first-to-last span.
    """
    stamps = record.stamp_ns
    if stamps.size < 2:
        return 0.0
    return float(stamps.size * np.median(np.diff(stamps)) * 1e-9)


# --------------------------------------------------------------------------- tracking


def tracking_error_1norm(record: FlightRecord) -> dict[str, float]:
    """The paper's absolute error 1-norm (Fig. 9) per axis: mean over the flight of |p − p_r|.

    Returns:
        ``{"x": m, "y": m, "z": m}`` [m]: ``Σ_k |e_k| / n`` over the n samples without NaN in
        ``position_m`` or ``reference_position_m``. A constant offset of 0.1 m gives 0.1; a
        sinusoidal error of amplitude A over whole periods gives 2A/π.
    """
    return _error_statistic(record, lambda abs_error: abs_error.mean(axis=0))


def tracking_error_rms(record: FlightRecord) -> dict[str, float]:
    """Root-mean-square tracking error per axis, ``sqrt(mean(e²))`` [m] (≥ the 1-norm)."""
    return _error_statistic(record, lambda abs_error: np.sqrt((abs_error ** 2).mean(axis=0)))


def tracking_error_max(record: FlightRecord) -> dict[str, float]:
    """Largest absolute tracking error per axis over the flight, ``max |e|`` [m]."""
    return _error_statistic(record, lambda abs_error: abs_error.max(axis=0))


# --------------------------------------------------------------------------- control effort


def _wrench(record: FlightRecord) -> tuple[np.ndarray, np.ndarray] | None:
    """Collective thrust (m,) [N] and body torque (m, 3) [N·m] over the rows without NaN."""
    force = _series(record, "force_body_n")
    torque = _series(record, "torque_body_nm")
    if force is None or torque is None:
        return None
    rows = _valid_rows(force, torque)
    return force[rows, 2], torque[rows]


def thrust_deviation_rms(record: FlightRecord, vehicle: VehicleParams | None = None) -> float:
    """RMS of the commanded collective thrust's deviation from hover, ``sqrt(mean((T − m g)²))``.

    Thrust T is ``force_body_n[:, 2]`` (``cmd/wrench`` force.z); m g is ``vehicle``'s hover
    thrust (default :class:`VehicleParams`). Unit: N. Measures how hard the altitude loop works.
    """
    wrench = _wrench(record)
    if wrench is None or wrench[0].size == 0:
        return _NAN
    hover = (vehicle or VehicleParams()).hover_thrust_n
    return float(np.sqrt(np.mean((wrench[0] - hover) ** 2)))


def torque_rms(record: FlightRecord) -> float:
    """RMS of the commanded body-torque norm, ``sqrt(mean(|τ|²))`` [N·m] (attitude effort)."""
    wrench = _wrench(record)
    if wrench is None or wrench[1].shape[0] == 0:
        return _NAN
    return float(np.sqrt(np.mean(np.sum(wrench[1] ** 2, axis=1))))


def saturation_fraction(record: FlightRecord, vehicle: VehicleParams | None = None) -> float:
    """Fraction (0…1) of samples whose commanded wrench needs a rotor thrust beyond its limits.

    The wrench ``[T, τ]`` of each sample is allocated to the four rotor thrusts by the
    unclamped inverse of Eq. (5) (:func:`~adaptive_smc.core.vehicle.rotor_thrusts_from_wrench`);
    the sample is saturated if any rotor falls below ``rotor_thrust_min_n`` or above
    ``rotor_thrust_max_n`` of ``vehicle`` (default :class:`VehicleParams`). Dimensionless.
    """
    wrench = _wrench(record)
    if wrench is None or wrench[0].size == 0:
        return _NAN
    vehicle = vehicle or VehicleParams()
    rotors = rotor_thrusts_from_wrench(vehicle, wrench[0], wrench[1])
    low = rotors < vehicle.rotor_thrust_min_n - SATURATION_TOLERANCE_N
    high = rotors > vehicle.rotor_thrust_max_n + SATURATION_TOLERANCE_N
    return float(np.mean(np.any(low | high, axis=1)))


# --------------------------------------------------------------------------- disturbance


def _pearson(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson correlation of two 1-D series; NaN if either is constant or has < 2 samples."""
    if a.size < 2 or np.ptp(a) == 0.0 or np.ptp(b) == 0.0:
        return _NAN
    da, db = a - a.mean(), b - b.mean()
    denominator = np.sqrt(np.sum(da * da) * np.sum(db * db))
    if not np.isfinite(denominator) or denominator == 0.0:
        return _NAN
    return float(np.clip(np.sum(da * db) / denominator, -1.0, 1.0))


def disturbance_tracking(record: FlightRecord) -> dict[str, dict[str, float]]:
    """How well the controller's disturbance estimate Δ̂ follows the plant's true disturbance Δ.

    Reads ``disturbance_estimate`` and ``true_disturbance`` (rows with NaN ignored).

    Returns:
        ``{component: {"rms_error": r, "correlation": c}}`` for the components x, y, z
        (r in m/s²) and roll, pitch, yaw (r in rad/s²): r = ``sqrt(mean((Δ̂ − Δ)²))``; c = the
        Pearson correlation of Δ̂ and Δ (dimensionless, −1…1), NaN when either series is
        constant (e.g. the non-adaptive controller's Δ̂ ≡ 0). All NaN if a series is missing.
    """
    estimate = _series(record, "disturbance_estimate")
    truth = _series(record, "true_disturbance")
    if estimate is None or truth is None:
        return {c: {"rms_error": _NAN, "correlation": _NAN} for c in DISTURBANCE_COMPONENTS}
    rows = _valid_rows(estimate, truth)
    estimate, truth = estimate[rows], truth[rows]
    out = {}
    for column, component in enumerate(DISTURBANCE_COMPONENTS):
        diff = estimate[:, column] - truth[:, column]
        rms = float(np.sqrt(np.mean(diff ** 2))) if diff.size else _NAN
        out[component] = {"rms_error": rms,
                          "correlation": _pearson(estimate[:, column], truth[:, column])}
    return out


# --------------------------------------------------------------------------- failure


def flight_failed(record: FlightRecord, max_error_m: float = DIVERGED_ERROR_M) -> bool:
    """True if the flight cannot count as a successful one.

    A flight failed if its metadata says it crashed (``meta["crashed"]``, set by the
    simulator on ground/wall contact), if it has no samples or lacks the position series, if
    any position is non-finite, or if the tracking error ever exceeds ``max_error_m`` [m]
    (default 5 m) on any axis.
    """
    if record.meta.get("crashed"):
        return True
    position = _series(record, "position_m")
    if position is None or position.shape[0] == 0 or not np.all(np.isfinite(position)):
        return True
    error = tracking_error(record)
    return bool(error is not None and error.size and np.max(np.abs(error)) > max_error_m)


def failure_kind(record: FlightRecord, vehicle: VehicleParams | None = None,
                 max_saturated_fraction: float = SATURATED_FAILURE_FRACTION) -> str | None:
    """Why a flight failed, or None: one of :data:`FAILURE_KINDS`, the first that applies.

    * ``crash-ground`` / ``crash-wall``: the simulator's crash flag with its cause
      (``meta["crash_cause"]``: a rotor hub below the ground or a hard landing; a rotor disc
      touching the wall). A crash whose state stopped being finite is ``diverged``.
    * ``diverged``: :func:`flight_failed` for any other reason (no samples, a non-finite
      position, or an error beyond :data:`DIVERGED_ERROR_M`).
    * ``saturated``: more than ``max_saturated_fraction`` of the samples need a rotor beyond
      its limits (:func:`saturation_fraction` with ``vehicle``).
    """
    cause = record.meta.get("crash_cause")
    if record.meta.get("crashed") and cause in ("ground", "wall"):
        return f"crash-{cause}"
    if flight_failed(record):
        return "diverged"
    if saturation_fraction(record, vehicle) > max_saturated_fraction:
        return "saturated"
    return None


# --------------------------------------------------------------------------- bundle


@dataclass
class FlightMetrics:
    """All metrics of one flight (see the functions of this module for definitions).

    Attributes:
        name, case, formulation, seed: the record's header.
        samples: number of rows n.
        duration_s: flight length, :func:`flight_duration_s` [s].
        error_1norm: paper Fig. 9 absolute error 1-norm per axis, mean |e| [m].
        error_rms: RMS tracking error per axis [m].
        error_max: max |e| per axis [m].
        thrust_deviation_rms_n: RMS of T − m g [N].
        torque_rms_nm: RMS body-torque norm [N·m].
        saturation_fraction: fraction of samples needing a rotor beyond its limits (0…1).
        disturbance: per component ``{"rms_error", "correlation"}`` of Δ̂ vs Δ.
        failed: :func:`flight_failed`.
    """

    name: str
    case: str
    formulation: str
    seed: int
    samples: int
    duration_s: float
    error_1norm: dict[str, float]
    error_rms: dict[str, float]
    error_max: dict[str, float]
    thrust_deviation_rms_n: float
    torque_rms_nm: float
    saturation_fraction: float
    disturbance: dict[str, dict[str, float]] = field(default_factory=dict)
    failed: bool = False

    def to_dict(self) -> dict:
        """The metrics as a plain dict (NaN kept as float NaN)."""
        return asdict(self)


def flight_metrics(record: FlightRecord, vehicle: VehicleParams | None = None) -> FlightMetrics:
    """Every metric of ``record``; ``vehicle`` (default :class:`VehicleParams`) gives m g and
    the rotor limits used by the effort and saturation metrics."""
    return FlightMetrics(
        name=record.name, case=record.case, formulation=record.formulation,
        seed=int(record.seed), samples=len(record), duration_s=flight_duration_s(record),
        error_1norm=tracking_error_1norm(record),
        error_rms=tracking_error_rms(record),
        error_max=tracking_error_max(record),
        thrust_deviation_rms_n=thrust_deviation_rms(record, vehicle),
        torque_rms_nm=torque_rms(record),
        saturation_fraction=saturation_fraction(record, vehicle),
        disturbance=disturbance_tracking(record),
        failed=flight_failed(record),
    )
