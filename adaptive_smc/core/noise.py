"""Seeded, batch-independent random streams.

Each flight owns its generators (``numpy.random.default_rng`` on a ``SeedSequence`` spawned per
stream), so a flight's noise depends only on its seed and the stream's name — not on which
other flights share its batch or on whether another effect is switched on. Draws are made in
fixed-size chunks for speed; the chunking is part of the determinism contract (same seed, same
chunk size → bit-identical series).
"""

from __future__ import annotations

import zlib

import numpy as np


def stream_rng(seed: int, stream: str) -> np.random.Generator:
    """Generator for one named stream of one flight (independent of every other stream)."""
    key = zlib.crc32(stream.encode("utf-8"))
    return np.random.default_rng(np.random.SeedSequence([int(seed), key]))


class NormalStream:
    """Standard-normal draws ``(B, width)`` per call, one generator per flight.

    Args:
        seeds: one seed per flight (B,).
        stream: stream name, e.g. ``"turbulence"``.
        width: numbers per flight per draw.
        chunk: draws generated at once per flight.

    Attributes:
        buffer: ``(chunk, B, width)`` the current chunk; compiled kernels read their sample
            ``buffer[k]`` at the index :meth:`next_index` returned.
    """

    def __init__(self, seeds: list[int], stream: str, width: int, chunk: int = 512) -> None:
        self._rngs = [stream_rng(s, stream) for s in seeds]
        self._width = width
        self._chunk = chunk
        self.buffer = np.empty((0, len(seeds), width))
        self._next = 0

    def next_index(self) -> int:
        """Index into :attr:`buffer` of the next ``(B, width)`` sample, which this consumes
        (the buffer is refilled first when used up: read it after this call)."""
        self.available()
        return self.consume(1)

    def available(self) -> int:
        """Samples left in :attr:`buffer` (≥ 1: a used-up buffer is refilled first, so read
        the buffer after this call)."""
        if self._next >= self.buffer.shape[0]:
            self.buffer = np.stack(
                [rng.standard_normal((self._chunk, self._width)) for rng in self._rngs], axis=1)
            self._next = 0
        return self.buffer.shape[0] - self._next

    def consume(self, count: int) -> int:
        """Index of the first of the next ``count`` samples, which this consumes; ``count``
        must not exceed :meth:`available`."""
        if not 1 <= count <= self.buffer.shape[0] - self._next:
            raise ValueError(f"NormalStream.consume: count {count} outside 1…"
                             f"{self.buffer.shape[0] - self._next} (call available() first)")
        self._next += count
        return self._next - count

    def draw(self) -> np.ndarray:
        """Next ``(B, width)`` standard-normal sample."""
        k = self.next_index()
        return self.buffer[k]
