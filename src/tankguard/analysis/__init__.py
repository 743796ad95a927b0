"""Offline tools over recordings: summaries, metrics, figures."""

__all__: list[str] = []
