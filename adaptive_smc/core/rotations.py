"""Rotations in the package's one convention.

Convention (brief §3, REP-103): world ENU (z up), body FLU. Euler angles are ZYX,
``R = Rz(ψ) Ry(θ) Rx(φ)`` — the convention of the paper's Eq. (6)–(7), whose thrust direction
``R e_z = [cφ sθ cψ + sφ sψ, cφ sθ sψ − sφ cψ, cφ cθ]`` is exactly Eq. (6)–(8).
Quaternions are Hamilton, ``[w, x, y, z]``, and rotate body vectors into the world
(``v_world = q ⊗ v_body ⊗ q*``). Conversions to NED/FRD live only in the MAVLink layer.

Each conversion is written once, as a compiled kernel on one rotation's components
(:mod:`.jit`; callable from Python with floats and from other kernels); the array functions
(``(..., k)`` in, ``(..., k)`` out) are loops over those.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import kernel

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


@kernel
def rotation_matrix(w: float, x: float, y: float, z: float) -> tuple[float, ...]:
    """Rotation matrix world←body of a unit quaternion, row-major ``(r00, r01, …, r22)``."""
    xx, yy, zz, xy, xz, yz = x * x, y * y, z * z, x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    return (1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy),
            2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx),
            2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy))


@kernel
def quaternion_product(pw: float, px: float, py: float, pz: float, qw: float, qx: float,
                       qy: float, qz: float) -> tuple[float, float, float, float]:
    """Hamilton product ``p ⊗ q`` of quaternions ``[w, x, y, z]``."""
    return (pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw)


@kernel
def rotation_vector_quaternion(x: float, y: float,
                               z: float) -> tuple[float, float, float, float]:
    """Quaternion of the rotation vector ``(x, y, z)`` [rad] (exact exponential map)."""
    angle = math.sqrt(x * x + y * y + z * z)
    half = 0.5 * angle
    scale = math.sin(half) / angle if angle > 1e-12 else 0.5
    return math.cos(half), x * scale, y * scale, z * scale


# --- array forms (..., k): loops over the compiled scalar forms -----------------------------

def _rows(a: np.ndarray, width: int) -> np.ndarray:
    """``a`` (..., width) as a C-contiguous float (n, width) array (the kernels' one layout)."""
    return np.ascontiguousarray(a, dtype=float).reshape(-1, width)


@kernel
def _quat_multiply_rows(p: np.ndarray, q: np.ndarray, out: np.ndarray) -> None:
    for i in range(p.shape[0]):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = quaternion_product(
            p[i, 0], p[i, 1], p[i, 2], p[i, 3], q[i, 0], q[i, 1], q[i, 2], q[i, 3])


@kernel
def _quat_to_matrix_rows(q: np.ndarray, out: np.ndarray) -> None:
    for i in range(q.shape[0]):
        r = rotation_matrix(q[i, 0], q[i, 1], q[i, 2], q[i, 3])
        for k in range(9):
            out[i, k] = r[k]


@kernel
def _quat_to_euler_rows(q: np.ndarray, out: np.ndarray) -> None:
    for i in range(q.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = euler_from_quaternion(q[i, 0], q[i, 1], q[i, 2],
                                                                q[i, 3])


@kernel
def _euler_to_quat_rows(euler: np.ndarray, out: np.ndarray) -> None:
    for i in range(euler.shape[0]):
        w, x, y, z = quaternion_from_euler(euler[i, 0], euler[i, 1], euler[i, 2])
        norm = math.sqrt(w * w + x * x + y * y + z * z)
        sign = -1.0 if w < 0.0 else 1.0
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = (sign * w / norm, sign * x / norm,
                                                      sign * y / norm, sign * z / norm)


@kernel
def _rotvec_to_quat_rows(rotvec: np.ndarray, out: np.ndarray) -> None:
    for i in range(rotvec.shape[0]):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = rotation_vector_quaternion(
            rotvec[i, 0], rotvec[i, 1], rotvec[i, 2])


def quat_multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product ``p ⊗ q`` of ``(..., 4)`` quaternions ``[w, x, y, z]`` (broadcast)."""
    p, q = np.broadcast_arrays(np.asarray(p, dtype=float), np.asarray(q, dtype=float))
    out = np.empty(p.shape)
    _quat_multiply_rows(_rows(p, 4), _rows(q, 4), out.reshape(-1, 4))
    return out


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternion with ``w >= 0`` (q and −q are the same rotation)."""
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0.0, -q, q)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix world←body ``(..., 3, 3)`` of unit quaternions ``(..., 4)``."""
    q = np.asarray(q, dtype=float)
    out = np.empty(q.shape[:-1] + (3, 3))
    _quat_to_matrix_rows(_rows(q, 4), out.reshape(-1, 9))
    return out


def quat_to_euler_zyx(q: np.ndarray) -> np.ndarray:
    """Euler ZYX angles ``(..., 3) = [φ, θ, ψ]`` [rad] of unit quaternions ``(..., 4)``."""
    q = np.asarray(q, dtype=float)
    out = np.empty(q.shape[:-1] + (3,))
    _quat_to_euler_rows(_rows(q, 4), out.reshape(-1, 3))
    return out


def euler_zyx_to_quat(euler: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` (w ≥ 0) of Euler ZYX angles ``(..., 3)`` [rad]."""
    euler = np.asarray(euler, dtype=float)
    out = np.empty(euler.shape[:-1] + (4,))
    _euler_to_quat_rows(_rows(euler, 3), out.reshape(-1, 4))
    return out


def load_kernels() -> None:
    """Compile (or load from the cache) every kernel of this module now, for a process that
    will call them from a real-time loop: loading takes tenths of a second, which a node's
    first message must not wait for (the node runner calls this before spinning)."""
    q, v = np.array([[1.0, 0.0, 0.0, 0.0]]), np.zeros((1, 3))
    quat_multiply(q, q)
    quat_to_matrix(q)
    quat_to_euler_zyx(q)
    euler_zyx_to_quat(v)
    small_rotation_quat(v)
    euler_from_quaternion(1.0, 0.0, 0.0, 0.0)
    quaternion_from_euler(0.0, 0.0, 0.0)
    euler_rates_from_body_rates(0.0, 0.0, 0.0, 0.0, 0.0)


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Angle wrapped to [−π, π)."""
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def small_rotation_quat(rotvec: np.ndarray) -> np.ndarray:
    """Quaternion of a rotation vector ``(..., 3)`` [rad] (exact exponential map)."""
    rotvec = np.asarray(rotvec, dtype=float)
    out = np.empty(rotvec.shape[:-1] + (4,))
    _rotvec_to_quat_rows(_rows(rotvec, 3), out.reshape(-1, 4))
    return out


def quat_to_rotvec(q: np.ndarray) -> np.ndarray:
    """Rotation vector ``(..., 3)`` [rad] of unit quaternions ``(..., 4)`` (exact logarithm map,
    the inverse of :func:`small_rotation_quat`; angle in [0, π])."""
    q = quat_normalize(q)
    vec = q[..., 1:]
    norm = np.linalg.norm(vec, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(norm, q[..., :1])
    scale = np.where(norm > 1e-12, angle / np.maximum(norm, 1e-300), 2.0)
    return vec * scale
