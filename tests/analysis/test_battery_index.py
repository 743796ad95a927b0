"""A battery's index read back as the records it was written from, and named errors (never a
KeyError) on an index another or an older tool wrote."""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from pathlib import Path

import pytest

from tankguard.analysis.battery.index import (
    INDEX_FILE,
    BatteryDirError,
    BatteryIndex,
    BatteryIndexError,
    FailedRun,
    IndexEntry,
    RefusedScenario,
    read_index,
)
from tankguard.analysis.battery.probe import ProbeRamp
from tankguard.protocol.json_record import JsonObject

_CHEST: JsonObject = {"region": "chest", "constrained": True, "phase": "approach", "at": 0.8}
_PROBE: JsonObject = {
    "start_s": 3.0,
    "direction": [0.0, 1.0, 0.0],
    "step_n": 4.0,
    "step_s": 0.1,
    "steps": 12,
    "body": "panda_hand",
}


def _index() -> BatteryIndex:
    probe = ProbeRamp(start_s=3.0, direction=(0.0, -2.0, 0.0))
    return BatteryIndex(
        battery="small",
        training=1,
        runs=(
            IndexEntry("nominal_100", "training", "nominal_100.training.mcap", 100),
            IndexEntry(
                "chest",
                "guarded",
                None,  # not kept: its signals only
                210,
                signals="chest.guarded.signals.npz",
                mismatch={"friction_scale": 1.0},
                human=_CHEST,
                probe=probe,
                live_alarm_s={"tank": 3.25, "robot_reflex": None},
            ),
        ),
        refused=(RefusedScenario("chest_descend", "inside the peg's stand"),),
        failed=(FailedRun("hand_lift.blind", "its worker died, and again on another"),),
    )


def test_an_index_reads_back_as_the_records_it_was_written_from(tmp_path: Path) -> None:
    index = _index()
    (tmp_path / INDEX_FILE).write_text(json.dumps(index.to_json()), encoding="utf-8")
    back = read_index(tmp_path)
    assert back == index
    guarded = back.runs[1]
    assert guarded.probe is not None
    assert guarded.probe.direction == (0.0, -1.0, 0.0)
    assert guarded.part.region == "chest"
    assert guarded.part.constrained
    assert back.runs[0].mcap_in(tmp_path) == tmp_path / "nominal_100.training.mcap"
    with pytest.raises(BatteryDirError, match=r"chest\.guarded kept no MCAP"):
        guarded.mcap_in(tmp_path)


def test_an_index_of_an_older_tool_may_lack_the_optional_keys() -> None:
    raw = {
        "battery": "b",
        "training": 1,
        "runs": [{"name": "n", "kind": "training", "mcap": "n.mcap", "seed": 1}],
    }
    (entry,) = BatteryIndex.from_json(raw).runs
    assert (entry.human, entry.probe, dict(entry.live_alarm_s)) == (None, None, {})


def _drop_key(key: str) -> Callable[[JsonObject], None]:
    def change(raw: JsonObject) -> None:
        runs = raw["runs"]
        assert isinstance(runs, list)
        entry = runs[1]
        assert isinstance(entry, dict)
        del entry[key]

    return change


def _set_entry(key: str, value: object) -> Callable[[JsonObject], None]:
    def change(raw: JsonObject) -> None:
        runs = raw["runs"]
        assert isinstance(runs, list)
        entry = runs[1]
        assert isinstance(entry, dict)
        entry[key] = json.loads(json.dumps(value))

    return change


@pytest.mark.parametrize(
    ("change", "named"),
    [
        (lambda raw: raw.pop("runs"), "index.json: no 'runs'"),
        (lambda raw: raw.update(training="one"), "'training': expected an integer"),
        (_drop_key("signals"), "runs[1]: neither an 'mcap' nor a 'signals' file"),
        (_set_entry("signals", 3), "runs[1]: 'signals': expected a non-empty string"),
        (_drop_key("human"), "runs[1]: a guarded run needs its 'human'"),
        (_set_entry("kind", "judged"), "runs[1]: 'kind': expected one of"),
        (_set_entry("probe", {"start_s": 1.0}), "runs[1]: 'probe': no 'direction'"),
        (
            _set_entry("probe", {**_PROBE, "steps": 0}),
            "runs[1]: 'probe': a probe needs start_s >= 0 and positive steps",
        ),
        (_set_entry("live_alarm_s", {"tank": "soon"}), "'live_alarm_s': 'tank': expected a number"),
        (lambda raw: raw.update(refused=[{"name": "x"}]), "refused[0]: no 'reason'"),
        (lambda raw: raw.update(failed=[{"reason": "x"}]), "failed[0]: no 'name'"),
    ],
)
def test_a_malformed_index_is_a_named_error(
    change: Callable[[JsonObject], object], named: str
) -> None:
    raw = _index().to_json()
    change(raw)
    with pytest.raises(BatteryIndexError, match=re.escape(named)):
        BatteryIndex.from_json(raw)


def test_a_directory_without_an_index_or_with_one_not_json_is_named(tmp_path: Path) -> None:
    with pytest.raises(BatteryDirError, match=r"no index\.json"):
        read_index(tmp_path)
    (tmp_path / INDEX_FILE).write_text("{", encoding="utf-8")
    with pytest.raises(BatteryIndexError, match="not JSON"):
        read_index(tmp_path)
