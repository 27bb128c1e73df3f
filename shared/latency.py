"""Latency statistics: one percentile definition for every figure the project reports.

Nearest rank (no interpolation): the p-th percentile is the smallest sample
with at least p % of the samples at or below it, so every reported p99 is a
latency that was actually measured.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

__all__ = ["percentile"]


def percentile(values: Iterable[float], q: float) -> float:
    """Nearest-rank percentile of ``values`` for ``q`` in 0..100 (nan if empty)."""
    if not 0.0 <= q <= 100.0:
        raise ValueError(f"q must be in 0..100, got {q!r}")
    s = sorted(values)
    if not s:
        return float("nan")
    # rounding first: 99.9 / 100 * 1000 is 999.0000000000001 in floating point
    k = max(0, min(len(s) - 1, math.ceil(round(q * len(s) / 100, 9)) - 1))
    return s[k]
