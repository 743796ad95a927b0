"""One energy tank per joint (eqs. 27-29), filled by dynamic energy injection (eqs. 30-32).

Each tank is a unit spring, H_j = d_j^2 / 2 (eq. 27). Coupled, the actuator draws its control
torque through the modulated transformer u_j = -tau_c,j / d_j (eq. 29) and the budget injects
U_j = P_j(t) / d_j (eq. 32), so by eq. (28)

    dH_j/dt = d_j (u_j dq_j + U_j) = P_j(t) - tau_c,j dq_j,

injected minus drawn power, and the output torque -u_j d_j is tau_c,j itself. Decoupled
(u = 0, U = 0) the tank is frozen.

Choices, where the thesis leaves room:
- H_j(0) = E_TF (eq. 30, d_j(0) = sqrt(2 E_TF)); eq. (32)'s d_j(0) = 2 sqrt(E_TF) would start
  at 2 E_TF and contradicts eq. (30), so it is not used.
- The tank integrates H, not d: forward Euler on H is exactly the power balance (what is
  injected minus what is drawn, tick by tick), while Euler on d would add a d-dot^2 dt^2 / 2
  error each tick. The continuous dynamics are the same.
- u_j and U_j (EnergyTanks.ratios) are computed with d_j floored at D_FLOOR, so an emptied
  tank never divides by zero; they do not enter the integration, which needs no division.
- H is not clamped at 0: in monitor-only mode the tank is an observer's account and may go
  below 0; coupled, its lower bound (> 0) decouples it first.
"""

from __future__ import annotations

from typing import Final, NamedTuple

import numpy as np

from tankguard.control.errors import ControlError
from tankguard.protocol.robot import NUM_JOINTS, Vector

__all__ = ["D_FLOOR", "EnergyTanks", "TankFlows"]

D_FLOOR: Final = 1e-3
"""[sqrt(J)] the smallest tank state the ratios u = -tau / d and U = P / d divide by."""


class TankFlows(NamedTuple):
    """One tick's flows per joint: injected P [W], drawn tau_c dq [W]."""

    injected: Vector
    drawn: Vector


class EnergyTanks:
    """The joints' tanks, H_j(0) = initial_energy [J] (E_TF of eq. 30)."""

    def __init__(self, initial_energy: float | Vector) -> None:
        energy = np.broadcast_to(np.asarray(initial_energy, dtype=np.float64), (NUM_JOINTS,))
        if not np.all(np.isfinite(energy)) or np.any(energy <= 0.0):
            raise ControlError(f"a tank's initial energy must be finite and > 0, got {energy}")
        self._energy: Vector = energy.copy()

    @property
    def energy(self) -> Vector:
        """H_j [J], a copy."""
        return self._energy.copy()

    @property
    def state(self) -> Vector:
        """d_j = sqrt(2 H_j) [sqrt(J)], 0 for an account at or below empty."""
        state: Vector = np.sqrt(2.0 * np.maximum(self._energy, 0.0))
        return state

    def step(
        self, tau_c: Vector, dq: Vector, injected_power: Vector, dt_s: float, *, coupled: bool
    ) -> TankFlows:
        """Advance dt [s]: coupled, H += (P - tau_c dq) dt; decoupled, nothing flows.

        tau_c: the tank-routed control torque [N m]; dq: the measured velocity [rad/s];
        injected_power: the budget's P_j(t) [W].
        """
        if not coupled:
            zero = np.zeros(NUM_JOINTS)
            return TankFlows(zero, zero)
        drawn = tau_c * dq
        self._energy += (injected_power - drawn) * dt_s
        return TankFlows(injected_power, drawn)

    def ratios(self, tau_c: Vector, injected_power: Vector) -> tuple[Vector, Vector]:
        """(u, U) of eqs. (29) and (32) at the tanks' present state: u = -tau_c / d,
        U = P / d, d floored at D_FLOOR. Not needed to run the tanks (step integrates H), so
        computed only when asked for, never in the 1 kHz loop."""
        d = np.maximum(self.state, D_FLOOR)
        ratio: Vector = -tau_c / d
        injection: Vector = injected_power / d
        return ratio, injection
