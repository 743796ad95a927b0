"""The protocol package's exceptions."""

from __future__ import annotations

__all__ = ["ConfigError", "DecodeError", "ProtocolError"]


class ProtocolError(Exception):
    """Root of every error raised by tankguard.protocol."""


class DecodeError(ProtocolError):
    """A payload is not a valid CDR message of the expected type."""


class ConfigError(ProtocolError):
    """A transport configuration value is wrong; the message says what was valid."""
