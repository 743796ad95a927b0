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


class ScenarioFileError(ServiceError, ValueError):
    """A scenario or battery file is invalid: ``key_path: reason`` (e.g. ``human.speed``)."""

    def __init__(self, reason: str, key_path: str = "") -> None:
        self.key_path = key_path
        self.reason = reason
        super().__init__(f"{key_path}: {reason}" if key_path else reason)

    def within(self, prefix: str) -> ScenarioFileError:
        """The same error one table further out."""
        path = prefix if not self.key_path else f"{prefix}.{self.key_path}"
        return ScenarioFileError(self.reason, path)
