"""The packer's search for the largest density that fits (uvtool.unwrapping.tetris._largest_fitting):
bisection to a known threshold, and trying the next scale ahead on a second thread changes nothing."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from uvtool.unwrapping.tetris import _largest_fitting

THRESHOLD = 0.6123


def fits(scale):
    return np.array([scale]) if scale <= THRESHOLD else None


@pytest.mark.parametrize("lo,hi", [(0.5, 0.9), (0.7, 0.9), (0.1, 0.3)])  # bracket holding, too high, too low
def test_the_search_ends_just_below_the_threshold(lo, hi):
    scale, placed = _largest_fitting(fits, lo, hi, 1.0, 14, 5e-3)
    assert scale <= THRESHOLD and placed[0] == scale
    assert THRESHOLD - scale < 5e-3 * 1.0 or scale == hi  # within the tolerance of the bracket's top


@pytest.mark.parametrize("lo,hi", [(0.5, 0.9), (0.7, 0.9), (0.1, 0.3), (0.55, 0.92)])
def test_trying_ahead_on_a_thread_gives_the_same_result(lo, hi):
    alone = _largest_fitting(fits, lo, hi, 1.0, 14, 5e-3)
    with ThreadPoolExecutor(2) as pool:
        ahead = _largest_fitting(fits, lo, hi, 1.0, 14, 5e-3, pool)
    assert alone[0] == ahead[0] and np.array_equal(alone[1], ahead[1])


def test_nothing_fits():
    assert _largest_fitting(lambda s: None, 0.5, 0.9, 1.0, 14, 5e-3) is None
