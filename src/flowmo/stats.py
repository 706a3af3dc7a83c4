"""Intervals for the numbers that are compared: Wilson intervals for rates (numpy only)."""

from __future__ import annotations

import numpy as np

Z95 = 1.959963984540054


def wilson(successes, n, z: float = Z95):
    """The Wilson score interval (lo, hi) of a rate ``successes / n``, as fractions (arrays broadcast)."""
    k, n = np.asarray(successes, dtype=np.float64), np.asarray(n, dtype=np.float64)
    p = np.divide(k, n, out=np.zeros_like(k), where=n > 0)
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return centre - half, centre + half
