"""Thin zenoh processes around the pure cores, the launcher and the CLI."""

__all__: list[str] = []
