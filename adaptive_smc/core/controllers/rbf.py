"""Gaussian radial-basis-function network of the paper, Eq. (20)–(22).

``Δ ≈ λᵀ H(ξ)`` with ``H_i(ξ) = exp(−‖ξ̄ − μ_i‖² / σ²)`` (Eq. (22)), where ξ is the network
input — the paper's ẋ (velocities and Euler rates), or ``[ẋ, position]`` so a position-dependent
effect such as the ground effect can be learned as a map (brief §4) — and ξ̄ is ξ normalised to
the box ``[low, high] → [−1, 1]`` per component (so one width σ fits inputs of different units).

Optionally a **bias neuron** ``H_{N+1} ≡ 1`` (``bias``): the network then also carries a
constant per output, whose update ``λ̂̇_{N+1} = γ_b s`` (its own rate,
``AdaptationParams.bias_rate``) is an integral of the sliding surface
(the standard remedy for an offset a basis of localised Gaussians represents only where its
neurons are active, e.g. a mass error seen at every velocity; F. L. Lewis, S. Jagannathan,
A. Yeşildirek, *Neural Network Control of Robot Manipulators and Nonlinear Systems*, 1999,
§4 — NN with a bias/threshold input). The Lyapunov argument (25)–(27) is unchanged: H is
just one feature longer.

The paper does not say where its N = 40 centres μ_i lie. Here they are the first N points of a
Halton sequence (bases 2, 3, 5, …) over the normalised box: deterministic, evenly spread in any
dimension, and independent of any random seed (J. H. Halton, Numer. Math. 2, 1960).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..jit import kernel

_PRIMES = (2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37)


def halton(n: int, dim: int) -> np.ndarray:
    """First ``n`` points (skipping 0) of the Halton sequence in [0, 1)^dim, shape (n, dim)."""
    if dim > len(_PRIMES):
        raise ValueError(f"halton: dim {dim} > {len(_PRIMES)}")
    out = np.empty((n, dim))
    for d in range(dim):
        base = _PRIMES[d]
        for i in range(n):
            k, f, x = i + 1, 1.0, 0.0
            while k > 0:
                f /= base
                x += f * (k % base)
                k //= base
            out[i, d] = x
    return out


@dataclass(frozen=True)
class RBFNetwork:
    """Gaussian RBF features ``H(ξ)`` (Eq. (22)).

    Attributes:
        low, high: (d,) bounds of the input box that the centres cover (units of the input:
            m/s, rad/s, m).
        centres: (N, d) centres μ_i in normalised units ([−1, 1]^d).
        width: σ of Eq. (22), normalised units.
        bias: one constant feature (1) after the N Gaussians (module docstring).
    """

    low: np.ndarray
    high: np.ndarray
    centres: np.ndarray
    width: float
    bias: bool = False

    @classmethod
    def halton_grid(cls, n_neurons: int, low: np.ndarray, high: np.ndarray,
                    width: float, bias: bool = False) -> RBFNetwork:
        """N centres on a Halton sequence over the box (the package default)."""
        low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
        centres = 2.0 * halton(n_neurons, low.shape[0]) - 1.0
        return cls(low=low, high=high, centres=centres, width=float(width), bias=bool(bias))

    @property
    def n_neurons(self) -> int:
        """N, the number of Gaussian neurons."""
        return self.centres.shape[0]

    @property
    def n_features(self) -> int:
        """Length of H: N, plus one with the bias neuron (rows of λ̂)."""
        return self.n_neurons + int(self.bias)

    @property
    def scale(self) -> np.ndarray:
        """(d,) factor of the normalisation ``ξ̄ = ξ·scale − offset`` ([low, high] → [−1, 1])."""
        return 2.0 / (self.high - self.low)

    @property
    def offset(self) -> np.ndarray:
        """(d,) offset of the normalisation (see :attr:`scale`)."""
        return (self.high + self.low) / (self.high - self.low)

    @property
    def exponent_gain(self) -> float:
        """``−1/σ²``, the factor of ``‖ξ̄ − μ_i‖²`` in Eq. (22)."""
        return -1.0 / (self.width * self.width)

    def features(self, xi: np.ndarray) -> np.ndarray:
        """``H(ξ)`` (B, F) for inputs ``ξ`` (B, d) (:func:`rbf_features` row by row; F =
        :attr:`n_features`)."""
        xi = np.asarray(xi, dtype=float)
        out = np.empty((xi.shape[0], self.n_features))
        scale, offset, gain = self.scale, self.offset, self.exponent_gain
        for b in range(xi.shape[0]):
            rbf_features(xi[b], self.centres, scale, offset, gain, out[b])
        return out


@kernel
def rbf_features(xi: np.ndarray, centres: np.ndarray, scale: np.ndarray, offset: np.ndarray,
                 exponent_gain: float, out: np.ndarray) -> None:
    """Eq. (22) for one input: ``out[i] = exp(−‖ξ̄ − μ_i‖²/σ²)``, ``ξ̄ = ξ·scale − offset``.

    Args:
        xi: (d,) network input ξ; centres: (N, d) μ_i (normalised units); scale, offset: (d,)
            the normalisation (:attr:`RBFNetwork.scale`, :attr:`RBFNetwork.offset`);
        exponent_gain: ``−1/σ²``; out: (N,) written with H(ξ), or (N + 1,) with the bias
            neuron's constant 1 last.
    """
    n_neurons, dim = centres.shape
    for i in range(n_neurons):
        distance2 = 0.0
        for k in range(dim):
            diff = (xi[k] * scale[k] - offset[k]) - centres[i, k]
            distance2 += diff * diff
        out[i] = math.exp(exponent_gain * distance2)
    if out.shape[0] > n_neurons:
        out[n_neurons] = 1.0
