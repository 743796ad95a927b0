"""The control package's exceptions."""

from __future__ import annotations

__all__ = ["ControlError"]


class ControlError(Exception):
    """Root of every error raised by tankguard.control; the message says what was valid."""
