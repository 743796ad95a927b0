"""Tables as a log reads them: the title and the note whole, the rows at full width."""

from __future__ import annotations

import pytest
from rich.table import Table

from tankguard.cli.output import LOG_WIDTH, print_table

NOTE = (
    "peak force on the chest (its spring, K x): 26.9 N blind, 8.4 N guarded (ISO/TS 15066 "
    "limit 140 N); on the contact 30.3 and 10.1 N"
)


def _table() -> Table:
    table = Table()
    table.add_column("detector")
    table.add_column("alarm after contact", justify="right")
    table.add_row("builtin_libfranka_examples", "before contact (false alarm)")
    return table


def test_a_table_printed_to_a_log_keeps_its_lines_whole(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("COLUMNS", raising=False)
    print_table(_table(), title="detectors on the chest_approach collision", note=NOTE)
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "detectors on the chest_approach collision"
    assert lines[-1] == NOTE
    row = next(line for line in lines if "builtin_libfranka_examples" in line)
    assert "before contact (false alarm)" in row
    assert max(len(line) for line in lines[1:-1]) <= LOG_WIDTH


def test_columns_still_sizes_a_table(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLUMNS", "40")
    print_table(_table(), title="t")
    lines = capsys.readouterr().out.splitlines()
    assert max(len(line) for line in lines) <= 40
