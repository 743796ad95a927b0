"""The services package's exceptions."""

from __future__ import annotations

from tankguard.protocol.errors import TankguardError

__all__ = [
    "LaunchError",
    "LeaseError",
    "NoLeaseTokenError",
    "NotOwnerError",
    "RobotClaimedError",
    "ServiceConfigError",
    "ServiceError",
]


class ServiceError(TankguardError):
    """Root of every error raised by tankguard.services."""


class ServiceConfigError(ServiceError):
    """A service configuration value is wrong; the message names the key and what was valid."""


class LaunchError(ServiceError):
    """A service of a launched stack did not come up or died."""


class LeaseError(ServiceError):
    """Root of the robot's ownership errors: who may command it."""


class NotOwnerError(LeaseError):
    """A command or query without the lease of the controller that holds the robot."""


class RobotClaimedError(LeaseError):
    """A claim while another controller holds the robot; the message names the holder."""


class NoLeaseTokenError(LeaseError):
    """A claim naming a holder whose lease liveliness token the robot does not see."""
