"""Fig. 5's reaction: decouple, drain the kinetic energy (until it is gone or the world pushes),
then comply, damped.

The drain's effect on a moving arm is tested in the sim, through FCI's filter and rate limit
(tests/workflows/test_guarded_run.py): on the bare rigid model at 1 kHz, 40 N m s/rad on the
wrist (M_77 ~ 0.007 kg m^2) is an unstable discrete damper.
"""

from __future__ import annotations

import numpy as np

from tankguard.control.reaction import GuardMode, PushWatch, next_mode, reaction_torque

_T = 1e-3


def test_the_modes_follow_the_behaviour_tree() -> None:
    coupled, draining, compliant = GuardMode.COUPLED, GuardMode.DRAINING, GuardMode.COMPLIANT
    assert next_mode(coupled, False, 5.0, _T) is coupled
    assert next_mode(coupled, True, 5.0, _T) is draining
    assert next_mode(coupled, True, 0.0, _T) is compliant  # already at rest: comply at once
    assert next_mode(draining, False, 5.0, _T) is draining  # decoupled for good
    assert next_mode(draining, False, 0.0, _T) is compliant
    assert next_mode(compliant, True, 5.0, _T) is compliant  # a push does not restart a drain
    assert next_mode(GuardMode.MONITORING, True, 5.0, _T) is GuardMode.MONITORING
    assert next_mode(draining, False, 5.0, _T, pushed=True) is compliant
    assert next_mode(coupled, True, 5.0, _T, pushed=True) is draining  # only a drain ends so
    tau, dq, hold = np.arange(7.0), np.full(7, 0.5), np.linspace(-0.3, 0.3, 7)
    damping = (40.0, 15.0)
    np.testing.assert_array_equal(reaction_torque(coupled, tau, dq, damping, hold), tau)
    np.testing.assert_array_equal(
        reaction_torque(GuardMode.MONITORING, tau, dq, damping, hold), tau
    )
    # Reacting, the held payload's gravity (which the robot does not add) is kept up.
    np.testing.assert_array_equal(
        reaction_torque(draining, tau, dq, damping, hold), hold - 40.0 * dq
    )
    np.testing.assert_array_equal(
        reaction_torque(compliant, tau, dq, damping, hold), hold - 15.0 * dq
    )


def test_a_drain_that_only_stops_the_arm_is_never_pushed() -> None:
    watch = PushWatch(_T)
    # The kinetic energy falls by exactly what the damper takes out: no work from outside.
    kinetic = 0.5
    for _ in range(200):
        dissipated = 0.02 * kinetic
        assert not watch.pushed(kinetic, -dissipated)
        kinetic -= dissipated


def test_a_push_after_a_braking_contact_ends_the_drain() -> None:
    watch = PushWatch(_T)
    assert not watch.pushed(0.05, 0.0)
    # A contact brakes the arm: 20 mJ leave it besides the damper's share (W falls to -20 mJ).
    assert not watch.pushed(0.03, 0.0)
    # Then the part pushes it: the arm gains 0.4 mJ a tick while the damper takes 0.1 mJ, so
    # the world does 0.5 mJ of work a tick: 0.5, 1.0, 1.5 mJ above the lowest, past 1 mJ at 3.
    gains = [watch.pushed(0.03 + 0.0004 * (k + 1), -0.0001) for k in range(4)]
    assert gains == [False, False, True, True]
