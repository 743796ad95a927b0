"""The file format of plans and energy budgets: named float arrays plus one JSON metadata entry
in a numpy .npz, written atomically, read back with its format version checked.

Each kind of file names its own errors: a file that cannot be read (missing, truncated, not of
the kind) raises its unreadable error, one of another format version its mismatch error.
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Final

import numpy as np

from tankguard.protocol.errors import TankguardError
from tankguard.protocol.robot import Vector

__all__ = ["load_npz", "save_npz"]

_METADATA: Final = "metadata_json"


def save_npz(
    path: Path, arrays: Mapping[str, Vector], metadata: Mapping[str, object], version: int
) -> None:
    """Write the arrays and the metadata (with format_version) to path, atomically: a reader
    sees the old file or the new one."""
    content: dict[str, Vector] = dict(arrays)
    content[_METADATA] = np.array(json.dumps({"format_version": version, **metadata}))
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(path.name + ".partial")
    with partial.open("wb") as stream:
        # numpy's stub types **kwds as if a key could be allow_pickle; ours are array names.
        np.savez_compressed(stream, **content)  # type: ignore[arg-type]
    partial.replace(path)


def load_npz(
    path: Path,
    names: Sequence[str],
    *,
    kind: str,
    version: int,
    unreadable: type[TankguardError],
    mismatch: type[TankguardError],
    remedy: str,
    optional: Sequence[str] = (),
) -> tuple[dict[str, Vector], dict[str, object]]:
    """(arrays, metadata) of a file of this kind; kind names it in the errors ("plan") and
    remedy says what to do about another version ("plan the task again"). The optional arrays
    are in arrays when the file has them."""
    try:
        with np.load(path, allow_pickle=False) as archive:
            missing = [name for name in (*names, _METADATA) if name not in archive.files]
            if missing:
                raise unreadable(f"{path} is not a tankguard {kind}: it lacks {missing}")
            present = [*names, *(name for name in optional if name in archive.files)]
            arrays = {name: np.array(archive[name], dtype=np.float64) for name in present}
            metadata = json.loads(str(archive[_METADATA]))
    except FileNotFoundError:
        raise unreadable(f"no {kind} file at {path}") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
        raise unreadable(f"{path} is not a readable {kind} file ({exc})") from None
    found = metadata.get("format_version") if isinstance(metadata, dict) else None
    if found != version:
        raise mismatch(
            f"{path} has {kind} format {found!r}; this tankguard reads format {version}: {remedy}"
        )
    return arrays, metadata
