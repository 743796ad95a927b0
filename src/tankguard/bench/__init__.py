"""Benchmarks that print their figures (`tankguard bench ...`, `make bench`).

They live in the package, not beside it, so that the installed console script can run them.
"""

__all__: list[str] = []
