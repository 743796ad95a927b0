"""Where the Panda's robot description lives: example-robot-data's franka_description URDF.

Both sides build their own model from this one file (MuJoCo on the robot side, pinocchio on the
controller side), so they agree on kinematics and inertias as the real robot and libfranka do.
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path, PurePosixPath
from typing import Final

from tankguard.protocol.errors import ProtocolError

__all__ = ["DescriptionNotFoundError", "panda_description_dir", "panda_urdf_path"]

_URDF_IN_DISTRIBUTION: Final = PurePosixPath(
    "cmeel.prefix/share/example-robot-data/robots/panda_description/urdf/panda.urdf"
)


class DescriptionNotFoundError(ProtocolError):
    """example-robot-data is missing or does not ship the Panda URDF."""


def panda_urdf_path() -> Path:
    """The installed panda.urdf (with the hand) of example-robot-data."""
    try:
        distribution = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:
        raise DescriptionNotFoundError(
            "example-robot-data is not installed; `pip install example-robot-data`"
        ) from exc
    path = Path(str(distribution.locate_file(_URDF_IN_DISTRIBUTION)))
    if not path.is_file():
        raise DescriptionNotFoundError(f"example-robot-data has no {_URDF_IN_DISTRIBUTION}")
    return path


def panda_description_dir() -> Path:
    """franka_description's root (its meshes/ sit beside urdf/)."""
    return panda_urdf_path().parent.parent
