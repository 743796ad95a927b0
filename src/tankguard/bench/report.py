"""`tankguard bench report`: seconds to write the report of a 30 s guarded run (goal: <= 5 s).

The run is made up, not simulated (a real one needs a plan, a calibration and ~40 s of
simulation): 30,000 ticks of what a guarded run records, per tick a RobotState, a TorqueCommand,
a TankState and the sim's world truth, the hand's state at 100 Hz, and a collision detected at
20 s (drain, compliant), with a plan the run names. Every figure of the report is drawn. Medians
of three: in process (read, figures, page), and the whole `tankguard report` command.
"""

from __future__ import annotations

import statistics
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np

from tankguard.analysis.run_page import write_run_page
from tankguard.bench.controller import synthetic_plan
from tankguard.control.energy_budget import plan_content_hash
from tankguard.control.plan import Plan, save_plan
from tankguard.control.reaction import GuardMode
from tankguard.control.task_loader import default_task
from tankguard.protocol.json_record import JsonRecord
from tankguard.protocol.keys import DEFAULT_ROBOT_NAME, RobotKeys
from tankguard.protocol.messages import (
    GripperState,
    RobotState,
    SafetyEvent,
    SafetyEventKind,
    SimWorldTruth,
    TankState,
    TorqueCommand,
)
from tankguard.protocol.robot import NUM_JOINTS
from tankguard.recording import McapWriter
from tankguard.services.launcher import tankguard_command

__all__ = ["TICKS", "ReportFigures", "run", "write_guarded_run"]

TICKS: Final = 30_000
_TICK_NS: Final = 1_000_000
_DETECTED_TICK: Final = 20_000


def write_guarded_run(path: Path, plan: Plan, ticks: int = TICKS) -> None:
    """A made-up guarded run of plan: ticks of every message a real one records."""
    keys = RobotKeys(DEFAULT_ROBOT_NAME)
    rng = np.random.default_rng(0)
    plan_hash = plan_content_hash(plan)
    mode = GuardMode.COUPLED
    with McapWriter(path) as writer:
        for seq in range(ticks):
            now = seq * _TICK_NS
            s = seq * 1e-3
            q = plan.sample(s).q + 1e-3 * rng.standard_normal(NUM_JOINTS)
            state = RobotState(seq=seq, time=now, q=q, dq=rng.standard_normal(NUM_JOINTS))
            state.o_t_ee[12:15] = (0.3 + 0.1 * np.sin(s), 0.1 * np.cos(s), 0.4)
            writer.write_message(keys.state, state, now)
            writer.write_message(
                keys.command, TorqueCommand(seq, rng.standard_normal(NUM_JOINTS)), now
            )
            kinds = []
            if seq == 0:
                kinds.append(SafetyEventKind.STARTED)
            if seq == _DETECTED_TICK:
                mode = GuardMode.DRAINING
                kinds += [SafetyEventKind.COLLISION_DETECTED, SafetyEventKind.DRAIN_STARTED]
            if seq == _DETECTED_TICK + 300:
                mode = GuardMode.COMPLIANT
                kinds.append(SafetyEventKind.COMPLIANT)
            energy = 0.65 + 0.05 * np.sin(s + np.arange(NUM_JOINTS))
            band = np.full(NUM_JOINTS, 0.1)
            writer.write_message(
                keys.tank_state,
                TankState(
                    seq,
                    now,
                    now,
                    int(mode),
                    mode is GuardMode.COUPLED,
                    energy,
                    energy - band,
                    energy + band,
                    np.zeros(NUM_JOINTS),
                    np.zeros(NUM_JOINTS),
                    0.1,
                ),
                now,
            )
            for kind in kinds:
                event = SafetyEvent(
                    seq,
                    now,
                    now,
                    int(kind),
                    int(mode),
                    np.zeros(NUM_JOINTS, dtype=bool),
                    energy,
                    0.1,
                    plan_hash,
                    plan.task_hash,
                )
                writer.write_message(keys.safety_events, event, now)
            if seq % 10 == 0:
                writer.write_message(
                    keys.gripper_state, GripperState(now, 0.04, 0.08, seq > 5000), now
                )
            world = SimWorldTruth(
                seq, now, 0.01, np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3)
            )
            writer.write_message(keys.sim_world_truth, world, now)


@dataclass(frozen=True)
class ReportFigures(JsonRecord):
    """The run's ticks, its recording [MB], the figures drawn; seconds in process and as the
    command (medians)."""

    ticks: float
    recording_mb: float
    figures: float
    report_s: float
    command_s: float


def run(repeats: int = 3) -> ReportFigures:
    """Seconds to report on a 30 s run: in process and as the command."""
    plan = synthetic_plan(default_task(check_reachable=False), dt_s=0.01)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        recording, plan_file = root / "run.mcap", root / "plan.npz"
        write_guarded_run(recording, plan)
        save_plan(plan, plan_file)
        in_process, command = [], []
        figures = 0
        for attempt in range(repeats):
            start = time.perf_counter()
            report = write_run_page(recording, root / f"report-{attempt}", plan=plan)
            in_process.append(time.perf_counter() - start)
            figures = len(report.figures)
            start = time.perf_counter()
            subprocess.run(
                tankguard_command(
                    "report",
                    str(recording),
                    "--plan",
                    str(plan_file),
                    "-o",
                    str(root / f"cli-{attempt}"),
                ),
                check=True,
                capture_output=True,
            )
            command.append(time.perf_counter() - start)
        size_mb = recording.stat().st_size / 1e6
    return ReportFigures(
        ticks=float(TICKS),
        recording_mb=round(size_mb, 1),
        figures=float(figures),
        report_s=round(statistics.median(in_process), 2),
        command_s=round(statistics.median(command), 2),
    )
