"""Shared fixtures of the control tests: one robot model and the default task per session."""

from __future__ import annotations

import pytest

from tankguard.control.robot_model import RobotModel
from tankguard.control.task import Task, default_task


@pytest.fixture(scope="session")
def model() -> RobotModel:
    return RobotModel()


@pytest.fixture(scope="session")
def task(model: RobotModel) -> Task:
    return default_task(model=model)
