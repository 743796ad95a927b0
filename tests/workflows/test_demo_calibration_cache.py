"""The demo's cached thresholds are used only when they hold every tuned source: an entry an
older tankguard wrote (without a source added since) or a damaged one is made again, not a
KeyError in the middle of the demo."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from tankguard.analysis.battery.detector_table import TUNED_SOURCES
from tankguard.workflows.demo_human import cached_thresholds


def test_a_complete_entry_is_read_back(tmp_path: Path) -> None:
    path = tmp_path / "thresholds.json"
    path.write_text(json.dumps({source: [1.0, 2.0] for source in TUNED_SOURCES}))
    tuned = cached_thresholds(path)
    assert tuned is not None
    assert set(tuned) == set(TUNED_SOURCES)
    np.testing.assert_array_equal(tuned["observer"], [1.0, 2.0])


def test_an_older_or_damaged_entry_is_made_again(tmp_path: Path) -> None:
    path = tmp_path / "thresholds.json"
    assert cached_thresholds(path) is None  # none yet
    path.write_text(json.dumps({"builtin": [1.0], "observer": [1.0]}))  # before still_observer
    assert cached_thresholds(path) is None
    path.write_text('{"builtin": [1.0')  # cut short
    assert cached_thresholds(path) is None
    path.write_text(json.dumps({source: ["high"] for source in TUNED_SOURCES}))
    assert cached_thresholds(path) is None
