"""Motion-capture pose → ODOMETRY or VISION_POSITION_ESTIMATE fields (ENU/FLU in, NED/FRD out).

Indoor setups feed the autopilot's estimator with external vision (PX4 EKF2 with
``EKF2_EV_CTRL``, ArduPilot EKF3 with ``VISO_TYPE`` / ``EK3_SRC1_*`` = ExternalNav). PX4's EKF2
does not use ATT_POS_MOCAP, so either of these two is sent
(https://docs.px4.io/main/en/ros/external_position_estimation.html,
https://ardupilot.org/copter/docs/common-vio-tracking-camera.html):

* ODOMETRY — pose in ``frame_id`` (default MAV_FRAME_LOCAL_FRD: the mocap room's axes, whose
  north is arbitrary, converted to a right-handed x-forward/z-down frame the same way as ENU →
  NED), velocity and rates in ``child_frame_id`` MAV_FRAME_BODY_FRD, ``estimator_type``
  MAV_ESTIMATOR_TYPE_VISION, covariance rotated into those frames (first element NaN when
  unknown, as the message definition asks);
* VISION_POSITION_ESTIMATE — position NED and Euler ZYX NED←FRD.

``time_usec`` is the odometry stamp [µs], in the bridge's own clock — the clock it answers
TIMESYNC with: ArduPilot corrects offboard timestamps for jitter itself; PX4 maps them through
the TIMESYNC offset once converged (:mod:`.clock_sync`, docs/timesync.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...core.rotations import quat_to_euler_zyx
from ..frames import (
    attitude_enu_flu_to_ned_frd,
    covariance_enu_to_ned,
    covariance_flu_to_frd,
    enu_to_ned,
    flu_to_frd,
)
from .telemetry import MAV_FRAME_BODY_FRD, MAV_FRAME_LOCAL_FRD, MAV_FRAME_LOCAL_NED

MAV_ESTIMATOR_TYPE_VISION = 2
MOCAP_MESSAGES = ("odometry", "vision_position_estimate")
MOCAP_FRAMES = {"local_frd": MAV_FRAME_LOCAL_FRD, "local_ned": MAV_FRAME_LOCAL_NED}
_UPPER = np.triu_indices(6)
UNKNOWN_COVARIANCE = (math.nan,) + (0.0,) * 20


@dataclass(frozen=True)
class MocapSample:
    """One motion-capture odometry sample, as ``nav_msgs/Odometry`` carries it.

    Attributes:
        stamp_ns: measurement time [ns].
        position_m: world ENU [m]; orientation_wxyz: ENU←FLU.
        velocity_body_mps, angular_velocity_body_radps: in base_link (FLU).
        pose_covariance, twist_covariance: row-major 6×6 (36 values) as in the ROS message,
            all zeros when unknown.
    """

    stamp_ns: int
    position_m: tuple[float, float, float]
    orientation_wxyz: tuple[float, float, float, float]
    velocity_body_mps: tuple[float, float, float]
    angular_velocity_body_radps: tuple[float, float, float]
    pose_covariance: tuple[float, ...] = (0.0,) * 36
    twist_covariance: tuple[float, ...] = (0.0,) * 36


def _upper_triangle(cov36: tuple[float, ...], rotate) -> tuple[float, ...]:
    c = np.asarray(cov36, dtype=float).reshape(6, 6)
    if not np.any(c) or not np.all(np.isfinite(c)):
        return UNKNOWN_COVARIANCE
    return tuple(float(x) for x in rotate(c)[_UPPER])


def odometry_fields(sample: MocapSample, frame: str = "local_frd") -> dict:
    """Keyword arguments of pymavlink's ``odometry_encode`` for ``sample``."""
    pos = enu_to_ned(sample.position_m)
    q = attitude_enu_flu_to_ned_frd(sample.orientation_wxyz)
    v = flu_to_frd(sample.velocity_body_mps)
    w = flu_to_frd(sample.angular_velocity_body_radps)
    return {
        "time_usec": sample.stamp_ns // 1000, "frame_id": MOCAP_FRAMES[frame],
        "child_frame_id": MAV_FRAME_BODY_FRD,
        "x": float(pos[0]), "y": float(pos[1]), "z": float(pos[2]),
        "q": [float(c) for c in q / np.linalg.norm(q)],
        "vx": float(v[0]), "vy": float(v[1]), "vz": float(v[2]),
        "rollspeed": float(w[0]), "pitchspeed": float(w[1]), "yawspeed": float(w[2]),
        "pose_covariance": _upper_triangle(sample.pose_covariance, covariance_enu_to_ned),
        "velocity_covariance": _upper_triangle(sample.twist_covariance, covariance_flu_to_frd),
        "reset_counter": 0, "estimator_type": MAV_ESTIMATOR_TYPE_VISION, "quality": 100,
    }


def vision_position_fields(sample: MocapSample) -> dict:
    """Keyword arguments of pymavlink's ``vision_position_estimate_encode`` for ``sample``."""
    pos = enu_to_ned(sample.position_m)
    roll, pitch, yaw = quat_to_euler_zyx(attitude_enu_flu_to_ned_frd(sample.orientation_wxyz))
    return {
        "usec": sample.stamp_ns // 1000, "x": float(pos[0]), "y": float(pos[1]),
        "z": float(pos[2]), "roll": float(roll), "pitch": float(pitch), "yaw": float(yaw),
        "covariance": _upper_triangle(sample.pose_covariance, covariance_enu_to_ned),
        "reset_counter": 0,
    }


def sample_is_finite(sample: MocapSample) -> bool:
    """Whether every pose and twist component is finite (covariances may hold NaN)."""
    return all(math.isfinite(x) for x in (*sample.position_m, *sample.orientation_wxyz,
                                          *sample.velocity_body_mps,
                                          *sample.angular_velocity_body_radps))
