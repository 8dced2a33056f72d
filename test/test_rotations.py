"""Rotations (adaptive_smc.core.rotations): round trips, the paper's thrust direction (Eq. (6)–(8)),
Euler-rate kinematics against finite differences, and the shared frame vectors."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from adaptive_smc.core.rotations import (
    euler_rates_from_body_rates,
    euler_zyx_to_quat,
    quat_multiply,
    quat_to_euler_zyx,
    quat_to_matrix,
    small_rotation_quat,
    wrap_angle,
)

FRAMES_JSON = Path(__file__).parent / "data" / "frames.json"

# Euler ZYX angles away from gimbal lock (|θ| ≤ 80°); yaw strictly inside (−π, π) so the
# round trip does not have to choose between −π and π.
roll_st = st.floats(-math.pi + 1e-6, math.pi - 1e-6)
pitch_st = st.floats(-math.radians(80.0), math.radians(80.0))
yaw_st = st.floats(-math.pi + 1e-6, math.pi - 1e-6)
euler_st = st.tuples(roll_st, pitch_st, yaw_st)
rate_st = st.floats(-5.0, 5.0)
body_rates_st = st.tuples(rate_st, rate_st, rate_st)
quat_st = st.tuples(*[st.floats(-1.0, 1.0)] * 4).filter(lambda q: sum(c * c for c in q) > 0.05)


def same_rotation(q1: np.ndarray, q2: np.ndarray, atol: float = 1e-9) -> bool:
    """q and −q are the same rotation."""
    return bool(np.allclose(q1, q2, atol=atol) or np.allclose(q1, -q2, atol=atol))


def angle_diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.asarray(wrap_angle(np.asarray(a) - np.asarray(b)))


@given(euler_st)
def test_euler_quaternion_euler_round_trip(euler: tuple[float, float, float]) -> None:
    back = quat_to_euler_zyx(euler_zyx_to_quat(np.array(euler)))
    np.testing.assert_allclose(angle_diff(back, euler), 0.0, atol=1e-9)


@given(quat_st)
def test_quaternion_euler_quaternion_round_trip(q: tuple[float, ...]) -> None:
    unit = np.array(q) / np.linalg.norm(q)
    euler = quat_to_euler_zyx(unit)
    if abs(math.cos(euler[1])) < 1e-3:  # gimbal lock: roll and yaw not separable
        return
    assert same_rotation(euler_zyx_to_quat(euler), unit, atol=1e-7)


def test_euler_zyx_to_quat_is_unit_with_nonnegative_w() -> None:
    rng = np.random.default_rng(1)
    q = euler_zyx_to_quat(rng.uniform(-4.0, 4.0, size=(200, 3)))
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    assert np.all(q[:, 0] >= 0.0)


@given(quat_st)
def test_quat_to_matrix_is_a_proper_rotation(q: tuple[float, ...]) -> None:
    r = quat_to_matrix(np.array(q) / np.linalg.norm(q))
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-12)


def elementary(axis: int, angle: float) -> np.ndarray:
    """Rx, Ry or Rz (active, right-handed)."""
    c, s = math.cos(angle), math.sin(angle)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
    return r


@given(euler_st)
def test_matrix_is_rz_ry_rx(euler: tuple[float, float, float]) -> None:
    roll, pitch, yaw = euler
    expected = elementary(2, yaw) @ elementary(1, pitch) @ elementary(0, roll)
    np.testing.assert_allclose(quat_to_matrix(euler_zyx_to_quat(np.array(euler))), expected,
                               atol=1e-12)


@given(euler_st)
def test_matrix_third_column_is_the_papers_thrust_direction(
        euler: tuple[float, float, float]) -> None:
    """Eq. (6)–(8): body z in the world = [cφsθcψ + sφsψ, cφsθsψ − sφcψ, cφcθ]."""
    phi, theta, psi = euler
    cf, sf, ct, stt, cp, sp = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                               math.cos(psi), math.sin(psi))
    paper = [cf * stt * cp + sf * sp, cf * stt * sp - sf * cp, cf * ct]
    np.testing.assert_allclose(quat_to_matrix(euler_zyx_to_quat(np.array(euler)))[:, 2], paper,
                               atol=1e-12)


def test_hand_checked_thrust_directions() -> None:
    """+pitch tilts body z toward +x, +roll toward −y (ENU/FLU); yaw turns body x toward +y."""
    cases = {(0.0, 0.3, 0.0): (math.sin(0.3), 0.0, math.cos(0.3)),
             (0.3, 0.0, 0.0): (0.0, -math.sin(0.3), math.cos(0.3))}
    for euler, body_z in cases.items():
        np.testing.assert_allclose(quat_to_matrix(euler_zyx_to_quat(np.array(euler)))[:, 2],
                                   body_z, atol=1e-12)
    r = quat_to_matrix(euler_zyx_to_quat(np.array([0.0, 0.0, math.pi / 2])))
    np.testing.assert_allclose(r[:, 0], [0.0, 1.0, 0.0], atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(st.tuples(st.floats(-1.2, 1.2), st.floats(-1.0, 1.0), yaw_st), body_rates_st)
def test_euler_rates_match_finite_difference_of_integrated_rotation(
        euler: tuple[float, float, float], omega: tuple[float, float, float]) -> None:
    """Integrate q̇ = ½ q ⊗ [0, ω] (exactly, ω constant in the body) and difference the angles."""
    q0 = euler_zyx_to_quat(np.array(euler))
    h = 1e-5
    step = small_rotation_quat(np.array(omega) * h)
    back = small_rotation_quat(-np.array(omega) * h)
    plus = quat_to_euler_zyx(quat_multiply(q0, step))
    minus = quat_to_euler_zyx(quat_multiply(q0, back))
    numeric = angle_diff(plus, minus) / (2.0 * h)
    roll, pitch, _ = quat_to_euler_zyx(q0)
    analytic = np.array(euler_rates_from_body_rates(roll, pitch, *omega))
    np.testing.assert_allclose(analytic, numeric, rtol=1e-5, atol=1e-5)


def test_euler_rates_hand_checked() -> None:
    """Level: Euler rates equal body rates; rolled 90°: body q is a yaw rate, body r a −pitch
    rate."""
    np.testing.assert_allclose(euler_rates_from_body_rates(0.0, 0.0, 0.1, 0.2, 0.3),
                               [0.1, 0.2, 0.3], atol=1e-15)
    np.testing.assert_allclose(euler_rates_from_body_rates(math.pi / 2, 0.0, 0, 1.0, 0),
                               [0.0, 0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(euler_rates_from_body_rates(math.pi / 2, 0.0, 0, 0, 1.0),
                               [0.0, -1.0, 0.0], atol=1e-15)


def test_euler_rates_stay_finite_at_gimbal_lock() -> None:
    rates = euler_rates_from_body_rates(0.3, math.pi / 2, 1.0, 1.0, 1.0)
    assert all(math.isfinite(v) for v in rates)


def load_frames() -> dict:
    return json.loads(FRAMES_JSON.read_text(encoding="utf-8"))


def test_frames_json_has_attitude_cases() -> None:
    assert load_frames()["attitude"], "test/data/frames.json has no attitude cases"


@pytest.mark.parametrize("case", load_frames()["attitude"], ids=lambda c: c["case"])
def test_frames_json_enu_flu_quaternions(case: dict) -> None:
    q = euler_zyx_to_quat(np.radians(case["enu_flu_rpy_deg"]))
    assert same_rotation(q, np.array(case["enu_flu_quat_wxyz"]), atol=1e-9), case["case"]
    # and back: the published quaternion has the published angles
    back = np.degrees(quat_to_euler_zyx(np.array(case["enu_flu_quat_wxyz"])))
    np.testing.assert_allclose(angle_diff(np.radians(back), np.radians(case["enu_flu_rpy_deg"])),
                               0.0, atol=1e-9)


def test_load_kernels_leaves_nothing_to_compile_at_first_use() -> None:
    """The node runner calls rotations.load_kernels() before spinning: afterwards every kernel
    of the module has its compiled signature, so no message waits for numba (the fourth and
    fifth clean-clone CI runs lost ≈ 50 mocap poses while the node loaded them at its first)."""
    import subprocess
    import sys

    probe = ("from adaptive_smc.core import rotations as r\n"
             "r.load_kernels()\n"
             "names = ['_quat_multiply_rows', '_quat_to_matrix_rows', '_quat_to_euler_rows',\n"
             "         '_euler_to_quat_rows', '_rotvec_to_quat_rows', 'euler_from_quaternion',\n"
             "         'quaternion_from_euler', 'euler_rates_from_body_rates']\n"
             "print([n for n in names if not getattr(r, n).signatures])\n")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          timeout=300, check=True)
    assert done.stdout.strip() == "[]", done.stdout + done.stderr
