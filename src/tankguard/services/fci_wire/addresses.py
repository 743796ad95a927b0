"""FCI peers on loopback: a robot's address where its fixed ports are free."""

from __future__ import annotations

import random
import socket
from typing import Final

from tankguard.services.errors import ServiceError

__all__ = ["FCI_PORTS", "free_robot_address"]

FCI_PORTS: Final = (1337, 1338)  # the robot's and the hand's


def free_robot_address() -> str:
    """A loopback address where no FCI port is taken (not 127.0.0.1: a robot may be there)."""
    for _ in range(100):
        address = ".".join(["127", *(str(random.randint(2, 254)) for _ in range(3))])
        try:
            for port in FCI_PORTS:
                with socket.socket() as probe:
                    probe.bind((address, port))
        except OSError:
            continue
        return address
    raise ServiceError("no free loopback address for an FCI peer in 100 tries")
