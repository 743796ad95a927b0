"""A Foxglove client's connection for the view's tests (the websockets package, Foxglove's
subprotocol), retried until the server listens."""

from __future__ import annotations

import asyncio
import socket
import time

import websockets

SUBPROTOCOL = "foxglove.sdk.v1"


def free_port() -> int:
    """A loopback TCP port nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def connect(port: int, within_s: float) -> websockets.ClientConnection:
    """A connection to the view on loopback port, retried for up to within_s (its start)."""
    deadline = time.monotonic() + within_s
    while True:
        try:
            return await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL])
        except OSError:
            assert time.monotonic() < deadline, "the view never listened"
            await asyncio.sleep(0.1)
