"""tankguard: energy-tank safety for a Franka Emika Panda."""

__all__ = ["__version__"]

__version__ = "0.1.0"
