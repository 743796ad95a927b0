"""The collision reaction of Fig. 5 as a small state machine: couple, drain, then comply.

Fig. 5's tree, read as modes:

- COUPLED: every tank inside its bounds, the actuators send tau_c (eq. 29's coupling);
- any tank outside its bounds: decouple the tanks (u = 0, U = 0) for good, then select on the
  arm's kinetic energy 1/2 dq^T M dq:
  - DRAINING while it is at or above the threshold: tau = -B_drain dq, gravity compensated
    (FCI adds the gravity of what its model knows to every command; the held payload's, which
    it does not know, is the controller's to add: `hold`);
  - COMPLIANT once it falls below, or once the drain is fighting a push (PushWatch): gravity
    compensation and the task-free damping, tau = hold - B_TF dq. Compliance is latched, so
    pushing the arm away afterwards does not start a new drain.
- MONITORING: the reaction disabled (calibration runs): tau_c is sent whatever the tanks say.

Two departures from the thesis, measured on the generated battery (`panda` profile, 109 of its
guarded runs rerun with each change; README):

- The drain ends when the world pushes the arm (PushWatch). Its damper (40 N m s/rad a joint)
  otherwise holds the arm against a free body part that pushes it, pressing the part harder
  than the blind arm does: 19 of the 109 pressed harder than their blind run, 16 of them at a
  peak while draining; with PushWatch 9, none while draining.
- Compliant is damped. Gravity compensation alone is not still when the robot's model of its
  links is off (as an identified model is): forced compliant in the lift with nobody near, the
  arm fell 0.38 m in 2 s, the wrist at 1.4 rad/s, and dropped the peg; with B_TF (the thesis's
  task-free damping: its impedance without the spring) it moved 33 mm, no joint over 0.04
  rad/s. A hand moving the arm at 0.1 rad/s meets 1.5 N m of it.

A behaviour tree library would say the same with more machinery: py_trees measured ~90 us a
tick here, most of the 1 kHz loop's ~300 us user budget; these few comparisons cost nothing.
"""

from __future__ import annotations

from enum import IntEnum
from typing import Final

from tankguard.protocol.robot import Vector

__all__ = ["PUSH_MODEL_SHARE", "GuardMode", "PushWatch", "next_mode", "reaction_torque"]


class GuardMode(IntEnum):
    """The safety layer's mode; the numbers are TankState.msg's MODE_* constants."""

    MONITORING = 0
    COUPLED = 1
    DRAINING = 2
    COMPLIANT = 3


def next_mode(
    mode: GuardMode,
    out_of_bounds: bool,
    kinetic_energy: float,
    threshold: float,
    pushed: bool = False,
) -> GuardMode:
    """The mode after this tick's check: kinetic_energy [J] against threshold [J]; pushed: the
    drain is fighting a push (PushWatch), so it ends."""
    if mode is GuardMode.MONITORING or mode is GuardMode.COMPLIANT:
        return mode
    if mode is GuardMode.COUPLED and not out_of_bounds:
        return mode
    if mode is GuardMode.DRAINING and pushed:
        return GuardMode.COMPLIANT
    return GuardMode.COMPLIANT if kinetic_energy < threshold else GuardMode.DRAINING


PUSH_MODEL_SHARE: Final = 0.25
"""The share of the energy a drain took out that the world's work must exceed besides the
threshold: the kinetic energy is the robot's model's, which is off by as much as its links'
inertia (the `panda` profile: 3 % in mass and 7 % in inertia a link), so a drain of 70 mJ can
look like a few mJ of work from outside."""


class PushWatch:
    """Whether the drain fights a push: the work the world has done on the arm since the drain
    began, W = (T - T_0) - (the work of the torque the robot applied), T the arm's kinetic
    energy, the applied torque the state's tau_J_d (after libfranka's rate limit and filter)
    less the held payload's gravity, which it balances. A drain that stops the arm's own motion
    keeps W near 0, below 0 while a contact brakes the arm; a body part that pushes the arm
    makes it rise. Pushed once W has risen threshold [J] above its lowest, and PUSH_MODEL_SHARE
    of what the drain took out besides."""

    def __init__(self, threshold: float) -> None:
        self._threshold = threshold
        self._work = 0.0
        self._lowest = 0.0
        self._drained = 0.0
        self._kinetic: float | None = None

    def pushed(self, kinetic_energy: float, command_work: float) -> bool:
        """One drain tick: the arm's kinetic energy [J] and the work the applied torque did on
        it since the last tick [J] (a damper's: < 0); whether the arm is being pushed."""
        if self._kinetic is not None:
            self._work += kinetic_energy - self._kinetic - command_work
            self._lowest = min(self._lowest, self._work)
            self._drained -= command_work
        self._kinetic = kinetic_energy
        allowance = self._threshold + PUSH_MODEL_SHARE * max(self._drained, 0.0)
        return self._work - self._lowest > allowance


def reaction_torque(
    mode: GuardMode, tau_c: Vector, dq: Vector, damping: tuple[float, float], hold: Vector
) -> Vector:
    """The torque to command in a mode [N m], without the arm's gravity (FCI adds it); damping:
    (B_drain, B_TF) [N m s/rad]; hold: the held payload's gravity torque, which FCI does not add
    (tau_c has it already)."""
    b_drain, b_comply = damping
    if mode is GuardMode.DRAINING:
        drain: Vector = hold - b_drain * dq
        return drain
    if mode is GuardMode.COMPLIANT:
        comply: Vector = hold - b_comply * dq
        return comply
    return tau_c
