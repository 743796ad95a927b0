"""The battery comparison's figures, page and printed table from a comparison's records: each
figure that has data, none that has not, and the page and the table with every detector and its
rates' intervals."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from tankguard.analysis.battery.detector_table import DetectorSummary, RocPoint, SweepCurves
from tankguard.analysis.battery.figures import write_battery_figures, write_battery_page
from tankguard.analysis.battery.results import (
    BatteryReport,
    CollisionRow,
    Comparison,
    GuardedOutcome,
    TankHalfWidth,
)
from tankguard.cli.battery import print_battery

ROWS = ("tank", "tank_tuned", "builtin_franka_ros", "builtin_tuned", "observer_tuned")
FIGURES = {"roc.png", "latency.png", "forces.png", "summary.png"}


def _row(
    latencies: tuple[float, ...], false_alarms: tuple[int, ...] = (0,) * 6, collisions: int = 4
) -> DetectorSummary:
    """A detector's row from its detected collisions' latencies among collisions, and the false
    alarms of each of six 30 s judged nominal runs."""
    row = DetectorSummary.of(
        thresholds=np.full(7, 0.5),
        latencies_ms=latencies,
        collisions=collisions,
        early_alarms=0,
        false_alarms_by_run=false_alarms,
        nominal_hours=len(false_alarms) * 30.0 / 3600.0,
    )
    return dataclasses.replace(row, median_peak_force_n=80.0 if latencies else None)


def _collision(
    name: str, region: str, latency: dict[str, float | None], early: tuple[str, ...] = ()
) -> CollisionRow:
    return CollisionRow(
        name=name,
        region=region,
        phase=None,
        constrained=region == "hand",
        latency_ms=latency,
        early_alarm={row: row in early for row in ROWS},
        peak_force_n=180.0,
        contact_force_n=260.0,
        force_limit_n=140.0,
    )


def _outcome(name: str, peak: float) -> GuardedOutcome:
    return GuardedOutcome(
        onset_s=2.0,
        peak_force_n=peak,
        contact_force_n=1.5 * peak,
        force_limit_n=140.0,
        within_limit=peak <= 140.0,
        energy_before_compliant_j=0.4,
        time_to_compliance_ms=30.0,
        force_to_move_n=None,
        probe_max_n=None,
        probe_contact_force_n=None,
        tank_detected_live=True,
        fci_reflex=False,
        name=name,
    )


def _result(
    collision_runs: tuple[CollisionRow, ...] | None = None,
    outcomes: tuple[GuardedOutcome, ...] | None = None,
) -> Comparison:
    every: dict[str, float | None] = dict.fromkeys(ROWS, 12.0)
    runs = (
        _collision("upper_arm_push", "upper_arm", every),
        _collision("hand_clamp", "hand", every | {"builtin_franka_ros": None}),  # missed
        _collision("forearm_brush", "forearm", every, early=("tank_tuned",)),
        # tank_tuned not judged on this run (absent, not missed).
        _collision("chest_bump", "chest", {"tank": 5.0, "observer_tuned": 0.0}),
    )
    return Comparison(
        battery="smoke <b>",  # escaped on the page
        nominal_training=4,
        nominal_judged=6,
        collisions=4,
        collisions_without_contact=0,
        refused_scenarios=(),
        tank_half_width_j=TankHalfWidth(min=(0.001,) * 7, max=(0.01,) * 7),
        detectors={
            "tank": _row((9.0, 7.0, 12.0, 9.0)),
            "tank_tuned": _row((14.0, 10.0, 30.0), (1, 0, 0, 0, 0, 0)),
            "builtin_franka_ros": _row((40.0, 35.0)),
            "builtin_tuned": _row((), collisions=0),  # no collision judged: all None
            # Alarms on the onset tick; three false alarms in two runs.
            "observer_tuned": _row((0.0,) * 4, (2, 1, 0, 0, 0, 0)),
        },
        collision_runs=runs if collision_runs is None else collision_runs,
        guarded_outcomes=(
            (_outcome("upper_arm_push", 95.0), _outcome("hand_clamp", 150.0))
            if outcomes is None
            else outcomes
        ),
    )


def _curves() -> SweepCurves:
    points = tuple(
        RocPoint(s, false_positive_rate=max(0.0, 0.5 - s / 4), detection_rate=min(1.0, 0.6 / s))
        for s in (0.5, 1.0, 2.0)
    )
    return SweepCurves(tank=points, builtin=points, observer=points)


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[Path]]:
    """The figures of _result, drawn once for the tests that read them."""
    out = tmp_path_factory.mktemp("battery") / "figures"  # created by the writer
    return out, write_battery_figures(_result(), _curves(), out)


def test_each_figure_is_a_png_of_a_sane_size(written: tuple[Path, list[Path]]) -> None:
    out, paths = written
    assert {p.name for p in paths} == FIGURES
    for path in paths:
        assert path.parent == out
        with Image.open(path) as image:
            assert image.format == "PNG"
            width, height = image.size
            assert 300 <= width <= 2000
            assert 200 <= height <= 1500


def test_the_page_shows_every_figure_and_every_detector(written: tuple[Path, list[Path]]) -> None:
    out, paths = written
    page = write_battery_page(_result(), paths, out).read_text(encoding="utf-8")
    for name in FIGURES | set(ROWS):
        assert name in page
    assert "smoke &lt;b&gt;" in page
    assert "1/6" in page  # tank_tuned's false positives of its nominal runs
    assert "75 % [30-95]" in page  # its detection rate, 3/4, with its Wilson interval
    assert "33 % [10-70]" in page  # observer_tuned's false-positive rate, 2/6
    assert "3 (60.0/h)" in page  # its false alarms, in 6 x 30 s
    assert "4 nominal training runs, 6 judged nominal runs, 4 collision runs" in page


def test_the_command_lines_table_shows_the_intervals_too(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLUMNS", "160")  # one line a detector
    print_battery(BatteryReport(_result(), page=Path("index.html")), as_json=False)
    printed = capsys.readouterr().out
    assert "75 % [30-95]" in printed
    assert "2/6, 33 % [10-70]" in printed
    assert "3, 60.0/h" in printed
    assert "Wilson interval in brackets" in printed


def test_a_figure_without_data_is_left_out(tmp_path: Path) -> None:
    result = _result(collision_runs=(), outcomes=())
    empty = SweepCurves(tank=(), builtin=(), observer=())
    paths = write_battery_figures(result, empty, tmp_path)
    assert [p.name for p in paths] == ["summary.png"]


def test_guarded_outcomes_alone_still_draw_the_forces(tmp_path: Path) -> None:
    result = _result(collision_runs=(), outcomes=(_outcome("bare", 50.0),))
    paths = write_battery_figures(result, _curves(), tmp_path)
    assert [p.name for p in paths] == ["roc.png", "forces.png", "summary.png"]


def test_the_comparisons_json_keeps_the_keys_users_read() -> None:
    data = json.loads(json.dumps(_result().to_json()))
    assert list(data) == [
        "battery",
        "nominal_training",
        "nominal_judged",
        "collisions",
        "collisions_without_contact",
        "refused_scenarios",
        "tank_half_width_j",
        "detectors",
        "collision_runs",
        "guarded_outcomes",
        "failed_runs",
    ]
    assert data["tank_half_width_j"] == {"min": [0.001] * 7, "max": [0.01] * 7}
    assert list(data["detectors"]["tank"]) == [
        "detection_rate",
        "collisions",
        "median_latency_ms",
        "max_latency_ms",
        "false_positives",
        "nominal_runs",
        "early_alarms",
        "thresholds",
        "detection_rate_ci",
        "false_positive_rate",
        "false_positive_rate_ci",
        "nominal_hours",
        "false_alarms_per_hour",
        "detection_delay_ms",
        "detection_failures",
        "false_alarms",
        "median_peak_force_n",
    ]
    observer = data["detectors"]["observer_tuned"]
    assert observer["detection_delay_ms"] == {"median": 0.0, "p90": 0.0, "max": 0.0}
    assert (observer["false_positives"], observer["false_alarms"]) == (2, 3)
    assert observer["false_alarms_per_hour"] == pytest.approx(60.0)
    low, high = observer["false_positive_rate_ci"]
    assert low < 2 / 6 < high
    assert data["detectors"]["builtin_tuned"]["detection_rate_ci"] is None
    run = data["collision_runs"][1]
    assert run["latency_ms"]["builtin_franka_ros"] is None
    assert set(run) == {
        "name",
        "region",
        "phase",
        "constrained",
        "latency_ms",
        "early_alarm",
        "peak_force_n",
        "contact_force_n",
        "force_limit_n",
    }
    assert data["guarded_outcomes"][0]["name"] == "upper_arm_push"
    curves = json.loads(json.dumps(_curves().to_json()))
    assert list(curves) == ["tank", "builtin", "observer"]
    assert curves["tank"][0] == {"scale": 0.5, "false_positive_rate": 0.375, "detection_rate": 1.0}
