"""`tankguard fci-server` as a process for the tests: on a free loopback address, what it says
on stderr read as it comes."""

from __future__ import annotations

import os
import select
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager

from tankguard.services.fci_wire.addresses import free_robot_address
from tests.support.stack import WAIT_S, stop, tankguard_command

__all__ = ["FciServer", "serving"]


class FciServer:
    """A running fci-server (or `up --serve-fci`) and what it says on stderr, read from the pipe
    unbuffered (a buffered readline can take a second line that select then no longer sees)."""

    def __init__(self, process: subprocess.Popen[bytes], address: str) -> None:
        assert process.stderr is not None
        self.process = process
        self.address = address
        self._fd = process.stderr.fileno()
        self._closed = False  # the server ended: its stderr is at its end

    def notices(self, until: str, within_s: float = WAIT_S) -> str:
        """What the server said since the last look, up to what has until (waiting up to
        within_s for it) and whatever follows within 0.1 s."""
        said = ""
        deadline = time.monotonic() + within_s
        while until not in said and time.monotonic() < deadline and not self._closed:
            said += self._read(0.1)
        while more := self._read(0.1):
            said += more
        return said

    def _read(self, timeout_s: float) -> str:
        if self._closed or not select.select([self._fd], [], [], timeout_s)[0]:
            return ""
        data = os.read(self._fd, 65536)
        self._closed = not data
        return data.decode()


@contextmanager
def serving(*args: str, address: str | None = None) -> Iterator[FciServer]:
    """fci-server (with args) on address (None: a free loopback one), once it listens;
    stopped after."""
    address = free_robot_address() if address is None else address
    command = tankguard_command("fci-server", "--address", address, "--seconds", "120", *args)
    process = subprocess.Popen(command, stderr=subprocess.PIPE)
    try:
        serving = FciServer(process, address)
        if "the robot is at" not in serving.notices(until="the robot is at"):
            raise AssertionError(f"fci-server did not start on {address} in {WAIT_S:.0f} s")
        yield serving
    finally:
        stop(process)
