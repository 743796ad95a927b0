"""A run's detector signals as a compact file: what the comparison reads, without the MCAP.

A 30 s run's MCAP is ~26 MB; the signals the comparison reads (every detector's channels a
tick, the TCP, the robot's flags, the body part's truth) are a few MB compressed, so a battery
of hundreds keeps them for every run and its full recordings only where they tell something
(workflows.battery's keep policy). The file is the plans' and budgets' format (control.npz_file):
named arrays and one JSON metadata entry, with a format version.
"""

from __future__ import annotations

from pathlib import Path
from typing import Final

import numpy as np

from tankguard.analysis.battery.body_trace import BodyTrace
from tankguard.analysis.battery.detector_study import DETECTOR_NAMES, RunSignals
from tankguard.analysis.errors import AnalysisError
from tankguard.control.npz_file import load_npz, save_npz
from tankguard.protocol.robot import Vector

__all__ = ["SIGNALS_SUFFIX", "SignalsFileError", "load_signals", "save_signals"]

SIGNALS_SUFFIX: Final = ".signals.npz"
# 2: the body part's truth as its own ticks with the spring's compression (1 had no compression).
_VERSION: Final = 2
_ARRAYS: Final = (
    "time_ns",
    *(f"signal_{name}" for name in DETECTOR_NAMES),
    "tcp_position",
    "fci_collision",
    "body_time_ns",
    "body_contact_force",
    "body_compression",
    "body_energy",
)


class SignalsFileError(AnalysisError):
    """A signals file that cannot be read (missing, truncated, another kind or format)."""


def save_signals(run: RunSignals, path: Path) -> None:
    """Write run's signals to path (atomically)."""
    arrays: dict[str, Vector] = {
        "time_ns": run.time_ns.astype(np.float64),
        **{f"signal_{name}": run.signals[name] for name in DETECTOR_NAMES},
        "tcp_position": run.tcp_position,
        "fci_collision": run.fci_collision.astype(np.float64),
        "body_time_ns": run.body.time_ns.astype(np.float64),
        "body_contact_force": run.body.contact_force,
        "body_compression": run.body.compression,
        "body_energy": run.body.energy,
    }
    metadata = {
        "recording": run.path,
        "onset_ns": run.onset_ns,
        "compliant_ns": run.compliant_ns,
        "detected_ns": run.detected_ns,
    }
    save_npz(path, arrays, metadata, _VERSION)


def _time(metadata: dict[str, object], key: str, path: Path) -> int | None:
    value = metadata.get(key)
    if value is not None and (isinstance(value, bool) or not isinstance(value, int)):
        raise SignalsFileError(f"{path}: {key} must be an integer or null, got {value!r}")
    return value


def load_signals(path: Path) -> RunSignals:
    """The signals saved at path; SignalsFileError naming what is wrong."""
    arrays, metadata = load_npz(
        path,
        _ARRAYS,
        kind="signals",
        version=_VERSION,
        unreadable=SignalsFileError,
        mismatch=SignalsFileError,
        remedy="compare the battery's MCAPs, or run it again",
    )
    recording = metadata.get("recording")
    return RunSignals(
        path=recording if isinstance(recording, str) else str(path),
        # load_npz reads floats: times and flags are exact in them (ns < 2^53).
        time_ns=arrays["time_ns"].astype(np.int64),
        signals={name: arrays[f"signal_{name}"] for name in DETECTOR_NAMES},
        tcp_position=arrays["tcp_position"],
        fci_collision=arrays["fci_collision"].astype(np.bool_),
        onset_ns=_time(metadata, "onset_ns", path),
        body=BodyTrace(
            time_ns=arrays["body_time_ns"].astype(np.int64),
            contact_force=arrays["body_contact_force"],
            compression=arrays["body_compression"],
            energy=arrays["body_energy"],
        ),
        compliant_ns=_time(metadata, "compliant_ns", path),
        detected_ns=_time(metadata, "detected_ns", path),
    )
