"""ISO/TS 15066's transient limits, a trajectory's margins against them, and a plan that keeps to
them or is refused."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tankguard.control.planning.double_pendulum import (
    TIP_FRAME,
    double_pendulum_model,
    double_pendulum_problem,
)
from tankguard.control.planning.optimiser import optimise
from tankguard.control.points_of_interest import PoiMotion, PointOfInterest, poi_motion
from tankguard.control.pre_impact import (
    PhaseRegions,
    PoiMargin,
    PreImpactError,
    check_margins,
    energy_limit,
    pre_impact_margins,
    reduced_mass,
    speed_limit,
    transferred_energy,
)
from tankguard.protocol.body_regions import BODY_REGIONS, BodyRegion

CHEST = BODY_REGIONS[BodyRegion.CHEST]
HAND = BODY_REGIONS[BodyRegion.HAND]
FACE = BODY_REGIONS[BodyRegion.FACE]


def test_the_limits_are_annex_a_tables_a2_and_a3_worked_by_hand() -> None:
    # Annex A's eqs. A.5-A.6 with Table A.2/A.3's values, worked out by hand:
    # chest F = 280 N, K = 25 N/mm: E = 280^2 / (2 * 25,000) = 1.568 J; with a robot far heavier
    # than the body (mu -> m_H = 40 kg), v = 280 / sqrt(40 * 25,000) = 0.28 m/s.
    assert energy_limit(CHEST) == pytest.approx(1.568)
    assert speed_limit(CHEST, 1e12) == pytest.approx(0.28)
    # hand F = 280 N, K = 75 N/mm, m_H = 0.6 kg; a 0.6 kg robot part: mu = 0.3 kg,
    # v = 280 / sqrt(0.3 * 75,000) = 1.8667 m/s, E = 0.52267 J.
    assert reduced_mass(0.6, 0.6) == pytest.approx(0.3)
    assert speed_limit(HAND, 0.6) == pytest.approx(1.866667, rel=1e-6)
    assert energy_limit(HAND) == pytest.approx(0.522667, rel=1e-6)
    # the face permits no transient contact: its quasi-static 65 N bounds it; m_R = 4.4 kg =
    # m_H: mu = 2.2 kg, v = 65 / sqrt(2.2 * 75,000) = 0.16002 m/s.
    assert speed_limit(FACE, 4.4) == pytest.approx(0.160019, rel=1e-5)


@given(
    region=st.sampled_from(sorted(BODY_REGIONS, key=str)),
    mass=st.floats(0.05, 500.0),
)
def test_meeting_a_region_at_its_speed_limit_transfers_exactly_its_energy_limit(
    region: BodyRegion, mass: float
) -> None:
    model = BODY_REGIONS[region]
    limit = speed_limit(model, mass)
    assert transferred_energy(model, mass, limit) == pytest.approx(energy_limit(model), rel=1e-9)
    assert transferred_energy(model, mass, 0.9 * limit) < energy_limit(model)


def _motion(speed: list[float], mass: list[float]) -> PoiMotion:
    return PoiMotion(
        ("tip",),
        np.array(speed)[:, None],
        np.array(mass)[:, None],
        np.ones((len(speed), 1), dtype=bool),
    )


def test_a_margin_is_taken_where_and_against_whom_the_point_is_closest_to_its_limit() -> None:
    motion = _motion([0.0, 0.3, 0.5, 0.2, 0.9], [math.nan, 2.0, 1.0, 3.0, 1.0])
    phases = (
        PhaseRegions("first", 0, 3, (CHEST, FACE)),
        PhaseRegions("quiet", 3, 4, ()),
    )
    (margin,) = pre_impact_margins(motion, phases, dt=0.01)
    assert (margin.phase, margin.poi, margin.region) == ("first", "tip", "face")
    assert margin.speed == 0.5
    assert margin.reflected_mass == 1.0
    assert margin.t_s == pytest.approx(0.02)
    assert margin.energy_j == pytest.approx(0.5 * reduced_mass(4.4, 1.0) * 0.25)
    assert margin.speed_limit == pytest.approx(speed_limit(FACE, 1.0))
    assert margin.ratio > 1.0
    # the same speeds slowed by the ratio of speeds meet the limit
    assert margin.duration_needed_s == pytest.approx(0.03 * 0.5 / margin.speed_limit)
    assert PoiMargin.from_json(margin.to_json()) == margin
    with pytest.raises(PreImpactError, match=r"phase 'first' the tip would meet the face") as info:
        check_margins([margin], "a test")
    assert f"at most {margin.speed_limit:.3f} m/s" in str(info.value)


def test_a_held_point_counts_only_while_held() -> None:
    motion = PoiMotion(
        ("peg_tip",),
        np.array([[1.0], [0.1]]),
        np.array([[1.0], [1.0]]),
        np.array([[False], [True]]),
    )
    (margin,) = pre_impact_margins(motion, (PhaseRegions("p", 0, 1, (HAND,)),), dt=0.01)
    assert margin.speed == 0.1


def _tip_margins(plan_q: np.ndarray, plan_dq: np.ndarray) -> tuple[PoiMargin, ...]:
    model = double_pendulum_model()
    problem = double_pendulum_problem(regions=(BodyRegion.FACE,))
    motion = poi_motion(
        model,
        model,
        (PointOfInterest("tip", TIP_FRAME),),
        plan_q,
        plan_dq,
        np.zeros(plan_q.shape[0]),
    )
    return pre_impact_margins(motion, problem.phase_regions(), problem.dt)


def test_the_constrained_plan_keeps_to_a_limit_the_free_plan_breaks() -> None:
    # The double pendulum's tip swings at up to 0.62 m/s; a face may be met at ~0.42 m/s.
    free = optimise(double_pendulum_problem())
    constrained = optimise(double_pendulum_problem(regions=(BodyRegion.FACE,)))
    assert free.solved.pre_impact == ()
    worst_free = max(m.ratio for m in _tip_margins(free.q, free.dq))
    assert worst_free > 2.0
    worst = max(m.ratio for m in constrained.solved.pre_impact)
    assert worst <= 1.02
    # the facts agree with margins taken afresh from the plan's own trajectory
    assert max(m.ratio for m in _tip_margins(constrained.q, constrained.dq)) == pytest.approx(worst)
    assert max(constrained.solved.phase_end_errors_mm) <= 0.6 * 1.001


def test_a_phase_too_short_for_its_regions_is_refused_naming_the_point() -> None:
    with pytest.raises(PreImpactError) as info:
        optimise(double_pendulum_problem(regions=(BodyRegion.FACE,), duration=0.6))
    margin = info.value.margin
    assert (margin.poi, margin.region) == ("tip", "face")
    assert margin.phase in {"phase0", "phase1"}
    assert margin.speed > margin.speed_limit
    message = str(info.value)
    assert f"phase {margin.phase!r} the tip would meet the face" in message
    assert "instead of 0.6 s" in message
