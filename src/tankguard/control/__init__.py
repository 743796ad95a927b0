"""The controller's maths: control laws, robot model, tanks and detectors (no zenoh)."""

__all__: list[str] = []
