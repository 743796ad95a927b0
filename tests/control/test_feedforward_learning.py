"""The feed-forward's learning law: its Q-filter, the learned plan and its lineage, the plan
file that keeps both."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tankguard.control.energy_budget import plan_content_hash
from tankguard.control.errors import ControlError
from tankguard.control.feedforward_learning import (
    LearningConfigError,
    LearningLaw,
    learned_plan,
    q_filter,
)
from tankguard.control.plan import load_plan, save_plan
from tests.support.plans import synthetic_plan

_DT = 0.01


def _gain(frequency_hz: float, cutoff_hz: float) -> float:
    t = np.arange(3001) * _DT
    wave = np.sin(2 * np.pi * frequency_hz * t)[:, None].repeat(7, axis=1)
    inner = slice(500, -500)  # away from the mirrored ends
    return float(np.std(q_filter(wave, _DT, cutoff_hz)[inner]) / np.std(wave[inner]))


@pytest.mark.parametrize(
    ("frequency", "expected"), [(0.2, 0.997), (2.0, 0.7071), (4.0, 0.25), (8.0, 0.0039)]
)
def test_the_q_filter_is_a_gaussian_with_its_half_power_at_the_cutoff(
    frequency: float, expected: float
) -> None:
    # exp(-ln 2 / 2 (f / f_c)^2): a quarter at twice the cutoff, 1/256 at four times
    assert _gain(frequency, 2.0) == pytest.approx(expected, abs=2e-3)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.2, 10.0))
def test_the_q_filter_has_no_phase_and_amplifies_nothing(seed: int, cutoff: float) -> None:
    rng = np.random.default_rng(seed)
    signal = rng.normal(size=(400, 7))
    filtered = q_filter(signal, _DT, cutoff)
    assert filtered.shape == signal.shape
    # |Q| <= 1 at every frequency: the filtered signal's spectrum nowhere exceeds the input's
    # (a circularly extended copy, so that the mirrored ends play no part)
    periodic = np.tile(signal, (3, 1))
    middle = q_filter(periodic, _DT, cutoff)[400:800]
    assert np.all(np.abs(np.fft.rfft(middle, axis=0)) <= np.abs(np.fft.rfft(signal, axis=0)) + 1e-9)
    # zero phase: a symmetric input stays symmetric
    symmetric = np.vstack((signal[:200], signal[:200][::-1]))
    out = q_filter(symmetric, _DT, cutoff)
    np.testing.assert_allclose(out, out[::-1], atol=1e-12)


def test_a_constant_passes_the_q_filter_to_the_ends() -> None:
    np.testing.assert_allclose(q_filter(np.full((50, 7), 3.0), _DT, 2.0), 3.0, rtol=1e-12)


def test_the_learned_plan_adds_the_filtered_feedback_and_names_its_parent(tmp_path: Path) -> None:
    root = synthetic_plan(3.0, dt_s=_DT, swing=0.1)
    law = LearningLaw(gain=0.5, cutoff_hz=2.0, lead_s=0.0)
    feedback = np.tile(np.linspace(0.0, 1.0, root.q.shape[0])[:, None], (1, 7))
    first = learned_plan(root, feedback, law, ("run0.mcap",))
    assert first.lineage is not None
    assert first.learned is not None
    assert (first.lineage.parent, first.lineage.iteration) == (plan_content_hash(root), 1)
    np.testing.assert_allclose(first.learned, q_filter(0.5 * feedback, _DT, 2.0), atol=1e-12)
    np.testing.assert_allclose(first.tau_tb, root.tau_tb + first.learned, atol=1e-12)
    # the motion is the optimiser's: only the feed-forward moved
    for name in ("q", "dq", "tau_gravity", "stiffness"):
        np.testing.assert_array_equal(getattr(first, name), getattr(root, name))
    # the second iteration learns on top of the first, and the root's torque stays the base
    second = learned_plan(first, feedback, law, ("run1.mcap",))
    assert second.lineage is not None
    assert second.learned is not None
    assert (second.lineage.parent, second.lineage.iteration) == (plan_content_hash(first), 2)
    expected = q_filter(first.learned + 0.5 * feedback, _DT, 2.0)
    np.testing.assert_allclose(second.learned, expected, atol=1e-12)
    np.testing.assert_allclose(second.tau_tb, root.tau_tb + second.learned, atol=1e-12)
    # the file keeps both; an optimised plan's file has neither
    save_plan(second, tmp_path / "second.npz")
    loaded = load_plan(tmp_path / "second.npz")
    assert loaded.lineage == second.lineage
    assert loaded.learned is not None
    np.testing.assert_array_equal(loaded.learned, second.learned)
    assert plan_content_hash(loaded) == plan_content_hash(second)
    save_plan(root, tmp_path / "root.npz")
    assert load_plan(tmp_path / "root.npz").lineage is None


def test_the_lead_learns_the_feedback_of_a_moment_later() -> None:
    root = synthetic_plan(3.0, dt_s=_DT, swing=0.1)
    step = np.zeros_like(root.tau_tb)
    step[150:] = 1.0  # the feedback steps up at 1.5 s
    led = learned_plan(root, step, LearningLaw(gain=1.0, cutoff_hz=20.0, lead_s=0.1), ())
    assert led.learned is not None
    # with a 0.1 s lead the learned torque rises 0.1 s before the feedback did
    half = np.flatnonzero(led.learned[:, 0] > 0.5)[0]
    assert half == 140


@pytest.mark.parametrize(
    ("settings_", "named"),
    [
        ({"gain": 0.0}, "learning.gain"),
        ({"gain": 1.5}, "learning.gain"),
        ({"cutoff_hz": 0.0}, "learning.cutoff_hz"),
        ({"lead_s": -0.1}, "learning.lead_s"),
        ({"gain": float("nan")}, "learning.gain"),
    ],
)
def test_a_learning_law_out_of_range_is_refused_by_name(
    settings_: dict[str, float], named: str
) -> None:
    with pytest.raises(LearningConfigError, match=named):
        LearningLaw(**settings_)


def test_feedback_of_another_shape_or_not_finite_is_refused() -> None:
    root = synthetic_plan(1.0, dt_s=_DT)
    law = LearningLaw()
    with pytest.raises(ControlError, match="shape"):
        learned_plan(root, np.zeros((10, 7)), law, ())
    bad = np.zeros_like(root.tau_tb)
    bad[3, 2] = np.nan
    with pytest.raises(ControlError, match="finite"):
        learned_plan(root, bad, law, ())
    coarse = synthetic_plan(1.0, dt_s=0.05)  # its grid holds nothing above 10 Hz
    with pytest.raises(LearningConfigError, match="Nyquist"):
        learned_plan(coarse, np.zeros_like(coarse.tau_tb), LearningLaw(cutoff_hz=12.0), ())
