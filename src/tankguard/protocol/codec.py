"""CDR encoding of tankguard_msgs through one rosbags typestore, built once at import.

The typed dataclasses of ``messages`` are registered as the typestore's classes, so decoding
builds them directly and encoding reads their attributes: no conversion step in the 1 kHz loop.
"""

from __future__ import annotations

import struct
from functools import cache
from importlib import resources
from typing import Final, TypeVar

import numpy as np
import numpy.typing as npt
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.msg import get_types_from_msg
from rosbags.typesys.store import Typestore

from tankguard.protocol import messages
from tankguard.protocol.errors import DecodeError
from tankguard.protocol.fixed_cdr import FixedCodec, build_fixed_codec

__all__ = [
    "MESSAGE_CLASSES",
    "PACKAGE",
    "decode",
    "decode_records",
    "encode",
    "message_definition",
    "record_dtype",
    "schema_text",
    "typename_of",
]

PACKAGE: Final = "tankguard_msgs"

# Dependencies before the messages that use them.
MESSAGE_CLASSES: Final[tuple[type, ...]] = (
    messages.Errors,
    messages.RobotState,
    messages.TorqueCommand,
    messages.CollisionBehavior,
    messages.ServiceReply,
    messages.LeaseRequest,
    messages.LeaseReply,
    messages.SimGroundTruth,
    messages.CommandError,
    messages.GripperState,
    messages.GripperMove,
    messages.GripperGrasp,
    messages.SimWorldTruth,
    messages.SimHumanTruth,
    messages.TankState,
    messages.SafetyEvent,
    messages.Bundle,
)

M = TypeVar("M")


def typename_of(cls: type) -> str:
    """The ROS 2 type name of a message class, e.g. 'tankguard_msgs/msg/RobotState'."""
    name: str = cls.__msgtype__  # type: ignore[attr-defined]
    return name


def message_definition(typename: str) -> str:
    """The .msg text of one type, as shipped in the package."""
    short = typename.rsplit("/", 1)[-1]
    root = resources.files("tankguard.protocol") / "msg" / PACKAGE / "msg"
    return (root / f"{short}.msg").read_text(encoding="utf-8")


def _dependencies(typename: str) -> list[str]:
    """Types used by typename's fields, depth first, each once."""
    order: list[str] = []
    for line in message_definition(typename).splitlines():
        words = line.split("#", 1)[0].split()
        if len(words) < 2 or "=" in words[1]:
            continue
        base = words[0].split("[", 1)[0]
        if base[:1].isupper() and "/" not in base:
            dep = f"{PACKAGE}/msg/{base}"
            for sub in [*_dependencies(dep), dep]:
                if sub not in order:
                    order.append(sub)
    return order


@cache
def schema_text(typename: str) -> str:
    """The ros2msg schema of an MCAP channel: the type's text, then each dependency's."""
    parts = [message_definition(typename)]
    for dep in _dependencies(typename):
        parts.append("=" * 80 + f"\nMSG: {dep}\n" + message_definition(dep))
    return "\n".join(parts)


def _build_typestore() -> Typestore:
    store = get_typestore(Stores.EMPTY)
    for cls in MESSAGE_CLASSES:
        name = typename_of(cls)
        store.register(get_types_from_msg(message_definition(name), name))
        store.types[name] = cls
    return store


_TYPESTORE: Final = _build_typestore()

# Types without strings or sequences skip rosbags' per-field code; bytes and decoded values are
# the same (tests/protocol/test_fast_codec.py holds the two paths against each other).
_FIXED: Final[dict[type, FixedCodec]] = {
    cls: codec
    for cls in MESSAGE_CLASSES
    if (codec := build_fixed_codec(_TYPESTORE, typename_of(cls))) is not None
}


def encode(message: object) -> bytes:
    """The CDR bytes (little endian, with encapsulation header) of a message dataclass."""
    fixed = _FIXED.get(type(message))
    if fixed is not None:
        try:
            data = fixed.encode(message)
        except Exception:  # the value does not fit; rosbags below raises its own error
            data = None
        if data is not None:
            return data
    return bytes(_TYPESTORE.serialize_cdr(message, message.__msgtype__))  # type: ignore[attr-defined]


def decode(payload: bytes | memoryview, cls: type[M]) -> M:
    """Decode CDR bytes as cls; raises DecodeError naming the type on any malformed payload.

    Arrays are read-only views of a bytes payload (writable views of a writable memoryview),
    as rosbags gives them.
    """
    fixed = _FIXED.get(cls)
    if fixed is not None and fixed.accepts(payload):
        # Any bytes of the right size are a valid message; the copy that drops the header
        # keeps the arrays 8-byte aligned, as rosbags' do.
        return fixed.decode(payload[4:])  # type: ignore[return-value]
    name = typename_of(cls)
    try:
        message = _TYPESTORE.deserialize_cdr(payload, name)
    except (SerdeError, struct.error, ValueError, IndexError, UnicodeDecodeError) as exc:
        raise DecodeError(f"payload of {len(payload)} bytes is not a {name}: {exc}") from exc
    if not isinstance(message, cls):
        raise DecodeError(f"payload decoded as {type(message).__name__}, expected {name}")
    return message


def record_dtype(cls: type) -> np.dtype[np.void] | None:
    """The numpy record of cls's payload (header included), or None if its layout is not fixed
    (strings, sequences): fields by name, nested messages' by dotted path."""
    fixed = _FIXED.get(cls)
    return None if fixed is None else fixed.dtype


def decode_records(rows: npt.NDArray[np.uint8], cls: type) -> npt.NDArray[np.void]:
    """Payloads of cls, one a row of a (n, size) byte array, as n records (see record_dtype).

    Raises DecodeError if cls has no fixed layout, the rows are not its size, or a row is not
    little-endian CDR.
    """
    fixed = _FIXED.get(cls)
    name = typename_of(cls)
    if fixed is None:
        raise DecodeError(f"{name} has no fixed layout: decode its payloads one by one")
    if rows.ndim != 2 or rows.shape[1] != fixed.size:
        raise DecodeError(f"rows of shape {rows.shape} are not {fixed.size}-byte {name} payloads")
    if len(rows) and not (np.all(rows[:, 0] == 0) and np.all(rows[:, 1] == 1)):
        raise DecodeError(f"a {name} payload is not little-endian CDR")
    records: npt.NDArray[np.void] = np.ascontiguousarray(rows).view(fixed.dtype)[:, 0]
    return records
