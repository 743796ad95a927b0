"""The robot-server's queries, both ends: every one is answered with a ServiceReply, but the
claim, answered with a LeaseReply."""

from __future__ import annotations

from typing import TypeVar

import zenoh

from tankguard.protocol.codec import decode, encode
from tankguard.protocol.errors import DecodeError
from tankguard.protocol.messages import LeaseReply, ServiceReply
from tankguard.protocol.transport import encoding_for

__all__ = [
    "answer",
    "attachment_bytes",
    "read_answer",
    "read_reply",
    "reply",
    "reply_error",
    "request_bytes",
]

# What a robot's query is answered with: each has success and error first.
A = TypeVar("A", ServiceReply, LeaseReply)


def reply_error(exc: BaseException) -> str:
    """An error as a reply carries it: its class name, then what it says."""
    return f"{type(exc).__name__}: {exc}"


def request_bytes(query: zenoh.Query) -> bytes:
    """A query's payload (empty when it has none)."""
    return query.payload.to_bytes() if query.payload is not None else b""


def attachment_bytes(message: zenoh.Query | zenoh.Sample) -> bytes | None:
    """A query's or a sample's attachment (a lease), None when it has none."""
    attachment = message.attachment
    return attachment.to_bytes() if attachment is not None else None


def reply(query: zenoh.Query, message: object) -> None:
    """Answer a query with a message of ours."""
    query.reply(query.key_expr, encode(message), encoding=encoding_for(type(message)))


def answer(query: zenoh.Query, success: bool, error: str = "") -> None:
    """Answer a query with a ServiceReply."""
    reply(query, ServiceReply(success=success, error=error))


def read_reply(reply: zenoh.Reply, cls: type[A]) -> A:
    """The answer of type cls in a reply; a failed query or a malformed answer is a failure."""
    if reply.ok is None:
        return cls(False, f"the query failed: {reply.err}")
    try:
        return decode(reply.ok.payload.to_bytes(), cls)
    except DecodeError as exc:
        return cls(False, reply_error(exc))


def read_answer(reply: zenoh.Reply) -> ServiceReply:
    """The ServiceReply in a reply; a failed query or a malformed answer is a failure."""
    return read_reply(reply, ServiceReply)
