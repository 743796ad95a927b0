"""libfranka's RobotState as ours: the mapping on a stand-in, its names held to pylibfranka's."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pylibfranka
import pytest

from tankguard.backends.fci.state import (
    ERRORS_FIELDS,
    FRANKA_ATTRIBUTES,
    FRANKA_FIELDS,
    SCALAR_FIELDS,
    robot_state_from_franka,
)
from tankguard.protocol.messages import ERROR_NAMES, RobotMode


def _stand_in() -> SimpleNamespace:
    """An object with libfranka's attribute names, each vector filled with its own numbers."""
    rng = np.random.default_rng(3)
    sizes = {"O_T_EE": 16, "O_T_EE_d": 16, "F_T_EE": 16, "EE_T_K": 16}
    sizes |= {"O_F_ext_hat_K": 6, "K_F_ext_hat_K": 6, "cartesian_contact": 6}
    sizes |= {"cartesian_collision": 6}
    values: dict[str, object] = {
        name: rng.normal(size=sizes.get(name, 7)).tolist() for name in FRANKA_FIELDS.values()
    }
    values |= {name: float(rng.normal()) for name in SCALAR_FIELDS}
    current = SimpleNamespace(**dict.fromkeys(ERROR_NAMES, False))
    current.joint_reflex = True
    values["current_errors"] = current
    values["last_motion_errors"] = SimpleNamespace(**dict.fromkeys(ERROR_NAMES, True))
    values["time"] = SimpleNamespace(to_sec=lambda: 12.345)
    values["robot_mode"] = SimpleNamespace(value=4)
    return SimpleNamespace(**values)


def test_every_field_is_copied_under_its_lower_case_name() -> None:
    franka = _stand_in()
    state = robot_state_from_franka(franka, seq=7)
    for ours, theirs in FRANKA_FIELDS.items():
        np.testing.assert_array_equal(getattr(state, ours), getattr(franka, theirs))
    for name in SCALAR_FIELDS:
        assert getattr(state, name) == getattr(franka, name)
    assert state.seq == 7
    assert state.time == 12_345_000_000  # the robot's own clock
    assert state.mode is RobotMode.REFLEX
    assert state.current_errors.active() == ("joint_reflex",)
    assert state.last_motion_errors.active() == ERROR_NAMES


def test_the_mapping_reads_only_attributes_pylibfranka_has() -> None:
    missing = [name for name in FRANKA_ATTRIBUTES if not hasattr(pylibfranka.RobotState, name)]
    assert missing == []
    assert set(ERRORS_FIELDS) <= set(FRANKA_ATTRIBUTES)


def test_every_error_flag_is_one_of_libfrankas() -> None:
    missing = [name for name in ERROR_NAMES if not hasattr(pylibfranka.Errors, name)]
    assert missing == []


@pytest.mark.parametrize("name", sorted(pylibfranka.RobotMode.__members__))
def test_libfrankas_robot_modes_count_as_ours(name: str) -> None:
    ours = "".join(f"_{c}" if c.isupper() else c for c in name).lstrip("_").upper()
    assert RobotMode[ours].value == pylibfranka.RobotMode.__members__[name].value
