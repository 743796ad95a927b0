"""The tanks of eqs. (27)-(29): power in minus power out, exactly."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from tankguard.control.energy_tank import D_FLOOR, EnergyTanks
from tankguard.control.errors import ControlError

_TORQUES = arrays(np.float64, 7, elements=st.floats(-87.0, 87.0))
_VELOCITIES = arrays(np.float64, 7, elements=st.floats(-2.6, 2.6))
_POWERS = arrays(np.float64, 7, elements=st.floats(-50.0, 50.0))
_STEPS = st.floats(1e-4, 5e-3)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(_TORQUES, _VELOCITIES, _STEPS), min_size=1, max_size=50))
def test_injecting_what_is_drawn_keeps_every_tank_level(
    ticks: list[tuple[np.ndarray, np.ndarray, float]],
) -> None:
    tanks = EnergyTanks(0.65)
    for tau, dq, dt in ticks:
        flows = tanks.step(tau, dq, tau * dq, dt, coupled=True)
        np.testing.assert_array_equal(flows.injected, flows.drawn)
    np.testing.assert_allclose(tanks.energy, 0.65, rtol=0.0, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(
    st.lists(
        st.tuples(_TORQUES, _VELOCITIES, _POWERS, _STEPS),
        min_size=1,
        max_size=100,
    )
)
def test_over_a_run_the_energy_changes_by_injected_minus_drawn(
    ticks: list[tuple[np.ndarray, np.ndarray, np.ndarray, float]],
) -> None:
    tanks = EnergyTanks(np.linspace(0.3, 0.9, 7))
    start = tanks.energy
    balance = np.zeros(7)
    for tau, dq, power, dt in ticks:
        flows = tanks.step(tau, dq, power, dt, coupled=True)
        balance += (flows.injected - flows.drawn) * dt
    np.testing.assert_allclose(tanks.energy - start, balance, rtol=1e-12, atol=1e-12)


def test_the_ratios_are_those_of_eqs_29_and_32_and_never_divide_by_zero() -> None:
    tanks = EnergyTanks(0.5)  # d = 1
    tau, dq, power = np.arange(7.0), np.full(7, 0.1), np.full(7, 2.0)
    tanks.step(tau, dq, power, 0.0, coupled=True)
    ratio, injection = tanks.ratios(tau, power)
    np.testing.assert_allclose(ratio, -tau)  # u = -tau_c / d
    np.testing.assert_allclose(injection, power)  # U = P / d
    # The actuator's output of eq. (28), -u d, is the control torque itself.
    np.testing.assert_allclose(-ratio * tanks.state, tau)
    empty = EnergyTanks(0.5)
    empty.step(np.ones(7), np.ones(7), np.zeros(7), 1.0, coupled=True)  # drawn below zero
    assert np.all(empty.energy < 0.0)
    assert np.all(empty.state == 0.0)
    empty.step(np.ones(7), np.ones(7), np.ones(7), 1e-3, coupled=True)
    ratio, injection = empty.ratios(np.ones(7), np.ones(7))
    np.testing.assert_allclose(ratio, -1.0 / D_FLOOR)
    assert np.all(np.isfinite(injection))


def test_decoupled_tanks_are_frozen() -> None:
    tanks = EnergyTanks(0.65)
    flows = tanks.step(np.ones(7), np.ones(7), np.full(7, 5.0), 1.0, coupled=False)
    np.testing.assert_array_equal(tanks.energy, 0.65)
    for flow in flows:
        np.testing.assert_array_equal(flow, 0.0)


@pytest.mark.parametrize("energy", [0.0, -1.0, float("nan"), float("inf")])
def test_an_initial_energy_that_is_not_positive_and_finite_is_refused(energy: float) -> None:
    with pytest.raises(ControlError, match="initial energy"):
        EnergyTanks(energy)
