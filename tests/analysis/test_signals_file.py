"""A run's detector signals saved compactly read back as they were; a damaged file is named."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tankguard.analysis.battery.body_trace import BodyTrace
from tankguard.analysis.battery.detector_study import DETECTOR_NAMES, RunSignals
from tankguard.analysis.battery.signals_file import SignalsFileError, load_signals, save_signals


def signals(onset_ns: int | None) -> RunSignals:
    rng = np.random.default_rng(4)
    ticks = 50
    return RunSignals(
        path="run.blind.mcap",
        time_ns=np.arange(ticks, dtype=np.int64) * 1_000_000 + 7,
        signals={name: rng.standard_normal((ticks, 7)) for name in DETECTOR_NAMES},
        tcp_position=rng.standard_normal((ticks, 3)),
        fci_collision=rng.random(ticks) < 0.3,
        onset_ns=onset_ns,
        body=BodyTrace(
            time_ns=np.arange(20, dtype=np.int64) * 1_000_000 + 3_000_007,
            contact_force=rng.random(20),
            compression=rng.random(20) * 1e-3,
            energy=rng.random(20),
        ),
        compliant_ns=None,
        detected_ns=12_000_007,
    )


@pytest.mark.parametrize("onset_ns", [None, 10_000_007])
def test_signals_read_back_as_they_were_saved(tmp_path: Path, onset_ns: int | None) -> None:
    saved = signals(onset_ns)
    save_signals(saved, tmp_path / "run.signals.npz")
    back = load_signals(tmp_path / "run.signals.npz")
    assert back.path == saved.path
    assert (back.onset_ns, back.compliant_ns, back.detected_ns) == (onset_ns, None, 12_000_007)
    np.testing.assert_array_equal(back.time_ns, saved.time_ns)
    assert back.time_ns.dtype == np.int64
    np.testing.assert_array_equal(back.fci_collision, saved.fci_collision)
    assert back.fci_collision.dtype == np.bool_
    for name in DETECTOR_NAMES:
        np.testing.assert_array_equal(back.signals[name], saved.signals[name])
    for field in ("time_ns", "contact_force", "compression", "energy"):
        np.testing.assert_array_equal(getattr(back.body, field), getattr(saved.body, field))
    assert back.body.time_ns.dtype == np.int64


def test_a_truncated_or_missing_signals_file_is_named(tmp_path: Path) -> None:
    path = tmp_path / "run.signals.npz"
    save_signals(signals(None), path)
    path.write_bytes(path.read_bytes()[:200])
    with pytest.raises(SignalsFileError, match="not a readable signals file"):
        load_signals(path)
    with pytest.raises(SignalsFileError, match="no signals file"):
        load_signals(tmp_path / "none.signals.npz")
