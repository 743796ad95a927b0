"""The services package's exceptions."""

from __future__ import annotations

__all__ = ["FciError", "LaunchError", "ServiceConfigError", "ServiceError"]


class ServiceError(Exception):
    """Root of every error raised by tankguard.services."""


class ServiceConfigError(ServiceError):
    """A service configuration value is wrong; the message names the key and what was valid."""


class LaunchError(ServiceError):
    """A service of a launched stack did not come up or died."""


class FciError(ServiceError):
    """A real robot (or its hand) could not be reached or refused a request; the message says
    what was tried."""
