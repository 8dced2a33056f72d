"""From a desired acceleration to collective thrust and attitude reference (thrust vectoring).

Shared by the cascaded ASMC (:mod:`.asmc`, formulation ``cascaded``) and the cascaded PID
(:mod:`.cascaded_pid`). A multirotor can only push along its body z axis, so a desired
acceleration ``a`` (world ENU) asks for the specific thrust ``f = a + g e_z``: the desired body
z axis is ``f/|f|``, the heading completes the attitude, and the collective thrust per unit
mass is the projection of ``f`` on the *current* body z axis (so that a tilt still in progress
does not produce a vertical error). The construction is the standard one of T. Lee, M. Leok,
N. H. McClamroch, "Geometric tracking control of a quadrotor UAV on SE(3)", CDC 2010, and of
PX4's ``ControlMath::thrustToAttitude`` / ``bodyzToAttitude`` (``src/modules/mc_pos_control``).

The law is written once, as compiled scalar kernels (:func:`specific_thrust`,
:func:`thrust_and_attitude`) that the controllers' kernels call per vehicle.
"""

from __future__ import annotations

import math

from ..jit import kernel
from ..vehicle import GRAVITY_MPS2

MIN_VERTICAL_FRACTION = 0.1
"""Smallest vertical specific thrust kept, as a fraction of g (the thrust never points down)."""


@kernel
def specific_thrust(a_x: float, a_y: float, a_z: float,
                    max_tilt_rad: float) -> tuple[float, float, float, bool]:
    """Specific thrust ``f = a + g e_z`` [m/s²] for a desired acceleration ``a`` [m/s²], limited.

    The vertical part is kept (at least :data:`MIN_VERTICAL_FRACTION` g) and the horizontal
    part scaled so that the tilt ``atan(|f_xy|/f_z)`` stays within ``max_tilt_rad`` — vertical
    priority, as PX4's ``ControlMath::limitTilt``.

    Returns:
        ``(f_x, f_y, f_z, limited)``; ``limited`` is True where the tilt limit acted.
    """
    f_z = max(a_z + GRAVITY_MPS2, MIN_VERTICAL_FRACTION * GRAVITY_MPS2)
    horizontal = math.sqrt(a_x * a_x + a_y * a_y)
    limit = f_z * math.tan(max_tilt_rad)
    scale = min(1.0, limit / max(horizontal, 1e-12))
    return a_x * scale, a_y * scale, f_z, horizontal > limit


@kernel
def thrust_and_attitude(f_x: float, f_y: float, f_z: float, yaw_rad: float, w: float, x: float,
                        y: float, z: float, u1_max: float) -> tuple[float, float, float, float]:
    """Collective thrust per unit mass and attitude reference for a specific thrust ``f``.

    Args:
        f_x, f_y, f_z: specific thrust [m/s²] (world ENU, ``f_z > 0``), e.g. from
            :func:`specific_thrust`.
        yaw_rad: heading reference ψ_r [rad].
        w, x, y, z: current attitude quaternion world←body.
        u1_max: largest collective thrust per unit mass [m/s²].

    Returns:
        ``(u1, φ_r, θ_r, ψ_r)``: ``u1 = f · (R e_z)`` clipped to ``[0, u1_max]`` [m/s²] and the
        ZYX Euler angles [rad] of ``R_d = [x_d, y_d, z_d]`` with ``z_d = f/|f|`` and
        ``y_d ∝ z_d × [cos ψ_r, sin ψ_r, 0]``.
    """
    norm = math.sqrt(f_x * f_x + f_y * f_y + f_z * f_z)
    zx, zy, zz = f_x / norm, f_y / norm, f_z / norm
    ch, sh = math.cos(yaw_rad), math.sin(yaw_rad)
    yx, yy, yz = -zz * sh, zz * ch, zx * sh - zy * ch
    yn = math.sqrt(yx * yx + yy * yy + yz * yz)
    yx, yy, yz = yx / yn, yy / yn, yz / yn
    xx, xy, xz = yy * zz - yz * zy, yz * zx - yx * zz, yx * zy - yy * zx
    body_z = (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y))
    u1 = min(max(f_x * body_z[0] + f_y * body_z[1] + f_z * body_z[2], 0.0), u1_max)
    # ZYX Euler angles of R_d: φ = atan2(R21, R22), θ = −asin(R20), ψ = atan2(R10, R00).
    return (u1, math.atan2(yz, zz), -math.asin(min(max(xz, -1.0), 1.0)), math.atan2(xy, xx))
