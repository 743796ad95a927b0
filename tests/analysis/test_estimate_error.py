"""The estimate's error along a run, from a batch recording with the sim's contact truth."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tankguard.analysis.estimate_error import NoTruthError, estimate_error
from tankguard.control.cartesian_impedance import BaselineController
from tankguard.control.robot_model import RobotModel
from tankguard.control.task_loader import default_task
from tankguard.sim_robot.config import DEFAULT_PROFILE, PANDA_PROFILE, SimConfig
from tankguard.workflows.batch import run_in_process


def held_run(path: Path, profile: object, truth: bool = True) -> Path:
    task = default_task()
    law = BaselineController(task, RobotModel())
    config = SimConfig(world=task.environment, mismatch=profile)  # type: ignore[arg-type]
    run_in_process(law, config, path, ticks=600, truth=truth)
    return path


def test_the_panda_estimate_errs_as_its_profile_says(tmp_path: Path) -> None:
    panda = estimate_error(held_run(tmp_path / "panda.mcap", PANDA_PROFILE))
    exact = estimate_error(held_run(tmp_path / "default.mcap", DEFAULT_PROFILE))
    # A truth follows each tick's step: the last state's is not recorded, the first has none.
    assert panda.ticks == exact.ticks == 599
    assert 0.5 < panda.force_error_p95 < 5.0
    assert panda.force_error_p95 > 2 * exact.force_error_p95
    assert np.all(np.array(panda.tau_error_max) >= np.array(panda.tau_error_p95))


def test_a_run_without_truth_is_named(tmp_path: Path) -> None:
    path = held_run(tmp_path / "no_truth.mcap", DEFAULT_PROFILE, truth=False)
    with pytest.raises(NoTruthError, match="SimGroundTruth"):
        estimate_error(path)
