"""What happens to a commanded torque before the motors see it: libfranka's processing.

In libfranka's control loop (ControlLoop::spinControl) a torque command is first low-pass
filtered against the last commanded torque (lowpassFilter, default cutoff 100 Hz), then rate
limited against it (limitRate: (tau - tau_last)/dt clamped to +-dtau_max). The robot then
saturates to +-tau_max. The result is tau_J_d, the desired torque without gravity, which is also
the "last commanded torque" of the next tick.
"""

from __future__ import annotations

import math

import numpy as np

from tankguard.protocol.robot import DTAU_MAX, NUM_JOINTS, TAU_MAX, Vector

__all__ = ["TorqueProcessor"]


class TorqueProcessor:
    """libfranka's low-pass and rate limit, then saturation, with the last output as memory.

    Args:
        dt: control period [s].
        rate_limit: apply limitRate with DTAU_MAX [N m/s].
        cutoff_hz: first-order low-pass cutoff [Hz], or None for no filter.
    """

    __slots__ = ("_gain", "_max_step", "_neg_max_step", "_neg_tau_max", "_tmp", "last")

    def __init__(self, dt: float, *, rate_limit: bool, cutoff_hz: float | None) -> None:
        # libfranka's lowpassFilter: gain = 2 pi fc dt / (2 pi fc dt + 1); >= 1 kHz is "off".
        if cutoff_hz is None or cutoff_hz >= 1000.0:
            self._gain: float | None = None
        else:
            wdt = 2.0 * math.pi * cutoff_hz * dt
            self._gain = wdt / (wdt + 1.0)
        self._max_step: Vector | None = DTAU_MAX * dt if rate_limit else None
        self._neg_max_step = -DTAU_MAX * dt
        self._neg_tau_max = -TAU_MAX
        self._tmp = np.zeros(NUM_JOINTS)
        self.last = np.zeros(NUM_JOINTS)  # tau_J_d of the last tick [N m]

    def reset(self) -> None:
        """Forget the last command (a new motion starts from zero torque)."""
        self.last[:] = 0.0

    def process(self, tau_d: Vector) -> Vector:
        """Filter, rate-limit and saturate tau_d [N m]; the result is self.last (a buffer)."""
        last = self.last
        step = np.subtract(tau_d, last, out=self._tmp)
        if self._gain is not None:
            step *= self._gain
        if self._max_step is not None:
            np.minimum(step, self._max_step, out=step)
            np.maximum(step, self._neg_max_step, out=step)
        last += step
        np.minimum(last, TAU_MAX, out=last)
        np.maximum(last, self._neg_tau_max, out=last)
        return last
