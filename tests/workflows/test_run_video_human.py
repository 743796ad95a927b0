"""The report's video draws the sim's human where its truth puts it, once it is in the scene."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tankguard.analysis.run_data import read_run
from tankguard.control.guarded import GuardedController
from tankguard.control.robot_model import RobotModel
from tankguard.control.task_loader import default_task
from tankguard.protocol.robot import Q_START
from tankguard.sim_robot.config import SimConfig
from tankguard.sim_robot.human import HumanContact
from tankguard.sim_robot.mujoco_bindings import mujoco
from tankguard.sim_robot.mujoco_panda import build_panda
from tankguard.workflows.batch import run_in_process
from tankguard.workflows.run_video import draw_human
from tests.support.plans import synthetic_plan


def test_the_pad_is_drawn_at_its_truth_once_it_appears(tmp_path: Path) -> None:
    hand = HumanContact("hand", (0.0, 0.7, 0.3), (0.0, -1.0, 0.0), 0.3, 0.2, constrained=True)
    path = tmp_path / "hand.mcap"
    task = default_task()
    plan = synthetic_plan(task.duration, task_hash=task.content_hash, centre=Q_START, swing=0.0)
    law = GuardedController(plan, task, None, RobotModel(), react=False)
    run_in_process(law, SimConfig(human=hand), path, ticks=400, truth=True)
    run = read_run(path)
    assert len(run.human) == 400
    panda = build_panda()
    scene = mujoco.MjvScene(panda.model, maxgeom=50)
    draw_human(run, 100, scene)  # before it appears at 0.2 s: parked, not drawn
    assert scene.ngeom == 0
    draw_human(run, 350, scene)
    assert scene.ngeom == 1
    geom = scene.geoms[0]
    assert geom.type == mujoco.mjtGeom.mjGEOM_SPHERE
    np.testing.assert_allclose(geom.pos, hand.position, atol=1e-6)
    np.testing.assert_allclose(geom.size[0], run.human["radius"][350])
