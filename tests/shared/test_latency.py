"""shared.latency.percentile: nearest rank, a measured value, clear errors."""

import math

import pytest

from shared.latency import percentile


def test_nearest_rank() -> None:
    xs = [5.0, 1.0, 4.0, 2.0, 3.0]
    assert percentile(xs, 0) == 1.0
    assert percentile(xs, 50) == 3.0
    assert percentile(xs, 99) == 5.0
    assert percentile(xs, 100) == 5.0
    assert percentile(range(1, 101), 99) == 99  # 99 % of the samples are <= 99
    assert percentile(range(1, 1001), 99.9) == 999


def test_empty_and_bad_q() -> None:
    assert math.isnan(percentile([], 50))
    with pytest.raises(ValueError):
        percentile([1.0], 101)
