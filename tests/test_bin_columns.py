"""The packer's placement search (uvtool.unwrapping.bin_columns._place) against a plain reference:
the lowest free y found by trying every y, offsets searched left to right with the best few
kept and refined around, as the packer's documentation describes it. Its bounds, its
best-first order and what it keeps of earlier searches (profile_cache) must only save work,
never change a placement."""

import numpy as np
import pytest

from uvtool.unwrapping import bin_columns
from uvtool.unwrapping.bin_columns import _BIG, GAP_HEIGHTS, HOLES


def lowest_y(starts, ends, count, x, b, t, limit):
    """The lowest y >= 0 where every column's span [y + b, y + t] misses the column's occupied
    intervals [start, end), or -1 when it is at or above ``limit`` (y = 0 is returned as it is)."""
    y = 0
    while True:
        clash = any(b[c] < _BIG and any(starts[x + c, k] <= y + t[c] and ends[x + c, k] > y + b[c]
                                        for k in range(count[x + c]))
                    for c in range(len(b)))
        if not clash:
            return y if y == 0 or y < limit else -1
        y += 1


def place(starts, ends, count, b, t, width, height, stride_div, refine, min_step):
    """The reference search: every step-th offset left to right keeping the ``refine`` lowest tops
    (ties: the leftmost), then every offset around each of them; (x, y, top)."""
    w, tmax = len(b), max(t)
    step = max(1, w // stride_div, min_step)
    cand = []  # (top, x), at most refine, sorted
    for x in range(0, width - w + 1, step):
        worst = cand[-1][0] if len(cand) == refine else _BIG
        y = lowest_y(starts, ends, count, x, b, t, min(height, worst) - tmax)
        if y < 0 or y + tmax >= worst:
            continue
        cand = sorted(cand + [(y + tmax, x)])[:refine]
    if step == 1:
        return (cand[0][1], cand[0][0] - tmax, cand[0][0]) if cand else (-1, 0, _BIG)
    best_x, best_y, best_top = -1, 0, _BIG
    for _, cx in cand:
        for x in range(max(cx - step + 1, 0), min(cx + step, width - w + 1)):
            y = lowest_y(starts, ends, count, x, b, t, min(height, best_top) - tmax)
            if y >= 0 and (y + tmax < best_top or (y + tmax == best_top and x < best_x)):
                best_x, best_y, best_top = x, y, y + tmax
    return best_x, best_y, best_top


def random_bin(rng, width, height):
    """A bin of columns filled with random spans through the packer's own bookkeeping (more spans
    than HOLES in some columns, so gaps are given up), and its gap table."""
    starts, ends, count, low = bin_columns.empty_bin(width, HOLES)
    for col in range(width):
        for _ in range(rng.integers(0, HOLES + 4)):
            lo = int(rng.integers(0, height))
            bin_columns.fill(starts, ends, count, low, col, lo, lo + int(rng.integers(1, 6)))
    return starts, ends, count, low


def random_profile(rng, w, height):
    """Column spans (b, t) of a chart ``w`` columns wide, rebased to min(b) = 0; some columns empty."""
    b = rng.integers(0, 6, w).astype(np.int64)
    t = b + rng.integers(0, height // 2 if rng.random() < 0.1 else 12, w)
    empty = rng.random(w) < 0.15
    empty[rng.integers(0, w)] = False
    b, t = np.where(empty, _BIG, b), np.where(empty, -_BIG, t)
    return b - b.min(), np.where(t > -_BIG, t - b.min(), t)


def test_the_gap_table_holds_each_columns_lowest_gap_of_every_height():
    rng = np.random.default_rng(5)
    starts, ends, count, low = random_bin(rng, 60, 40)
    for col in range(60):
        occupied = np.zeros(200, bool)
        for k in range(count[col]):
            occupied[starts[col, k]:ends[col, k]] = True
        for h in range(1, GAP_HEIGHTS):
            first = next(y for y in range(200) if not occupied[y:y + h].any())
            assert low[col, h] == first, (col, h)


@pytest.mark.parametrize("seed", range(6))
def test_placements_are_the_reference_searchs(seed):
    rng = np.random.default_rng(seed)
    for trial in range(60):
        width, height = int(rng.integers(8, 48)), int(rng.integers(10, 70))
        starts, ends, count, low = random_bin(rng, width, height)
        w = int(rng.integers(1, min(width, 14) + 1))
        b, t = random_profile(rng, w, height)
        stride_div, refine = [(16, 3), (4, 1), (2, 2), (1, 1)][trial % 4]
        min_step = int(rng.integers(1, 4))
        ptr_args = (starts, ends, count, b, t, width, height, stride_div, refine, min_step)
        nothing_kept = bin_columns.profile_cache(width, 0)
        assert bin_columns._place(*ptr_args, low, nothing_kept) == place(*ptr_args), (seed, trial)


@pytest.mark.parametrize("seed", range(4))
def test_kept_searches_place_as_the_reference_while_the_bin_fills(seed):
    """A few profiles placed again and again into one filling bin, the cache smaller than the
    pool (slots are given up and taken again): every placement the reference's. Fails when
    a kept answer outlives a fill of its columns (no forget) or a kept bound is too high."""
    rng = np.random.default_rng(100 + seed)
    width, height = 32, 200
    starts, ends, count, low = random_bin(rng, width, 40)
    pool = [random_profile(rng, int(rng.integers(1, 9)), 30) for _ in range(5)]
    cache = bin_columns.profile_cache(width, 3)
    kept = 0
    for trial in range(100):
        b, t = pool[int(rng.integers(0, len(pool)))]
        stride_div, refine = [(4, 1), (16, 3), (1, 1)][trial % 3]
        ptr_args = (starts, ends, count, b, t, width, height, stride_div, refine, 1 + trial % 3)
        got = bin_columns._place(*ptr_args, low, cache)
        assert got == place(*ptr_args), (seed, trial)
        kept += int(cache[2].any())
        x, y, _ = got
        if x < 0:
            break
        for c in range(len(b)):
            if t[c] > -_BIG:  # not empty (random_profile rebases b, so an empty b is below _BIG)
                bin_columns.fill(starts, ends, count, low, x + c, y + b[c], y + t[c] + 1)
        bin_columns.forget(cache, x, x + len(b))
    assert trial > 40 and kept > 20  # the bin filled for a while, and answers were kept through it
