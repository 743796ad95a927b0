"""The collision reaction of Fig. 5 as a small state machine: couple, drain, then comply.

Fig. 5's tree, read as modes:

- COUPLED: every tank inside its bounds, the actuators send tau_c (eq. 29's coupling);
- any tank outside its bounds: decouple the tanks (u = 0, U = 0) for good, then select on the
  arm's kinetic energy 1/2 dq^T M dq:
  - DRAINING while it is at or above the threshold: tau = -B_drain dq, gravity compensated
    (FCI adds the gravity of what its model knows to every command; the held payload's, which
    it does not know, is the controller's to add: `hold`);
  - COMPLIANT once it falls below: gravity compensation only, `hold` on FCI (zero with nothing
    held). Compliance is latched, so pushing the arm away afterwards does not start a new
    drain.
- MONITORING: the reaction disabled (calibration runs): tau_c is sent whatever the tanks say.

A behaviour tree library would say the same with more machinery: py_trees measured ~90 us a
tick here, most of the 1 kHz loop's ~300 us user budget; these few comparisons cost nothing.
"""

from __future__ import annotations

from enum import IntEnum

from tankguard.protocol.robot import Vector

__all__ = ["GuardMode", "next_mode", "reaction_torque"]


class GuardMode(IntEnum):
    """The safety layer's mode; the numbers are TankState.msg's MODE_* constants."""

    MONITORING = 0
    COUPLED = 1
    DRAINING = 2
    COMPLIANT = 3


def next_mode(
    mode: GuardMode, out_of_bounds: bool, kinetic_energy: float, threshold: float
) -> GuardMode:
    """The mode after this tick's check: kinetic_energy [J] against threshold [J]."""
    if mode is GuardMode.MONITORING or mode is GuardMode.COMPLIANT:
        return mode
    if mode is GuardMode.COUPLED and not out_of_bounds:
        return mode
    return GuardMode.COMPLIANT if kinetic_energy < threshold else GuardMode.DRAINING


def reaction_torque(
    mode: GuardMode, tau_c: Vector, dq: Vector, b_drain: float, hold: Vector
) -> Vector:
    """The torque to command in a mode [N m], without the arm's gravity (FCI adds it); hold:
    the held payload's gravity torque, which FCI does not add (tau_c has it already)."""
    if mode is GuardMode.DRAINING:
        drain: Vector = hold - b_drain * dq
        return drain
    if mode is GuardMode.COMPLIANT:
        return hold.copy()
    return tau_c
