"""`tankguard report --video`: a recorded run rendered offscreen by MuJoCo into an animated GIF.

The recorded states pose the arm (q) and the hand (the gripper's width), the sim's world truth
the peg and the spring plate, its human truth the body part's contact pad (a sphere, red while
touched), in the same MuJoCo model the emulated robot runs (built from the
URDF and the task's world), rendered without a display: MuJoCo takes its OpenGL from MUJOCO_GL
when it is first imported, so the command line sets it (egl: Mesa's software EGL where there is
no GPU) before anything imports MuJoCo. Each frame carries the run's task time, the tanks' mode
and, per joint, its tank's energy within its bounds (a bar from the lower bound to the upper;
red outside them).
A GIF needs no encoder beyond Pillow; frames are sampled at `fps` of the run's own time.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np
from PIL import Image, ImageDraw

from tankguard.analysis.run_data import RunData, read_run, row_at
from tankguard.control.task_schema import Task
from tankguard.protocol.body_regions import BODY_PART_RGBA, BODY_PART_TOUCHED_RGBA
from tankguard.protocol.json_record import JsonRecord
from tankguard.protocol.robot import NUM_JOINTS
from tankguard.sim_robot.mujoco_bindings import MjData, MjModel, MjvScene, mujoco
from tankguard.sim_robot.mujoco_panda import PandaModel, build_panda
from tankguard.workflows.errors import WorkflowError

__all__ = ["RunVideo", "VideoError", "draw_human", "render_video"]

_MODES: Final = ("monitoring", "coupled", "draining", "compliant")
# The table seen from the operator's side, a little above it.
_LOOKAT: Final = (0.35, 0.0, 0.4)  # [m]
_DISTANCE: Final = 1.9  # [m]
_AZIMUTH: Final = 205.0  # [deg]
_ELEVATION: Final = -18.0  # [deg]
_WHITE: Final = (255, 255, 255)


class VideoError(WorkflowError):
    """A run cannot be rendered: no offscreen OpenGL here, or nothing to draw."""


@dataclass(frozen=True)
class RunVideo(JsonRecord):
    """What was written: the file, its frames and size [bytes], the render's time [s]."""

    path: Path
    frames: int
    width: int
    height: int
    size_bytes: int
    render_s: float


def _renderer(model: MjModel, width: int, height: int) -> MjData:
    try:
        return mujoco.Renderer(model, height, width)
    except Exception as exc:  # MuJoCo raises plain exceptions for a missing GL
        raise VideoError(
            f"no offscreen OpenGL for MuJoCo ({type(exc).__name__}: {exc}); set MUJOCO_GL to "
            "egl or osmesa where one of them is installed"
        ) from exc


def _tank_overlay(image: Image.Image, run: RunData, k: int | None, t_s: float) -> None:
    draw = ImageDraw.Draw(image)
    draw.text((8, 6), f"t = {t_s:5.2f} s", fill=_WHITE)
    if k is None:
        return
    tanks = run.tanks
    draw.text((8, 20), f"tanks: {_MODES[int(tanks['mode'][k])]}", fill=_WHITE)
    energy, lower, upper = (tanks[f][k].astype(np.float64) for f in ("energy", "lower", "upper"))
    for j in range(NUM_JOINTS):
        y = 38 + 10 * j
        span = max(float(upper[j] - lower[j]), 1e-9)
        fraction = float(np.clip((energy[j] - lower[j]) / span, 0.0, 1.0))
        inside = lower[j] <= energy[j] <= upper[j]
        draw.rectangle((24, y, 124, y + 6), outline=(200, 200, 200))
        draw.rectangle(
            (24, y, 24 + round(100 * fraction), y + 6),
            fill=(60, 200, 90) if inside else (230, 50, 50),
        )
        draw.text((8, y - 3), str(j + 1), fill=_WHITE)


def render_video(
    path: str | os.PathLike[str],
    out: Path,
    task: Task,
    *,
    fps: float = 15.0,
    width: int = 400,
    height: int = 300,
) -> RunVideo:
    """Render the run at path into the GIF out; VideoError where it cannot."""
    started = time.perf_counter()
    run = read_run(path)
    t = run.task_time_s()
    if len(t) < 2:
        raise VideoError(f"{path} holds fewer than two states: nothing to animate")
    panda = build_panda(world=task.environment)
    renderer = _renderer(panda.model, width, height)
    data = panda.new_data()
    camera = mujoco.MjvCamera()
    camera.lookat[:] = _LOOKAT
    camera.distance, camera.azimuth, camera.elevation = _DISTANCE, _AZIMUTH, _ELEVATION
    frames = []
    for frame_t in np.arange(0.0, t[-1], 1.0 / fps):
        k = int(row_at(t, frame_t))
        _pose(run, k, data, panda)
        mujoco.mj_forward(panda.model, data)
        renderer.update_scene(data, camera=camera)
        draw_human(run, int(run.states["seq"][k]), renderer.scene)
        image = Image.fromarray(renderer.render())
        _tank_overlay(image, run, _tank_row(run, int(run.states["seq"][k])), float(frame_t))
        frames.append(image.convert("P", palette=Image.Palette.ADAPTIVE))
    if not frames:
        raise VideoError(f"{path} lasts less than a frame at {fps} fps")
    out.parent.mkdir(parents=True, exist_ok=True)
    frames[0].save(out, save_all=True, append_images=frames[1:], duration=round(1000 / fps), loop=0)
    return RunVideo(
        out, len(frames), width, height, out.stat().st_size, time.perf_counter() - started
    )


def draw_human(run: RunData, seq: int, scene: MjvScene) -> None:
    """The human's contact pad at tick seq, as the sim has it, drawn into the scene: red
    while touched (the run's model has no body part; its truth says where it is)."""
    if not len(run.human) or scene.ngeom >= scene.maxgeom:
        return
    h = int(row_at(run.human["seq"], seq))
    if not run.human["present"][h]:
        return
    position = run.human["position"][h].astype(np.float64)
    rgba = BODY_PART_TOUCHED_RGBA if bool(run.human["in_contact"][h]) else BODY_PART_RGBA
    radius = float(run.human["radius"][h])
    mujoco.mjv_initGeom(
        scene.geoms[scene.ngeom],
        mujoco.mjtGeom.mjGEOM_SPHERE,
        np.array([radius, 0.0, 0.0]),
        position,
        np.eye(3).flatten(),
        np.array(rgba, dtype=np.float32),
    )
    scene.ngeom += 1


def _tank_row(run: RunData, seq: int) -> int | None:
    if not run.has_guard:
        return None
    return int(row_at(run.tanks["seq"], seq))


def _pose(run: RunData, k: int, data: MjData, panda: PandaModel) -> None:
    """The arm, the fingers, the peg and the plate of state k into data."""
    ids = panda.ids
    qpos = data.qpos
    qpos[ids.arm_qpos : ids.arm_qpos + NUM_JOINTS] = run.states["q"][k]
    seq = int(run.states["seq"][k])
    if len(run.gripper):
        g = int(row_at(run.gripper["time"], run.states["time"][k]))
        for address in ids.finger_qpos:
            qpos[address] = float(run.gripper["width"][g]) / 2.0
    world = panda.world
    if world is not None and len(run.world):
        w = int(row_at(run.world["seq"], seq))
        qpos[world.peg_qpos : world.peg_qpos + 3] = run.world["peg_position"][w]
        qpos[world.peg_qpos + 3 : world.peg_qpos + 7] = run.world["peg_quat_wxyz"][w]
        qpos[world.plate_qpos] = -float(run.world["spring_compression"][w])
