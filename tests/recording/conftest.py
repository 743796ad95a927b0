"""Fixtures of the recording tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from .helpers import Recording, write_run


@pytest.fixture
def recording(tmp_path: Path) -> Recording:
    """400 ticks (0.4 s at 1 kHz) of state + command: 8 chunks at the default 50 ms interval."""
    path = tmp_path / "run.mcap"
    ticks = 400
    return Recording(path, ticks, write_run(path, ticks))
