"""The emulated robot on libfranka's own wire (FCI): its messages, its model, its server."""

__all__: list[str] = []
