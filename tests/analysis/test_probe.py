"""The probe's force: the push acting when the TCP has moved 1 cm along its axis, where the
push ends."""

from __future__ import annotations

import numpy as np
import pytest

from tankguard.analysis.battery.body_trace import BodyTrace
from tankguard.analysis.battery.detector_study import RunSignals
from tankguard.analysis.battery.probe import MOVED_M, ProbePush, ProbeRamp, force_to_move
from tankguard.protocol.messages import TorqueCommand
from tankguard.sim_robot.config import SimConfig
from tankguard.sim_robot.robot import SimRobot


def _run(positions: np.ndarray) -> RunSignals:
    n = positions.shape[0]
    return RunSignals(
        path="synthetic",
        time_ns=np.arange(n, dtype=np.int64) * 1_000_000,
        signals={},
        tcp_position=positions,
        fci_collision=np.zeros(n, dtype=bool),
        onset_ns=None,
        body=BodyTrace.empty(),
        compliant_ns=None,
        detected_ns=None,
    )


def test_the_force_is_the_step_acting_when_the_tcp_has_moved() -> None:
    probe = ProbeRamp(start_s=1.0, direction=(0.0, 2.0, 0.0), step_n=5.0, step_s=0.1, steps=4)
    assert probe.direction == (0.0, 1.0, 0.0)
    steps = [probe.force_at(t) for t in (0.99, 1.0, 1.15, 1.25, 1.399, 1.41)]
    assert steps == [None, 5.0, 10.0, 15.0, 20.0, None]
    # Still until 1.15 s, then 10 cm/s along y: 1 cm moved at 1.25 s, in the third step.
    t = np.arange(2000) * 1e-3
    y = np.clip(t - 1.15, 0.0, None) * 0.1
    run = _run(np.column_stack([np.zeros_like(t), y, np.zeros_like(t)]))
    assert force_to_move(run, probe) == 15.0
    # Moved the other way, or too little, it never counts.
    assert force_to_move(_run(-run.tcp_position), probe) is None
    assert force_to_move(_run(run.tcp_position * 0.5 * MOVED_M / y.max()), probe) is None


def test_a_bad_probe_is_refused() -> None:
    with pytest.raises(ValueError, match="direction"):
        ProbeRamp(start_s=1.0, direction=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="positive steps"):
        ProbeRamp(start_s=1.0, direction=(1.0, 0.0, 0.0), steps=0)


def test_the_push_ends_when_the_compliant_arm_has_moved() -> None:
    """Real physics: a gravity-compensated arm (zero command) yields to the ramp's first steps;
    the push stops there instead of growing to the ramp's last step."""
    quiet = {
        f"{side}_{kind}_thresholds": (500.0,) * n
        for side in ("lower", "upper")
        for kind, n in (("torque", 7), ("force", 6))
    }
    robot = SimRobot(SimConfig(seed=4, **quiet))  # type: ignore[arg-type]
    ramp = ProbeRamp(start_s=0.2, direction=(0.0, 1.0, 0.0))
    push = ProbePush(ramp)
    state = robot.state
    states, forces = [state], []
    for _ in range(2000):
        wrench = push.wrench_at(state.time, state)
        robot.apply_external_wrench(ramp.body, np.zeros(6) if wrench is None else wrench)
        forces.append(0.0 if wrench is None else float(wrench[1]))
        state = robot.step(TorqueCommand(state.seq, np.zeros(7)))
        states.append(state)
    assert push.moved
    applied = np.array(forces)
    last = int(np.flatnonzero(applied)[-1])
    assert (np.diff(applied[: last + 1][applied[: last + 1] > 0]) >= 0).all()
    assert 0.0 < applied.max() < 0.5 * ramp.max_force_n
    positions = np.array([s.o_t_ee[12:15] for s in states[:-1]])
    run = _run(positions)
    moved_at = force_to_move(run, ramp)
    assert moved_at is not None
    assert applied.max() <= moved_at <= applied.max() + ramp.step_n
    # Ended at the criterion's tick, not at the ramp's end (2.2 s).
    origin = positions[int(ramp.start_s * 1000)]
    assert (positions[last] - origin)[1] < MOVED_M <= (positions[last + 1] - origin)[1]
