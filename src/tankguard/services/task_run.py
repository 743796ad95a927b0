"""`tankguard run`: one task end to end over the services, then the verdict from its recording.

The robot-server builds the task's world (its [environment]) in the sim, the controller runs
the chosen task law, the recorder records; the run lasts the task's phases. The verdict comes
from the sim's truth and the robot's flags in the MCAP (analysis.task_report).
"""

from __future__ import annotations

import dataclasses
import tempfile
from dataclasses import dataclass
from pathlib import Path

from tankguard.analysis.task_report import TaskReport, task_report
from tankguard.control.task import default_task, load_task
from tankguard.protocol.transport import DEFAULT_ENDPOINT
from tankguard.services import launcher
from tankguard.services.config_file import dump_toml
from tankguard.services.controller import CONTROL_LAWS
from tankguard.services.errors import LaunchError, ServiceConfigError
from tankguard.services.planning import plan_task

__all__ = ["TaskRunConfig", "run_task"]


@dataclass(frozen=True)
class TaskRunConfig:
    """controller: a task law of CONTROL_LAWS (plan: the task's plan, made first if it is not
    cached); task: the task file (None: the shipped one)."""

    controller: str = "baseline"
    task: Path | None = None
    output: Path = Path("recordings/task.mcap")
    seed: int = 0
    endpoint: str = DEFAULT_ENDPOINT

    def __post_init__(self) -> None:
        if self.controller not in CONTROL_LAWS or self.controller == "hold":
            valid = sorted(set(CONTROL_LAWS) - {"hold"})
            raise ServiceConfigError(f"--controller {self.controller!r}: valid are {valid}")


def run_task(config: TaskRunConfig) -> TaskReport:
    """Run the task over the three services and judge the recording."""
    task = default_task() if config.task is None else load_task(config.task)
    world = {
        key: list(value) if isinstance(value, tuple) else value
        for key, value in dataclasses.asdict(task.environment).items()
    }
    controller: dict[str, object] = {"law": config.controller}
    if config.task is not None:
        controller["task"] = str(config.task.resolve())
    if config.controller == "plan":
        controller["plan"] = str(plan_task(task).path.resolve())  # planned once, then cached
    with tempfile.TemporaryDirectory() as tmp:
        stack_toml = Path(tmp) / "stack.toml"
        stack_toml.write_text(
            dump_toml(
                {
                    "robot_server.sim": {"seed": config.seed, "world": world},
                    "controller": controller,
                }
            ),
            encoding="utf-8",
        )
        stack = launcher.StackConfig(
            ticks=round(task.duration * 1000),
            output=config.output,
            endpoint=config.endpoint,
            config_file=stack_toml,
            overwrite=True,
        )
        if launcher.main(stack) != 0:
            raise LaunchError("the task's stack did not run to its end (see above)")
    return task_report(config.output)
