# mypy: disallow-any-explicit=False
"""MuJoCo's bindings, the one place that imports them: they ship no type stubs.

The rest of sim_robot imports ``mujoco`` from here and names MuJoCo's objects by the aliases
below, so that what is untyped is said once, here, rather than by an ``Any`` or a
``type: ignore`` in every module that touches the plant.
"""

from __future__ import annotations

from typing import Any, TypeAlias

import mujoco  # type: ignore[import-untyped]

__all__ = ["MjData", "MjModel", "MjSpec", "MjsBody", "MjsGeom", "MjvScene", "mujoco"]

MjModel: TypeAlias = Any
"""A compiled mujoco.MjModel."""
MjData: TypeAlias = Any
"""A mujoco.MjData: one simulation state of an MjModel."""
MjSpec: TypeAlias = Any
"""An uncompiled mujoco.MjSpec."""
MjsBody: TypeAlias = Any
"""A body of an MjSpec (mujoco.MjsBody)."""
MjsGeom: TypeAlias = Any
"""A geom of an MjSpec (mujoco.MjsGeom)."""
MjvScene: TypeAlias = Any
"""A mujoco.MjvScene: the geoms a renderer draws."""
