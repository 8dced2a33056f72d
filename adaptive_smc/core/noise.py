"""Seeded, batch-independent random streams.

Each flight owns its generators (``numpy.random.default_rng`` on a ``SeedSequence`` spawned per
stream), so a flight's noise depends only on its seed and the stream's name — not on which
other flights share its batch or on whether another effect is switched on. Draws are made in
chunks for speed; the chunk size does not change the series (a ``Generator`` keeps no state
between calls but its bit generator's, so n draws in any chunking are the same n numbers:
``test/test_plant.py``).
"""

from __future__ import annotations

import zlib

import numpy as np


def stream_rng(seed: int, stream: str) -> np.random.Generator:
    """Generator for one named stream of one flight (independent of every other stream)."""
    key = zlib.crc32(stream.encode("utf-8"))
    return np.random.default_rng(np.random.SeedSequence([int(seed), key]))


CHUNK = 4096
"""Default draws per refill and flight: eight simulated seconds of the 500-Hz physics, 295 kB
per flight of the widest stream (nine numbers a draw); a refill costs a generator call per
flight and stream, so fewer refills are faster."""


class NormalStream:
    """Standard-normal draws ``(B, width)`` per call from one or more named streams, one
    generator per flight and stream.

    Args:
        seeds: one seed per flight (B,).
        streams: stream name → numbers per flight per draw, e.g. ``{"turbulence": 6}``; the
            streams' columns lie side by side in this order (``width`` their sum). Streams
            drawn together stay independent (each has its own generator) and share one
            counter, so a kernel reads all of them at one index.
        chunk: draws generated at once per flight (speed only: :data:`CHUNK`).
        active: optional (B, number of streams) bool: where False, that flight's stream is not
            drawn and reads zeros (an effect switched off needs no noise; the other streams'
            series do not change).

    Attributes:
        buffer: ``(B, chunk, width)`` the current chunk (a new array at each refill; each
            flight's samples contiguous in time); compiled kernels read sample ``k`` of flight
            ``i`` as ``buffer[i, k]``, ``k`` the index :meth:`next_index` or :meth:`consume`
            returned.
    """

    def __init__(self, seeds: list[int], streams: dict[str, int], chunk: int = CHUNK,
                 active: np.ndarray | None = None) -> None:
        on = np.ones((len(seeds), len(streams)), dtype=bool) if active is None else active
        self._rngs = [[(stream_rng(s, name) if on[i, k] else None, width)
                       for k, (name, width) in enumerate(streams.items())]
                      for i, s in enumerate(seeds)]
        self._chunk = chunk
        self._width = sum(streams.values())
        self.buffer = np.empty((len(seeds), 0, self._width))
        self._next = 0

    def next_index(self) -> int:
        """Index into :attr:`buffer` of the next ``(B, width)`` sample, which this consumes
        (the buffer is refilled first when used up: read it after this call)."""
        self.available()
        return self.consume(1)

    def available(self) -> int:
        """Samples left in :attr:`buffer` (≥ 1: a used-up buffer is refilled first, so read
        the buffer after this call)."""
        if self._next >= self.buffer.shape[1]:
            self._refill()
        return self.buffer.shape[1] - self._next

    def _refill(self) -> None:
        """A new chunk, each generator drawing straight into its flight's rows when its stream
        fills them (one copy otherwise)."""
        self.buffer = np.empty((len(self._rngs), self._chunk, self._width))
        for rows, flight in zip(self.buffer, self._rngs):
            column = 0
            for rng, width in flight:
                if rng is None:
                    rows[:, column:column + width] = 0.0
                elif width == self._width:
                    rng.standard_normal(out=rows)
                else:
                    rows[:, column:column + width] = rng.standard_normal((self._chunk, width))
                column += width
        self._next = 0

    def consume(self, count: int) -> int:
        """Index of the first of the next ``count`` samples, which this consumes; ``count``
        must not exceed :meth:`available`."""
        if not 1 <= count <= self.buffer.shape[1] - self._next:
            raise ValueError(f"NormalStream.consume: count {count} outside 1…"
                             f"{self.buffer.shape[1] - self._next} (call available() first)")
        self._next += count
        return self._next - count

    def draw(self) -> np.ndarray:
        """Next ``(B, width)`` standard-normal sample."""
        k = self.next_index()
        return self.buffer[:, k]
