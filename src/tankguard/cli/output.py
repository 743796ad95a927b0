"""What the command line prints: figures as one JSON object or as aligned lines, and tables.

A table goes to a terminal at the terminal's width (or $COLUMNS); to a log or a pipe at
LOG_WIDTH columns, with its title and its note as plain lines of their own, so that neither is
folded to the table's width (rich folds a caption to the table: 44 columns for the demo's
detector table).
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Mapping
from typing import TYPE_CHECKING, Final

if TYPE_CHECKING:
    from rich.table import Table

__all__ = ["LOG_WIDTH", "print_figures", "print_table"]

LOG_WIDTH: Final = 160  # [columns] a table printed to a file: the widest of ours fits


def print_figures(figures: Mapping[str, object], as_json: bool = False) -> None:
    """One JSON object, or one aligned `name: value` line each."""
    if as_json:
        print(json.dumps(figures))
        return
    width = max(map(len, figures), default=0)
    for key, value in figures.items():
        print(f"  {key:>{width}}: {value}")


def print_table(table: Table, *, title: str, note: str = "") -> None:
    """title, the table, then note (if any), each line as wide as it needs."""
    from rich.console import Console  # noqa: PLC0415 - rich only where a table is printed

    sized = sys.stdout.isatty() or "COLUMNS" in os.environ
    console = Console(width=None if sized else LOG_WIDTH)
    print(title, flush=True)
    console.print(table)
    if note:
        print(note, flush=True)
