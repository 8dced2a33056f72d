"""Rotations in the package's one convention.

Convention (brief §3, REP-103): world ENU (z up), body FLU. Euler angles are ZYX,
``R = Rz(ψ) Ry(θ) Rx(φ)`` — the convention of the paper's Eq. (6)–(7), whose thrust direction
``R e_z = [cφ sθ cψ + sφ sψ, cφ sθ sψ − sφ cψ, cφ cθ]`` is exactly Eq. (6)–(8).
Quaternions are Hamilton, ``[w, x, y, z]``, and rotate body vectors into the world
(``v_world = q ⊗ v_body ⊗ q*``). Conversions to NED/FRD live only in the MAVLink layer.

Each conversion is written once, component-wise, over a numeric namespace ``ops``
(:mod:`.numeric`: floats or (B,) arrays); the array functions (``(..., k)`` in, ``(..., k)``
out) are thin wrappers over those.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import kernel
from .numeric import BATCH

# --- compiled scalar forms (one vehicle's components; also called inside other kernels) ----

@kernel
def euler_from_quaternion(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """ZYX Euler angles ``(φ, θ, ψ)`` [rad] of a unit quaternion; θ ∈ [−π/2, π/2]."""
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(min(max(2.0 * (w * y - z * x), -1.0), 1.0))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


@kernel
def quaternion_from_euler(roll: float, pitch: float,
                          yaw: float) -> tuple[float, float, float, float]:
    """Unit quaternion ``(w, x, y, z)`` of ``Rz(ψ) Ry(θ) Rx(φ)`` (angles in rad)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (cy * cp * cr + sy * sp * sr, cy * cp * sr - sy * sp * cr,
            cy * sp * cr + sy * cp * sr, sy * cp * cr - cy * sp * sr)


@kernel
def euler_rates_from_body_rates(roll: float, pitch: float, p: float, q: float,
                                r: float) -> tuple[float, float, float]:
    """ZYX Euler-angle rates ``(φ̇, θ̇, ψ̇)`` from body rates ``ω = [p, q, r]`` (FLU, rad/s).

    ``φ̇ = p + (q sφ + r cφ) tθ``, ``θ̇ = q cφ − r sφ``, ``ψ̇ = (q sφ + r cφ)/cθ``
    (standard kinematics, e.g. R. W. Beard, T. W. McLain, *Small Unmanned Aircraft*, 2012,
    Eq. (3.3)). ``cos θ`` is kept ≥ 10⁻³ so the result stays finite (θ from
    :func:`euler_from_quaternion` is never beyond ±π/2).
    """
    sr, cr = math.sin(roll), math.cos(roll)
    cp = max(math.cos(pitch), 1e-3)
    qs_rc = q * sr + r * cr
    return p + qs_rc * math.sin(pitch) / cp, q * cr - r * sr, qs_rc / cp


# --- component-wise forms (ops: SCALAR or BATCH) -------------------------------------------

def euler_from_quaternion_ops(ops, w, x, y, z) -> tuple:
    """ZYX Euler angles ``(φ, θ, ψ)`` [rad] of a unit quaternion; θ ∈ [−π/2, π/2]."""
    roll = ops.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = ops.arcsin(ops.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    yaw = ops.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def quaternion_from_euler_ops(ops, roll, pitch, yaw) -> list:
    """Unit quaternion ``[w, x, y, z]`` of ``Rz(ψ) Ry(θ) Rx(φ)`` (angles in rad)."""
    cr, sr = ops.cos(0.5 * roll), ops.sin(0.5 * roll)
    cp, sp = ops.cos(0.5 * pitch), ops.sin(0.5 * pitch)
    cy, sy = ops.cos(0.5 * yaw), ops.sin(0.5 * yaw)
    return [cy * cp * cr + sy * sp * sr, cy * cp * sr - sy * sp * cr,
            cy * sp * cr + sy * cp * sr, sy * cp * cr - cy * sp * sr]


def euler_rates_from_body_rates_ops(ops, roll, pitch, p, q, r) -> list:
    """ZYX Euler-angle rates ``[φ̇, θ̇, ψ̇]`` from body rates ``ω = [p, q, r]`` (FLU, rad/s).

    ``φ̇ = p + (q sφ + r cφ) tθ``, ``θ̇ = q cφ − r sφ``, ``ψ̇ = (q sφ + r cφ)/cθ``
    (standard kinematics, e.g. R. W. Beard, T. W. McLain, *Small Unmanned Aircraft*, 2012,
    Eq. (3.3)). ``cos θ`` is kept ≥ 10⁻³ so the result stays finite (θ from
    :func:`euler_from_quaternion_ops` is never beyond ±π/2).
    """
    sr, cr = ops.sin(roll), ops.cos(roll)
    cp = ops.maximum(ops.cos(pitch), 1e-3)
    qs_rc = q * sr + r * cr
    return [p + qs_rc * ops.sin(pitch) / cp, q * cr - r * sr, qs_rc / cp]


# --- array forms ---------------------------------------------------------------------------

def quat_multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product ``p ⊗ q`` of ``(..., 4)`` quaternions ``[w, x, y, z]``."""
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack([
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    ], axis=-1)


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternion with ``w >= 0`` (q and −q are the same rotation)."""
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0.0, -q, q)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix world←body ``(..., 3, 3)`` of unit quaternions ``(..., 4)``."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    xx, yy, zz, xy, xz, yz = x * x, y * y, z * z, x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    flat = np.stack([1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy),
                     2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx),
                     2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy)], axis=-1)
    return flat.reshape(flat.shape[:-1] + (3, 3))


def quat_to_euler_zyx(q: np.ndarray) -> np.ndarray:
    """Euler ZYX angles ``(..., 3) = [φ, θ, ψ]`` [rad] of unit quaternions ``(..., 4)``."""
    return np.stack(euler_from_quaternion_ops(BATCH, *np.moveaxis(q, -1, 0)), axis=-1)


def euler_zyx_to_quat(euler: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` (w ≥ 0) of Euler ZYX angles ``(..., 3)`` [rad]."""
    return quat_normalize(np.stack(quaternion_from_euler_ops(BATCH, *np.moveaxis(euler, -1, 0)),
                                   axis=-1))


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Angle wrapped to [−π, π)."""
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def small_rotation_quat(rotvec: np.ndarray) -> np.ndarray:
    """Quaternion of a rotation vector ``(..., 3)`` [rad] (exact exponential map)."""
    angle = np.linalg.norm(rotvec, axis=-1, keepdims=True)
    half = 0.5 * angle
    scale = np.where(angle > 1e-12, np.sin(half) / np.maximum(angle, 1e-300), 0.5)
    return np.concatenate([np.cos(half), rotvec * scale], axis=-1)


def quat_to_rotvec(q: np.ndarray) -> np.ndarray:
    """Rotation vector ``(..., 3)`` [rad] of unit quaternions ``(..., 4)`` (exact logarithm map,
    the inverse of :func:`small_rotation_quat`; angle in [0, π])."""
    q = quat_normalize(q)
    vec = q[..., 1:]
    norm = np.linalg.norm(vec, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(norm, q[..., :1])
    scale = np.where(norm > 1e-12, angle / np.maximum(norm, 1e-300), 2.0)
    return vec * scale
