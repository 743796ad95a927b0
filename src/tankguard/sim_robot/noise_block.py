"""Gaussian draws for many ticks at once: one Generator call per block instead of one a tick.

numpy's Generator fills an array in order, so the rows of a block are the numbers the ticks
would have drawn one by one: a seed gives the same run either way (tests/sim_robot checks it).
"""

from __future__ import annotations

from typing import Final

import numpy as np

from tankguard.protocol.robot import Vector

__all__ = ["BLOCK_TICKS", "NoiseBlock"]

BLOCK_TICKS: Final = 1024
"""Ticks per draw: the Generator's call costs as much as ~50 rows' worth of numbers."""


class NoiseBlock:
    """Rows of scale * N(0, 1), one per tick, drawn a block at a time from rng."""

    __slots__ = ("_block", "_next", "_rng", "_scale")

    def __init__(self, rng: np.random.Generator, scale: Vector, ticks: int = BLOCK_TICKS) -> None:
        self._rng = rng
        self._scale = np.asarray(scale, dtype=np.float64)
        self._block = np.empty((ticks, self._scale.size))
        self._next = ticks  # nothing drawn until the first row is asked for

    def row(self) -> Vector:
        """This tick's draws (a view, valid until the block is drawn again)."""
        block = self._block
        if self._next == len(block):
            self._rng.standard_normal(out=block)
            block *= self._scale
            self._next = 0
        row: Vector = block[self._next]
        self._next += 1
        return row
