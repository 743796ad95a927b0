"""The human body part in the live view's scene: where the pad is, the force's arrow along the
force, and a part not yet in the scene taken out of it."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tankguard.protocol.messages import SimHumanTruth
from tankguard.services.human_scene import ENTITY_ID, arrow_rotation, human_scene


def _truth(
    position: tuple[float, float, float],
    force: tuple[float, float, float],
    *,
    present: bool = True,
) -> SimHumanTruth:
    return SimHumanTruth(
        seq=4000,
        time=4_000_000_000,
        present=present,
        position=np.array(position),
        radius=0.05,
        in_contact=bool(np.any(force)),
        onset_time=3_877_000_000 if np.any(force) else -1,
        contact_force=np.array(force),
        compression=0.001,
        energy_transferred=0.01,
    )


@given(st.tuples(*[st.floats(-1.0, 1.0)] * 3).filter(lambda v: np.linalg.norm(v) > 1e-3))
def test_the_arrow_points_along_the_force(vector: tuple[float, float, float]) -> None:
    direction = np.array(vector) / np.linalg.norm(vector)
    x, y, z, w = arrow_rotation(direction)
    rotation = pin.Quaternion(w, x, y, z).toRotationMatrix()
    np.testing.assert_allclose(rotation @ [1.0, 0.0, 0.0], direction, atol=1e-9)


@pytest.mark.parametrize("direction", [(1.0, 0.0, 0.0), (-1.0, 0.0, 0.0)])
def test_the_arrow_along_the_x_axis_either_way(direction: tuple[float, float, float]) -> None:
    x, y, z, w = arrow_rotation(np.array(direction))
    rotation = pin.Quaternion(w, x, y, z).toRotationMatrix()
    np.testing.assert_allclose(rotation @ [1.0, 0.0, 0.0], direction, atol=1e-12)


def test_a_touched_part_shows_its_force_and_a_parked_one_is_taken_out() -> None:
    # foxglove's messages are opaque in Python: their protobuf carries the strings as they are
    touched = human_scene(_truth((0.55, 0.0, 0.45), (-12.34, 0.0, 0.0)), "world").encode()
    assert ENTITY_ID.encode() in touched
    assert b"world" in touched
    assert b"12.3 N" in touched
    untouched = human_scene(_truth((0.55, 0.0, 0.45), (0.0, 0.0, 0.0)), "world").encode()
    assert ENTITY_ID.encode() in untouched
    assert b" N" not in untouched  # no force: no arrow, no label
    assert len(untouched) < len(touched)
    parked = human_scene(
        _truth((0.0, 0.0, -10.0), (0.0, 0.0, 0.0), present=False), "world"
    ).encode()
    assert ENTITY_ID.encode() in parked
    assert b"world" not in parked  # a deletion by id, no entity
