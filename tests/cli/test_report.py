"""`tankguard report` on a real recorded run, and named errors (never a traceback) on bad input."""

from __future__ import annotations

import os
import re
import subprocess
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from tankguard.analysis.run_figures import Series, decimate
from tankguard.cli.parser import main as tankguard_main
from tests.support.runs import record_baseline_run
from tests.support.stack import tankguard_command


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return record_baseline_run(tmp_path_factory.mktemp("report") / "run.mcap")


def test_report_of_a_baseline_run_has_its_figures_and_notes(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "report"
    assert tankguard_main(["report", str(recording), "-o", str(out)]) == 0
    figures = {"torques.png", "joints.png", "tcp.png", "pre_impact.png"}
    assert {p.name for p in out.glob("*.png")} == figures
    page = (out / "index.html").read_text()
    for name in (*figures, "task_completed", "no TankState"):
        assert name in page
    assert "no tank figure" in capsys.readouterr().out


def test_report_of_a_task_naming_no_region_says_why_it_draws_no_limits(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    shipped = resources.files("tankguard.control").joinpath("tasks", "peg_in_hole.toml")
    lines = shipped.read_text(encoding="utf-8").splitlines()
    task = tmp_path / "no_regions.toml"
    task.write_text("\n".join(line for line in lines if not line.startswith("regions")))
    out = tmp_path / "report"
    assert tankguard_main(["report", str(recording), "-o", str(out), "--task", str(task)]) == 0
    assert not (out / "pre_impact.png").exists()
    assert "pre-impact: no task naming body regions" in capsys.readouterr().out


def _truncated(recording: Path, tmp_path: Path) -> Path:
    path = tmp_path / "truncated.mcap"
    path.write_bytes(recording.read_bytes()[: recording.stat().st_size // 2])
    return path


def _foreign(tmp_path: Path) -> Path:
    from mcap.writer import Writer  # noqa: PLC0415 - only this case writes a foreign file

    path = tmp_path / "foreign.mcap"
    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2")
        schema = writer.register_schema("std_msgs/msg/String", "ros2msg", b"string data")
        channel = writer.register_channel("/chatter", "cdr", schema)
        writer.add_message(
            channel, log_time=0, data=b"\x00\x01\x00\x00\x03\x00\x00\x00hi\x00", publish_time=0
        )
        writer.finish()
    return path


@pytest.mark.parametrize(
    ("make", "named"),
    [
        (_truncated, "DamagedFileError"),
        (lambda _, tmp: _foreign(tmp), "MissingDataError: no tankguard_msgs/msg/RobotState in"),
        (lambda _, tmp: (tmp / "empty.mcap").touch() or tmp / "empty.mcap", "EmptyFileError"),
        (lambda _, tmp: tmp / "absent.mcap", "FileNotFoundError"),
    ],
)
@pytest.mark.parametrize("command", ["report", "info"])
def test_bad_input_is_one_named_line(
    recording: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    make: object,
    named: str,
    command: str,
) -> None:
    path = make(recording, tmp_path)  # type: ignore[operator]
    if command == "info" and path.name == "foreign.mcap":
        # info lists what a foreign file holds, and says what it lacks.
        assert tankguard_main([command, str(path)]) == 0
        assert "no tankguard_msgs/msg/RobotState" in capsys.readouterr().out
        return
    args = [command, str(path)] + (["-o", str(tmp_path / "out")] if command == "report" else [])
    assert tankguard_main(args) == 1
    err = capsys.readouterr().err
    assert named in err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_decimation_keeps_every_peak() -> None:
    t = np.arange(30_000) * 1e-3
    y = np.sin(t)[:, None] * np.ones(7)
    y[12_345, 3] = 9.0  # one tick's spike survives
    td, yd = decimate(t, y)
    assert len(yd) <= 2100
    assert yd[:, 3].max() == 9.0
    assert td[np.argmax(yd[:, 3]), 3] == t[12_345]
    assert np.all(np.diff(td, axis=0) >= 0)


def test_a_reference_is_drawn_over_the_runs_span_only() -> None:
    # a 6.5 s run against a 30 s plan: the plan's q* stops where the run stopped
    t = np.arange(0.0, 30.0 + 1e-9, 0.01)
    planned = Series("q*", t, np.tile(t[:, None], (1, 7)), "black")
    shown = planned.until(6.5)
    assert shown.t[-1] == pytest.approx(6.5)
    assert shown.values.shape == (len(shown.t), 7)
    np.testing.assert_array_equal(shown.values[:, 0], shown.t)
    assert (shown.label, shown.color) == ("q*", "black")


@pytest.mark.slow
def test_the_video_of_a_run_is_rendered_offscreen_into_its_page(
    recording: Path, tmp_path: Path
) -> None:
    # a process of its own: MuJoCo takes its OpenGL when first imported, and the command line
    # sets it (offscreen) before that
    out = tmp_path / "report"
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    command = tankguard_command("report", str(recording), "-o", str(out), "--video")
    done = subprocess.run(
        command, check=False, env=env, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    assert "report: rendered" in done.stdout
    with Image.open(out / "run.gif") as gif:
        # the 2 s run at 15 frames a second of its own time
        assert gif.n_frames == 30
        assert gif.size == (400, 300)
        gif.seek(0)
        first = np.asarray(gif.convert("RGB"), dtype=np.int16)
        gif.seek(29)
        last = np.asarray(gif.convert("RGB"), dtype=np.int16)
    # the overlay's clock changed, and the scene was drawn (not a blank frame)
    assert np.abs(first - last).sum() > 0
    assert first.std() > 10
    assert "run.gif" in (out / "index.html").read_text()


def test_info_tells_the_task_and_the_tanks_verdicts_when_asked(
    recording: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert tankguard_main(["info", str(recording), "--verdict"]) == 0
    printed = capsys.readouterr().out
    # a 2 s baseline run: the task is far from done, and no tanks ran
    assert re.search(r"task_completed: False", printed)
    assert "reflex: False" in printed
    assert "tanks_" not in printed
