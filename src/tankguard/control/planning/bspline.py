"""Uniform clamped B-splines for the stiffness curves k_gamma(t) = sum_i alpha_i S_i(t) (eq. 17).

Cubic (degree 3) by default, knots uniform over [0, T] and repeated at the ends so that k(0)
and k(T) are the first and last coefficients. The basis functions are non-negative and sum to
one everywhere (a partition of unity), so k(t) is a convex combination of the coefficients:
bounds on the coefficients are bounds on k(t) for all t, not only at the knots (eq. 18).
"""

from __future__ import annotations

import numpy as np

from tankguard.control.errors import ControlError
from tankguard.protocol.robot import Vector

__all__ = ["basis_matrix"]


def basis_matrix(times: Vector, n_coefs: int, duration: float, degree: int = 3) -> Vector:
    """S with S[i, j] = S_j(times[i]): k(times) = S @ alpha. times are clipped to [0, duration]."""
    if n_coefs < degree + 1:
        raise ControlError(f"a degree-{degree} B-spline needs at least {degree + 1} coefficients")
    if not duration > 0.0:
        raise ControlError(f"the spline's duration must be > 0, got {duration}")
    interior = np.linspace(0.0, duration, n_coefs - degree + 1)
    knots = np.concatenate((np.zeros(degree), interior, np.full(degree, duration)))
    t = np.clip(np.asarray(times, dtype=np.float64), 0.0, duration)
    # Degree 0: the indicator of each knot span; t = duration belongs to the last real span.
    span = np.clip(np.searchsorted(knots, t, side="right") - 1, degree, n_coefs - 1)
    basis = np.zeros((t.size, knots.size - 1))
    basis[np.arange(t.size), span] = 1.0
    for d in range(1, degree + 1):  # Cox-de Boor, 0/0 taken as 0
        nxt = np.zeros((t.size, knots.size - 1 - d))
        for j in range(knots.size - 1 - d):
            left = knots[j + d] - knots[j]
            right = knots[j + d + 1] - knots[j + 1]
            if left > 0.0:
                nxt[:, j] += (t - knots[j]) / left * basis[:, j]
            if right > 0.0:
                nxt[:, j] += (knots[j + d + 1] - t) / right * basis[:, j + 1]
        basis = nxt
    return basis
