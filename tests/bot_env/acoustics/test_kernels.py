"""The kernels' own arithmetic: the pairwise sum that lets a kernel average like numpy."""

import numpy as np
import pytest

from bot_env.acoustics.kernels import pairwise_sum


def _scratch():
    return np.empty((64, 2), dtype=np.int64), np.empty(64)


@pytest.mark.parametrize("n", [0, 1, 7, 8, 9, 15, 16, 127, 128, 129, 136, 255, 256, 257, 300, 1000])
def test_pairwise_sum_is_numpys_sum_to_the_last_bit(n):
    rng = np.random.default_rng(n)
    frames, partials = _scratch()
    for _ in range(20):
        # mixed magnitudes: a different summation order gives a different float
        row = rng.normal(70.0, 10.0, n) * 10.0 ** rng.integers(-8, 9, n)
        assert pairwise_sum(row, n, frames, partials) == row.sum()
        assert pairwise_sum(row, n, frames, partials) / max(n, 1) == (row.mean() if n else 0.0)


def test_the_check_above_can_tell_summation_orders_apart():
    """A plain left-to-right sum fails the comparison the test above makes (so it can fail)."""
    rng = np.random.default_rng(0)
    differ = 0
    for n in (129, 256, 300, 1000):
        for _ in range(20):
            row = rng.normal(70.0, 10.0, n) * 10.0 ** rng.integers(-8, 9, n)
            plain = 0.0
            for x in row:
                plain += x
            differ += plain != row.sum()
    assert differ > 0


def test_pairwise_sum_handles_long_rows():
    frames, partials = _scratch()
    row = np.random.default_rng(3).uniform(0.0, 1.0, 1_000_003)
    assert pairwise_sum(row, row.size, frames, partials) == row.sum()
