"""The fixed-layout CDR path gives exactly rosbags' bytes and rosbags' decoded values."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rosbags.interfaces import Nodetype

from tankguard.protocol import codec, messages
from tankguard.protocol.errors import DecodeError

_STORE = codec._TYPESTORE
_FIXED_CLASSES = [cls for cls in codec.MESSAGE_CLASSES if cls in codec._FIXED]

_INTS = {
    "uint8": (0, 2**8 - 1),
    "uint32": (0, 2**32 - 1),
    "uint64": (0, 2**64 - 1),
    "int64": (-(2**63), 2**63 - 1),
}


def _bounded_int(typ: str) -> st.SearchStrategy[int]:
    lo, hi = _INTS[typ]
    return st.one_of(st.sampled_from([lo, hi, lo + 1, hi - 1]), st.integers(lo, hi))


_FLOATS = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
    [-0.0, 0.0, float("inf"), float("-inf"), float("nan")]
)


def _value(desc: Any) -> st.SearchStrategy[Any]:
    kind, arg = desc
    if kind == Nodetype.NAME:
        return _message(arg)
    if kind == Nodetype.ARRAY:
        (_, (typ, _)), count = arg
        assert typ == "float64"
        return st.lists(_FLOATS, min_size=count, max_size=count).map(
            lambda xs: np.array(xs, dtype=np.float64)
        )
    typ = arg[0]
    if typ == "bool":
        return st.booleans()
    if typ == "float64":
        return _FLOATS
    return _bounded_int(typ)


def _message(typename: str) -> st.SearchStrategy[Any]:
    fields = _STORE.fielddefs[typename][1]
    cls = _STORE.get_msgdef(typename).cls
    return st.tuples(*(_value(desc) for _, desc in fields)).map(lambda values: cls(*values))


def _assert_same(ours: object, theirs: object) -> None:
    assert type(ours) is type(theirs)
    for f in dataclasses.fields(theirs):  # type: ignore[arg-type]
        a, b = getattr(ours, f.name), getattr(theirs, f.name)
        assert type(a) is type(b), f.name
        if isinstance(b, np.ndarray):
            assert a.dtype == b.dtype, f.name
            assert a.shape == b.shape, f.name
            assert a.flags.writeable == b.flags.writeable, f.name
            assert a.tobytes() == b.tobytes(), f.name  # bit-exact, nan and -0.0 included
        elif dataclasses.is_dataclass(b):
            _assert_same(a, b)
        elif isinstance(b, float):
            assert np.float64(a).tobytes() == np.float64(b).tobytes(), f.name
        else:
            assert a == b, f.name


def test_every_type_without_strings_or_sequences_has_a_fast_path() -> None:
    assert set(_FIXED_CLASSES) == set(codec.MESSAGE_CLASSES) - {
        messages.Bundle,
        messages.CommandError,
        messages.LeaseReply,
        messages.LeaseRequest,
        messages.SafetyEvent,
        messages.ServiceReply,
    }


@pytest.mark.parametrize("cls", _FIXED_CLASSES, ids=lambda c: c.__name__)
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_bytes_and_values_match_rosbags(cls: type, data: st.DataObject) -> None:
    name = codec.typename_of(cls)
    message = data.draw(_message(name))
    reference = bytes(_STORE.serialize_cdr(message, name))
    assert codec.encode(message) == reference
    _assert_same(codec.decode(reference, cls), _STORE.deserialize_cdr(reference, name))
    view = memoryview(reference)
    _assert_same(codec.decode(view, cls), _STORE.deserialize_cdr(view, name))


@pytest.mark.parametrize("cls", _FIXED_CLASSES, ids=lambda c: c.__name__)
def test_wrong_sizes_are_decode_errors_and_cdr_end_padding_is_not(cls: type) -> None:
    name = codec.typename_of(cls)
    payload = codec.encode(_STORE.get_msgdef(name).cls(**_defaults(name)))
    for bad in (payload[:-1], payload[:4], payload + bytes(4), payload + bytes(50)):
        with pytest.raises(DecodeError, match=name.rsplit("/", 1)[-1]):
            codec.decode(bad, cls)
    # Up to 3 trailing bytes are CDR end padding that rosbags accepts too.
    for extra in (1, 2, 3):
        padded = payload + bytes(extra)
        _assert_same(codec.decode(padded, cls), _STORE.deserialize_cdr(padded, name))


def test_bad_header_is_a_decode_error_and_big_endian_still_decodes() -> None:
    state = messages.RobotState(
        seq=7, time=-3, q=np.arange(7.0), current_errors=messages.Errors(True)
    )
    with pytest.raises(DecodeError, match="RobotState"):
        codec.decode(b"\x01\x01\x00\x00" + codec.encode(state)[4:], messages.RobotState)
    big = bytes(
        _STORE.serialize_cdr(state, codec.typename_of(messages.RobotState), little_endian=False)
    )
    _assert_same(
        codec.decode(big, messages.RobotState),
        _STORE.deserialize_cdr(big, codec.typename_of(messages.RobotState)),
    )
    assert codec.decode(big, messages.RobotState).seq == 7


@pytest.mark.parametrize(
    "bad",
    [np.zeros(6), np.zeros(7, dtype=np.float32), np.zeros((7, 1)), np.zeros(14)[::2], [0.0] * 7],
    ids=["short", "float32", "column", "strided", "list"],
)
def test_arrays_that_rosbags_refuses_are_refused_alike(bad: Any) -> None:
    command = messages.TorqueCommand(seq=1, tau_d=bad)
    with pytest.raises(Exception) as ours:  # noqa: PT011 - whatever rosbags raises
        codec.encode(command)
    with pytest.raises(type(ours.value)):
        _STORE.serialize_cdr(command, codec.typename_of(messages.TorqueCommand))


def test_out_of_range_integers_are_refused_alike() -> None:
    command = messages.TorqueCommand(seq=2**64, tau_d=np.zeros(7))
    with pytest.raises(Exception) as ours:  # noqa: PT011 - whatever rosbags raises
        codec.encode(command)
    with pytest.raises(type(ours.value)):
        _STORE.serialize_cdr(command, codec.typename_of(messages.TorqueCommand))


def _defaults(typename: str) -> dict[str, Any]:
    """Zero values for every field of typename."""
    out: dict[str, Any] = {}
    for name, (kind, arg) in _STORE.fielddefs[typename][1]:
        if kind == Nodetype.NAME:
            out[name] = _STORE.get_msgdef(arg).cls(**_defaults(arg))
        elif kind == Nodetype.ARRAY:
            out[name] = np.zeros(arg[1])
        else:
            out[name] = {"bool": False, "float64": 0.0}.get(arg[0], 0)
    return out
