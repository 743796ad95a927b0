"""The joint torque sensors' offsets: one arm's values, drifting slowly (temperature, creep).

An Ornstein-Uhlenbeck process per joint, x <- a x + sigma sqrt(1 - a^2) N(0, 1) with
a = exp(-dt / time_constant): stationary at N(0, sigma^2). A run starts at a draw of that
distribution, as a run taken at any time of a working day finds them, and drifts by about
sigma sqrt(2 T / time_constant) over its T seconds. The draws are the robot's and the run's
(robot seed and run seed), a stream of their own so that they do not shift the sensors' white
noise.
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np

from tankguard.protocol.robot import NUM_JOINTS, Vector
from tankguard.sim_robot.noise_block import NoiseBlock

__all__ = ["DriftingOffsets"]

_STREAM: Final = 2  # beside the robot seed's links (1) and the run seed's noise (none)


class DriftingOffsets:
    """Per-joint offsets [N m]: values() now, advance() by one tick."""

    __slots__ = ("_decay", "_innovations", "values")

    def __init__(
        self, sigma: float, time_constant: float, robot_seed: int, run_seed: int, dt: float
    ) -> None:
        rng = np.random.default_rng([robot_seed, run_seed, _STREAM])
        self.values: Vector = sigma * rng.standard_normal(NUM_JOINTS)
        """The offsets this tick [N m]."""
        self._decay = math.exp(-dt / time_constant)
        step = sigma * math.sqrt(1.0 - self._decay**2)
        self._innovations = NoiseBlock(rng, np.full(NUM_JOINTS, step))

    def advance(self) -> Vector:
        """The next tick's offsets (updated in place and returned)."""
        self.values *= self._decay
        self.values += self._innovations.row()
        return self.values
