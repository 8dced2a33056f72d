"""Ground effect: per-rotor thrust gain ``T_IGE / T_OGE`` as a function of rotor height.

Models (selected by :attr:`GroundEffectParams.model`):

``cheeseman_bennett``
    Single rotor, method of images: ``T_IGE/T_OGE = 1 / (1 − (R / 4h)²)``
    (I. C. Cheeseman, W. E. Bennett, "The effect of the ground on a helicopter rotor in forward
    flight", ARC R&M 3021, 1955). Weak for a 10-inch rotor: ≈ +3 % at h = 0.2 m.

``sanchez_cuevas`` (default)
    Multirotor fit that adds the images of the neighbouring rotors and of the central body
    (P. J. Sanchez-Cuevas, G. Heredia, A. Ollero, "Characterization of the aerodynamic ground
    effect and its influence in multirotor control", Int. J. Aerospace Eng. 2017, 1823056,
    doi:10.1155/2017/1823056), for a quadrotor

        T_IGE/T_OGE = 1 / (1 − (R/4h)² − R² h/√(d² + 4h²)³ − (R²/2) h/√(2d² + 4h²)³
                           − 2 R² h/√(b² + 4h²)³ · K_b)

    with d the distance between neighbouring rotors (l√2 for a "+" quadrotor), b the distance
    from a rotor to the vehicle centre (l) and K_b the body coefficient fitted in that paper
    (≈ 2). For the paper's vehicle (R = 0.127 m, l = 0.25 m) it gives ≈ +21 % at 0.2 m,
    ≈ +15 % at 0.25 m and ≈ +4.5 % at 0.5 m. Here each rotor is evaluated at its own height
    above the ground, so a tilted vehicle sees a moment as well.

``none``
    No ground effect (gain 1).

Both laws diverge as h → 0; the gain is clamped to ``max_gain`` (the gym-pybullet-drones
simulator likewise clips its empirical law, at +27 %; J. Panerati et al., IROS 2021) and the
height to ≥ ``min_height_m``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..jit import kernel

GROUND_EFFECT_MODELS = ("none", "cheeseman_bennett", "sanchez_cuevas")
NO_GROUND_EFFECT, CHEESEMAN_BENNETT, SANCHEZ_CUEVAS = range(3)
"""Indices of :data:`GROUND_EFFECT_MODELS`: the ``model`` argument of the compiled law."""


@dataclass(frozen=True)
class GroundEffectParams:
    """Ground-effect model choice and constants.

    Attributes:
        model: one of :data:`GROUND_EFFECT_MODELS`.
        ground_height_m: world z of the ground plane [m].
        body_coefficient: K_b of Sanchez-Cuevas et al. (dimensionless).
        max_gain: upper clamp of T_IGE/T_OGE (≥ 1).
        min_height_m: rotor heights below this are evaluated at this height [m].
    """

    model: str = "sanchez_cuevas"
    ground_height_m: float = 0.0
    body_coefficient: float = 2.0
    max_gain: float = 1.4
    min_height_m: float = 0.05

    @property
    def model_index(self) -> int:
        """Index of :attr:`model` in :data:`GROUND_EFFECT_MODELS` (ValueError if unknown)."""
        if self.model not in GROUND_EFFECT_MODELS:
            raise ValueError(f"ground_effect.model: {self.model!r}; "
                             f"allowed: {GROUND_EFFECT_MODELS}")
        return GROUND_EFFECT_MODELS.index(self.model)


@kernel
def _cube_of_root(x: float) -> float:
    """``√x³`` as ``x √x``: a square root and a product instead of ``x ** 1.5`` (a general
    power, ≈ 20 × dearer, and twelve of them per physics step); within 2 ulp of it."""
    return x * math.sqrt(x)


@kernel
def ground_effect_gain(model: int, rotor_height_m: float, rotor_radius_m: float,
                       arm_length_m: float, body_coefficient: float, max_gain: float,
                       min_height_m: float) -> float:
    """Thrust gain ``T_IGE/T_OGE`` of one rotor, clamped to [1, max_gain] (module docstring).

    Args:
        model: :attr:`GroundEffectParams.model_index`.
        rotor_height_m: rotor hub height above the ground plane [m] (the caller subtracts
            the ground plane's ``ground_height_m``).
        rotor_radius_m: propeller radius R [m].
        arm_length_m: arm length l [m] (sets d = l√2 and b = l of the multirotor fit).
        body_coefficient, max_gain, min_height_m: as in :class:`GroundEffectParams`.
    """
    if model == NO_GROUND_EFFECT:
        return 1.0
    h = max(rotor_height_m, min_height_m)
    r2 = rotor_radius_m * rotor_radius_m
    loss = r2 / (16.0 * h * h)
    if model == SANCHEZ_CUEVAS:
        d2 = 2.0 * arm_length_m * arm_length_m
        b2 = arm_length_m * arm_length_m
        four_h2 = 4.0 * h * h
        loss = (loss + r2 * h / _cube_of_root(d2 + four_h2)
                + 0.5 * r2 * h / _cube_of_root(2.0 * d2 + four_h2)
                + 2.0 * r2 * h / _cube_of_root(b2 + four_h2) * body_coefficient)
    denom = max(1.0 - loss, 1.0 / max_gain)
    return min(1.0 / denom, max_gain)
