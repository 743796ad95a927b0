"""A small battery end to end: training runs calibrate the tanks, blind and guarded collision
runs, the comparison recomputed offline from the MCAPs, the sweep, and the errors."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from tankguard.analysis.battery.comparison import compare, sweep_dir
from tankguard.analysis.battery.detector_study import first_alarm, read_signals
from tankguard.analysis.battery.detector_table import TANK_FLOOR_J
from tankguard.analysis.battery.harder_runs import HARDER_BY_FRACTION, HARDER_BY_N
from tankguard.analysis.battery.index import BUDGET_FILE, INDEX_FILE, BatteryDirError, read_index
from tankguard.analysis.battery.probe import ProbeRamp, force_to_move
from tankguard.analysis.battery.results import BatteryReport
from tankguard.analysis.battery.signals_file import load_signals
from tankguard.cli.parser import main
from tankguard.control.energy_budget import BudgetFileError, load_budget
from tankguard.control.robot_model import RobotModel
from tankguard.workflows.battery import KeepRecordings, run_battery
from tankguard.workflows.run_pool import dask_pool
from tests.support.plans import OptimisedPlan

# Every test reads the battery's runs (about a minute and a half to make).
pytestmark = pytest.mark.slow

_BATTERY = """
name = "small"
after_arrival_s = 2.5
[nominal]
seeds = [100, 101]
training = 1
[[scenarios]]
name = "chest_approach"
seed = 210
human = { region = "chest", constrained = true, speed = 0.0, phase = "approach", at = 0.8 }
[[scenarios]]
name = "chest_descend"
human = { region = "chest", constrained = true, speed = 0.0, phase = "descend", at = 0.5 }
"""


@pytest.fixture(scope="module")
def battery(
    tmp_path_factory: pytest.TempPathFactory, optimised_plan: OptimisedPlan
) -> tuple[Path, BatteryReport]:
    """The small battery, run once for the module (two task runs and one collision pair)."""
    out = tmp_path_factory.mktemp("battery")
    source = out / "small.toml"
    source.write_text(_BATTERY, encoding="utf-8")
    return out, run_battery(source, out / "runs", progress=False, keep=KeepRecordings.ALL)


def test_one_training_run_gives_the_tanks_the_floor_and_offline_equals_live(
    battery: tuple[Path, BatteryReport],
) -> None:
    out, report = battery
    result = report.comparison
    runs = out / "runs"
    index = read_index(runs)
    assert [e.kind for e in index.runs] == ["training", "nominal", "blind", "guarded"]
    # The file is the records' JSON, key for key; and the JSON printed, the result's and page's.
    assert json.loads((runs / INDEX_FILE).read_text(encoding="utf-8")) == index.to_json()
    printed = json.loads(json.dumps(report.to_json()))
    assert printed == result.to_json() | {"page": str(report.page)}
    assert set(printed["detectors"]["tank"]) >= {"detection_rate", "median_peak_force_n"}
    # Head-on under the descending hand is inside the peg's stand: refused, the rest still ran.
    (refused,) = result.refused_scenarios
    assert refused.name == "chest_descend"
    assert "scenarios[1].human.at" in refused.reason
    assert "inside the arm, the peg or the scene" in refused.reason
    # One training run has no spread: the bounds are the floor alone, E_TF -/+ 1 mJ.
    budget = load_budget(runs / BUDGET_FILE)
    np.testing.assert_allclose(0.5 * (budget.upper - budget.lower), TANK_FLOOR_J)
    assert result.tank_half_width_j.max == (TANK_FLOOR_J,) * 7
    # Recomputed offline from the signals, the comparison is the one the run printed; the
    # signals are the MCAPs' to the bit.
    assert compare(runs) == result
    for entry in index.runs:
        assert entry.signals is not None
        saved = load_signals(runs / entry.signals)
        recorded = read_signals(entry.mcap_in(runs), RobotModel())
        for name, values in recorded.signals.items():
            np.testing.assert_array_equal(saved.signals[name], values, err_msg=name)
        np.testing.assert_array_equal(saved.time_ns, recorded.time_ns)
        np.testing.assert_array_equal(saved.fci_collision, recorded.fci_collision)
        assert (saved.onset_ns, saved.detected_ns) == (recorded.onset_ns, recorded.detected_ns)
        for field in ("time_ns", "contact_force", "compression", "energy"):
            saved_body, recorded_body = getattr(saved.body, field), getattr(recorded.body, field)
            np.testing.assert_array_equal(saved_body, recorded_body, err_msg=field)
    page = report.page
    assert page.is_file()
    for figure in ("roc.png", "latency.png", "forces.png", "summary.png"):
        assert (page.parent / figure).stat().st_size > 1000, figure
        assert figure in page.read_text(encoding="utf-8"), figure
    # The live tank detector's first alarm in the blind run is the offline one.
    blind = next(e for e in index.runs if e.kind == "blind")
    assert blind.mcap is not None
    run = read_signals(runs / blind.mcap, RobotModel())
    offline = first_alarm(run, "tank", np.zeros(7))
    live = blind.live_alarm_s["tank"]
    assert live is not None
    assert offline is not None
    assert live == pytest.approx(offline * 1e-9)
    assert run.onset_ns is not None


def test_the_tanks_detect_the_clamped_chest_and_the_arm_then_yields(
    battery: tuple[Path, BatteryReport],
) -> None:
    _out, report = battery
    (collision,) = report.comparison.collision_runs
    assert collision.name == "chest_approach"
    assert collision.early_alarm["tank"] is False
    latency = collision.latency_ms["tank"]
    assert latency is not None
    assert 0.0 <= latency < 500.0
    (outcome,) = report.comparison.guarded_outcomes
    assert outcome.name == "chest_approach"
    assert outcome.time_to_compliance_ms is not None
    # Reacting, the tanks leave less force on the chest than the blind run's.
    assert outcome.peak_force_n < collision.peak_force_n
    # Compliant, the arm yields to the probe's first steps, far below its last one.
    assert outcome.force_to_move_n is not None
    assert outcome.probe_max_n is not None
    assert outcome.force_to_move_n <= 0.25 * outcome.probe_max_n
    rows = report.comparison.detectors
    assert set(rows) == {
        "tank",
        "builtin_franka_ros",
        "builtin_libfranka_examples",
        "builtin_tuned",
        "observer_tuned",
        "tank_or_still_force",
    }
    for row in rows.values():
        assert row.nominal_runs == 1
        # The judged run's hours are its recording's span; its alarms, at least one a run.
        assert 0.0 < row.nominal_hours < 0.1
        assert row.false_alarms >= row.false_positives


def test_the_misses_command_explains_the_tanks_on_the_battery(
    battery: tuple[Path, BatteryReport], capsys: pytest.CaptureFixture[str]
) -> None:
    out, report = battery
    runs = out / "runs"
    assert main(["misses", str(runs), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    (collision,) = report.comparison.collision_runs
    (row,) = printed["rows"]
    assert printed["collisions"] == 1
    assert printed["in_time"] + printed["late"] + printed["missed"] == 1
    assert row["name"] == collision.name
    assert row["latency_ms"] == collision.latency_ms["tank"]
    # The chest met late in the approach: the arm moving, energy into the chest, its spring
    # pressed; the detection window's peak is at most the whole run's.
    assert row["tcp_speed_mm_s"] > 5.0
    assert row["energy_mj"] > 0.0
    assert 0.0 < row["peak_force_n"] <= collision.peak_force_n
    assert (runs / "figures" / "misses.png").stat().st_size > 1000
    # The guarded run is listed as harder exactly when the comparison's peaks say so.
    (outcome,) = report.comparison.guarded_outcomes
    blind = collision.peak_force_n
    harder = outcome.peak_force_n > blind + max(HARDER_BY_N, HARDER_BY_FRACTION * blind)
    assert [h["name"] for h in printed["harder"]] == ([collision.name] if harder else [])
    # The same for the fused detector; a detector the comparison has not is refused by name.
    assert main(["misses", str(runs), "--json", "--detector", "tank_or_still_force"]) == 0
    fused = json.loads(capsys.readouterr().out)
    assert fused["detector"] == "tank_or_still_force"
    assert fused["rows"][0]["latency_ms"] == collision.latency_ms["tank_or_still_force"]
    assert main(["misses", str(runs), "--detector", "psychic"]) == 1
    assert "UnknownDetectorError" in capsys.readouterr().err


def test_a_probe_that_never_moves_the_arm_gives_none(
    battery: tuple[Path, BatteryReport],
) -> None:
    out, _ = battery
    guarded = next(e for e in read_index(out / "runs").runs if e.kind == "guarded")
    run = read_signals(guarded.mcap_in(out / "runs"), RobotModel())
    probe = guarded.probe
    assert probe is not None
    assert force_to_move(run, probe) is not None
    # A probe after the run's end, or one that no tick falls in, finds nothing.
    late = ProbeRamp(start_s=60.0, direction=probe.direction)
    assert force_to_move(run, late) is None


def test_the_sweep_trades_false_alarms_for_detections(
    battery: tuple[Path, BatteryReport],
) -> None:
    out, _ = battery
    curves = sweep_dir(out / "runs").by_detector()
    assert set(curves) == {"tank", "builtin", "observer"}
    for name, points in curves.items():
        scales = [p.scale for p in points]
        assert scales == sorted(scales), name
        # Higher thresholds never alarm where lower ones did not: false alarms only fall.
        rates = [p.false_positive_rate for p in points]
        assert rates == sorted(rates, reverse=True), name


def test_a_battery_directory_missing_its_index_or_budget_is_named(
    battery: tuple[Path, BatteryReport], tmp_path: Path
) -> None:
    out, _ = battery
    with pytest.raises(BatteryDirError, match=r"no index\.json"):
        compare(tmp_path)
    copy = tmp_path / "copy"
    shutil.copytree(out / "runs", copy)
    (copy / BUDGET_FILE).unlink()
    with pytest.raises(BudgetFileError, match=BUDGET_FILE):
        compare(copy)
    shutil.copy(out / "runs" / BUDGET_FILE, copy / BUDGET_FILE)
    index = json.loads((copy / INDEX_FILE).read_text(encoding="utf-8"))
    for entry in index["runs"]:
        entry["kind"] = "nominal" if entry["kind"] == "training" else entry["kind"]
    (copy / INDEX_FILE).write_text(json.dumps(index), encoding="utf-8")
    with pytest.raises(BatteryDirError, match="no training runs"):
        compare(copy)


def test_the_battery_runs_over_the_services_too(
    battery: tuple[Path, BatteryReport], tmp_path: Path
) -> None:
    source = tmp_path / "small.toml"
    source.write_text(_BATTERY, encoding="utf-8")
    result = run_battery(
        source, tmp_path / "runs", progress=False, services=True, keep=KeepRecordings.ALL
    ).comparison
    blind = next(e for e in read_index(tmp_path / "runs").runs if e.kind == "blind")
    # Over the services, the live alarm is the controller's own detection, recorded.
    (collision,) = result.collision_runs
    latency = collision.latency_ms["tank"]
    assert latency is not None
    run = read_signals(blind.mcap_in(tmp_path / "runs"), RobotModel())
    assert run.onset_ns is not None
    assert blind.live_alarm_s["tank"] == pytest.approx(run.onset_ns * 1e-9 + latency * 1e-3)
    (outcome,) = result.guarded_outcomes
    assert outcome.time_to_compliance_ms is not None
    assert outcome.force_to_move_n is None  # the probe is sim-only, in one process
    # Lock-step over zenoh, the same sim and laws detect as they do in one process.
    (in_process,) = battery[1].comparison.collision_runs
    for name, value in in_process.latency_ms.items():
        assert (value is None) == (collision.latency_ms[name] is None), name
        if value is not None:
            assert collision.latency_ms[name] == pytest.approx(value, abs=5.0), name


def test_the_battery_runs_on_a_dask_cluster_with_the_same_table(
    battery: tuple[Path, BatteryReport], tmp_path: Path
) -> None:
    source = tmp_path / "small.toml"
    source.write_text(_BATTERY, encoding="utf-8")
    with dask_pool(workers=2) as pool:
        report = run_battery(source, tmp_path / "runs", progress=False, pool=pool)
    on_cluster, in_process = report.comparison, battery[1].comparison
    assert on_cluster.failed_runs == ()
    assert [e.name for e in read_index(tmp_path / "runs").runs] == [
        e.name for e in read_index(battery[0] / "runs").runs
    ]
    # Each run is the same seeded simulation wherever it runs: the same table, from signals
    # alone where a run told nothing (the default keeps the MCAPs of the training runs and of
    # those a detector set on them misses or alarms on).
    runs = tmp_path / "runs"
    for entry in read_index(runs).runs:
        assert entry.signals is not None
        assert (runs / entry.signals).is_file()
        assert (entry.mcap is not None) == (runs / f"{entry.name}.{entry.kind}.mcap").is_file()
    kept = {e.kind for e in read_index(runs).runs if e.mcap is not None}
    assert "training" in kept
    nominal = next(r for r in read_index(runs).runs if r.kind == "nominal")
    set_on_training = ("tank", "builtin_tuned", "observer_tuned", "tank_or_still_force")
    any_false_alarm = any(on_cluster.detectors[name].false_alarms for name in set_on_training)
    assert (nominal.mcap is not None) == any_false_alarm
    assert on_cluster.detectors == in_process.detectors
    assert on_cluster.collision_runs == in_process.collision_runs
    assert on_cluster.guarded_outcomes == in_process.guarded_outcomes
