"""The typed messages mirror the .msg files, and CDR round-trips them exactly."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tankguard.protocol import codec, messages
from tankguard.protocol.errors import DecodeError

_PRIMITIVES = {"bool", "uint8", "uint32", "uint64", "int64", "float64", "string"}


def _msg_fields(typename: str) -> list[tuple[str, str]]:
    fields = []
    for line in codec.message_definition(typename).splitlines():
        words = line.split("#", 1)[0].split()
        if len(words) >= 2 and "=" not in words[1]:
            fields.append((words[1], words[0]))
    return fields


@pytest.mark.parametrize("cls", codec.MESSAGE_CLASSES, ids=lambda c: c.__name__)
def test_dataclass_fields_follow_the_msg_file(cls: type) -> None:
    msg = _msg_fields(codec.typename_of(cls))
    ours = [f.name for f in dataclasses.fields(cls)]
    assert ours == [name for name, _ in msg]
    for _, typ in msg:
        base = typ.split("[", 1)[0]
        assert base in _PRIMITIVES or f"{codec.PACKAGE}/msg/{base}" in {
            codec.typename_of(c) for c in codec.MESSAGE_CLASSES
        }


def test_errors_has_libfrankas_41_flags_in_order() -> None:
    assert len(messages.ERROR_NAMES) == 41
    assert messages.ERROR_NAMES[6:8] == ("joint_reflex", "cartesian_reflex")
    assert messages.ERROR_NAMES[31] == "communication_constraints_violation"
    assert messages.ERROR_NAMES[-1] == "base_acceleration_invalid_reading"


def test_robot_state_round_trips_bit_exactly() -> None:
    rng = np.random.default_rng(1)
    state = messages.RobotState(
        seq=123,
        time=456_000_000,
        q=rng.normal(size=7),
        dq=rng.normal(size=7),
        tau_ext_hat_filtered=rng.normal(size=7),
        o_f_ext_hat_k=rng.normal(size=6),
        joint_collision=np.array([0, 1, 0, 0, 0, 0, 0], dtype=float),
        current_errors=messages.Errors(joint_reflex=True),
        control_command_success_rate=0.97,
        robot_mode=messages.RobotMode.REFLEX,
    )
    back = codec.decode(codec.encode(state), messages.RobotState)
    assert isinstance(back, messages.RobotState)
    for f in dataclasses.fields(state):
        a, b = getattr(state, f.name), getattr(back, f.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b)
        else:
            assert a == b, f.name
    assert back.current_errors.active() == ("joint_reflex",)
    assert back.mode is messages.RobotMode.REFLEX


def test_schema_carries_the_dependency_after_a_separator() -> None:
    text = codec.schema_text("tankguard_msgs/msg/RobotState")
    head, dep = text.split("=" * 80 + "\n")
    assert "Errors current_errors" in head
    assert dep.startswith("MSG: tankguard_msgs/msg/Errors\n")


def test_wrong_type_is_a_decode_error() -> None:
    payload = codec.encode(messages.TorqueCommand(seq=1, tau_d=np.zeros(7)))
    with pytest.raises(DecodeError, match="RobotState"):
        codec.decode(payload, messages.RobotState)
    state = codec.encode(messages.RobotState())
    with pytest.raises(DecodeError, match="TorqueCommand"):
        codec.decode(state, messages.TorqueCommand)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=200))
def test_random_bytes_never_escape_as_anything_but_decode_error(payload: bytes) -> None:
    try:
        command = codec.decode(payload, messages.TorqueCommand)
    except DecodeError:
        return
    # The few byte strings that are valid CDR of this size decode to a well-formed command.
    assert command.tau_d.shape == (7,)
