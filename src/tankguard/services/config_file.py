"""Service configuration from TOML: one file, one table per service, unknown keys refused."""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from tankguard.services.errors import ServiceConfigError

__all__ = ["load_table", "reject_unknown"]


def load_table(path: Path | None, table: str) -> dict[str, Any]:
    """The [table] of a TOML file as a dict; {} when there is no file or no such table."""
    if path is None:
        return {}
    try:
        document = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ServiceConfigError(f"cannot read config file {path}: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ServiceConfigError(f"config file {path} is not valid TOML: {exc}") from exc
    section = document.get(table, {})
    if not isinstance(section, dict):
        raise ServiceConfigError(f"{path}: [{table}] must be a table, got {type(section).__name__}")
    return section


def reject_unknown(mapping: Mapping[str, Any], valid: set[str], where: str) -> None:
    """Refuse keys that are not configuration fields, naming the valid ones."""
    unknown = sorted(set(mapping) - valid)
    if unknown:
        raise ServiceConfigError(
            f"[{where}] has unknown key(s) {unknown}: valid keys are {sorted(valid)}"
        )
