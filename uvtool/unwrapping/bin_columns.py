"""The packer's bin (:mod:`.tetris`), column by column: each column's occupied rows as up
to :data:`HOLES` sorted, disjoint intervals (beyond that the smallest gap is given up), so
the space a chart leaves under an overhang stays usable; a table of each column's lowest
gap of every height (:func:`_gaps`) for a cheap bound on where a chart can go
(:func:`_gap_bound`); the lowest ``y`` where a chart's column spans miss every interval at
an offset (:func:`_lowest_y`, a fixed-point search that only moves up), and the offset
giving the lowest top (:func:`_place`), with what earlier searches of the same profile found
(:func:`profile_cache`). A chart is given as its (dilated) column profile ``b[c]``, ``t[c]``:
rows ``y + b[c] .. y + t[c]`` of column ``x + c`` at offset ``x`` (``b[c] = _BIG`` for an
empty column)."""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["HOLES", "GAP_HEIGHTS", "CACHE_SLOTS", "UNKNOWN", "BOUNDED", "EXACT", "empty_bin", "fill", "profile_cache",
           "forget"]

_BIG = 1 << 40
HOLES = 8  # occupied intervals kept per column; beyond, the smallest gap is given up


@numba.njit(cache=True, inline="always")
def _lowest_y(starts, ends, count, x, b, t, limit, ptr, y0):
    """Lowest y at column offset x where every column c's span [y + b[c], y + t[c]]
    misses the occupied intervals of column x + c; if none below ``limit``, ``-1 - y`` for
    the ``y >= limit`` reached (the answer is at least that).
    ``ptr`` (len(b),) is scratch: y only rises, so each column's scan resumes where it stopped.

    A fixed point from ``y0``, a lower bound on the answer (0, or :func:`_gap_bound`): an
    interval a span overlaps lifts y to just above it, every lift is one the answer needs, so
    y never passes the answer. A column jumps over all the intervals it overlaps in turn, not
    one a pass, and the first pass keeps no resume points: most offsets are settled or over
    ``limit`` after it (a trial pack of 17,857 charts 1.85 -> 0.98 s; the same placements)."""
    w = len(b)
    y = y0
    moved = False
    for c in range(w):  # the first pass, without the bookkeeping later ones need
        if b[c] >= _BIG:
            continue
        col = x + c
        for k in range(count[col]):
            if ends[col, k] <= y + b[c]:
                continue
            if starts[col, k] > y + t[c]:
                break
            y = ends[col, k] - b[c]
            moved = True
            if y >= limit:
                return -1 - y
    if not moved:
        return y
    ptr[:] = 0
    while moved:
        moved = False
        for c in range(w):
            if b[c] >= _BIG:
                continue
            col = x + c
            k = ptr[c]
            while k < count[col]:
                if ends[col, k] <= y + b[c]:
                    k += 1
                elif starts[col, k] <= y + t[c]:  # overlap: jump above this interval
                    y = ends[col, k] - b[c]
                    moved = True
                    if y >= limit:
                        return -1 - y
                    k += 1
                else:
                    break
            ptr[c] = k
    return y


GAP_HEIGHTS = 32  # low[col, h]: the lowest start of a gap of at least h rows in column col, h < GAP_HEIGHTS


@numba.njit(cache=True, inline="always")
def _gap_bound(low, x, b, hcl):
    """A lower bound on :func:`_lowest_y` at offset ``x``: every column's span of ``hcl[c]`` rows (at
    most GAP_HEIGHTS - 1) needs a gap that long, so y >= (its lowest start) - b[c]."""
    lb = 0
    for c in range(len(b)):
        if hcl[c] > 0:
            v = low[x + c, hcl[c]] - b[c]
            if v > lb:
                lb = v
    return lb


@numba.njit(cache=True)
def _gaps(starts, ends, count, col, low):
    """Recompute ``low[col]`` from the column's intervals (the gap above the last is endless)."""
    covered, prev = 0, 0
    for k in range(count[col] + 1):
        gs = prev
        length = (starts[col, k] - gs) if k < count[col] else GAP_HEIGHTS
        if length > covered:
            for h in range(covered + 1, min(length, GAP_HEIGHTS - 1) + 1):
                low[col, h] = gs
            covered = length
            if covered >= GAP_HEIGHTS - 1:
                return
        if k < count[col]:
            prev = ends[col, k]


CACHE_SLOTS = 32  # profiles whose searches profile_cache keeps (least recently used given up)
CACHE_WIDTH = 24  # columns: wider profiles (few, early, large charts) are not kept
UNKNOWN, BOUNDED, EXACT = 0, 1, 2  # what profile_cache knows of an offset


@numba.njit(cache=True)
def profile_cache(width, slots):  # pragma: no cover - numba
    """What :func:`_place` learnt of the last ``slots`` profiles it searched in a bin ``width``
    columns wide (``slots = 0``: nothing is kept): ``(keys, ys, known, stamps)``.

    A free ``y`` only rises as the bin fills, so every lower bound on it a search finds (the
    gap table's, the height a search gave up at, the answer) stays one for the rest of the
    packing. While none of an offset's columns is filled (:func:`forget`) the gap table's bound
    there stays the same and an answer stays the answer. So ``known[s, x]`` is
    :data:`EXACT` (``ys[s, x]`` is the answer), :data:`BOUNDED` (``ys[s, x]`` is a lower bound
    at least the gap table's) or :data:`UNKNOWN` (a lower bound, maybe below the gap table's).
    Charts of many-part meshes come in few profiles (17,101 charts of a kitbashed mesh in
    3,610, most of them again within a few charts), and a search mostly reads its bounds.

    ``keys[s]``: slot ``s``'s width, hash, last use, then its ``b`` and ``t`` (width 0: empty);
    ``ys``, ``known`` (slots + 1, width): row ``slots`` is scratch for a profile not kept, for
    one search; ``stamps[0]``: a clock."""
    return (np.zeros((slots, 3 + 2 * CACHE_WIDTH), np.int64), np.zeros((slots + 1, width), np.int64),
            np.zeros((slots + 1, width), np.int8), np.zeros(1, np.int64))


@numba.njit(cache=True)
def _slot(cache, b, t):
    """The slot holding profile ``(b, t)`` (taken over from the least recently used, emptied,
    if none does), or the emptied scratch row when the profile is not kept."""
    keys, ys, known, stamps = cache
    w = len(b)
    if keys.shape[0] == 0 or w > CACHE_WIDTH:
        ys[-1] = 0
        known[-1] = UNKNOWN
        return ys.shape[0] - 1
    h = np.int64(w)
    for c in range(w):
        h = h * 1000003 + b[c]
        h = h * 1000003 + t[c]
    stamps[0] += 1
    oldest = 0
    for s in range(keys.shape[0]):
        if keys[s, 0] == w and keys[s, 1] == h:
            same = True
            for c in range(w):
                if keys[s, 3 + c] != b[c] or keys[s, 3 + CACHE_WIDTH + c] != t[c]:
                    same = False
                    break
            if same:
                keys[s, 2] = stamps[0]
                return s
        if keys[s, 2] < keys[oldest, 2]:
            oldest = s
    keys[oldest, 0], keys[oldest, 1], keys[oldest, 2] = w, h, stamps[0]
    keys[oldest, 3 : 3 + w] = b
    keys[oldest, 3 + CACHE_WIDTH : 3 + CACHE_WIDTH + w] = t
    ys[oldest] = 0
    known[oldest] = UNKNOWN
    return oldest


@numba.njit(cache=True)
def forget(cache, lo, hi):  # pragma: no cover - numba
    """Columns ``lo .. hi - 1`` were filled: at an offset touching them, a kept answer or gap
    bound may be out of date (the bounds kept stay bounds)."""
    keys, ys, known, stamps = cache
    for s in range(keys.shape[0]):
        w = keys[s, 0]
        if w > 0:
            known[s, max(lo - w + 1, 0) : hi] = UNKNOWN


@numba.njit(cache=True)
def _place(starts, ends, count, b, t, width, height, stride_div, refine, min_step, low, cache):
    """Column offset with the lowest resulting top (then leftmost); (x, y, top). Offsets
    are tried every ``max(w // stride_div, min_step)`` columns first, then one by one
    around the ``refine`` best.

    ``low`` (width, GAP_HEIGHTS) is :func:`_gaps` of every column: its :func:`_gap_bound` at an
    offset costs a look-up a column, and an offset whose bound already puts the chart's top at or
    above the worst candidate's is passed over unsearched. The coarse pass searches the offset of
    the lowest bound first, so the others meet a good candidate early; ties between candidates
    go to the leftmost, as when offsets were searched left to right, so the choice is the same
    (a trial pack of 17,857 charts 0.98 -> 0.69 s). ``cache`` (:func:`profile_cache`) holds what
    earlier searches of the same profile found: answers and gap bounds still true are read, not
    computed, and the bounds it keeps only start searches higher, so the choice is again the same
    (a trial pack of 17,718 charts of a kitbashed mesh 0.82 -> 0.24 s; of 1,500 distinct
    polygons, none repeated, 0.28 -> 0.32 s)."""
    w = len(b)
    tmax = -_BIG
    for c in range(w):
        if t[c] > tmax:
            tmax = t[c]
    ptr = np.zeros(w, dtype=np.int64)
    slot = _slot(cache, b, t)
    ys, known = cache[1], cache[2]
    step = max(1, w // stride_div, min_step)
    # Coarse pass: the refine best offsets (lowest tops) among every step-th one.
    cand_x = np.full(refine, -1, dtype=np.int64)
    cand_top = np.full(refine, _BIG, dtype=np.int64)
    hcl = np.empty(w, np.int64)
    for c in range(w):
        hcl[c] = min(t[c] - b[c] + 1, GAP_HEIGHTS - 1) if b[c] < _BIG else 0
    nx = (width - w) // step + 1 if width >= w else 0
    lbs = np.empty(max(nx, 1), np.int64)
    seed = -1
    for i in range(nx):
        x = i * step
        if known[slot, x] == UNKNOWN:  # the gap table's bound, kept while the columns stay as they are
            ys[slot, x] = max(_gap_bound(low, x, b, hcl), ys[slot, x])
            known[slot, x] = BOUNDED
        lbs[i] = ys[slot, x]
        if seed < 0 or lbs[i] < lbs[seed]:
            seed = i
    for j in range(nx + 1):
        i = seed if j == 0 else j - 1
        if (j > 0 and i == seed) or i < 0:
            continue
        x, lb = i * step, lbs[i]
        full = cand_x[refine - 1] >= 0
        worst, wx = cand_top[refine - 1], cand_x[refine - 1]
        tie_ok = full and x < wx  # an earlier offset beats the worst candidate on a tie
        bound = worst + 1 if tie_ok else worst
        limit = min(height, bound) - tmax
        if lb + tmax >= bound or (lb > 0 and lb >= limit):
            continue
        if known[slot, x] == EXACT:
            y = lb if lb < limit or lb == 0 else -1
        else:
            y = _lowest_y(starts, ends, count, x, b, t, limit, ptr, lb)
            if y >= 0:  # the answer, or the height the search gave up at
                ys[slot, x], known[slot, x] = y, EXACT
            else:
                ys[slot, x] = max(ys[slot, x], -1 - y)
        if y < 0 or y + tmax >= bound:
            continue
        top = y + tmax
        k = refine - 1
        while k > 0 and (cand_top[k - 1] > top or (cand_top[k - 1] == top and cand_x[k - 1] > x)):
            cand_x[k], cand_top[k] = cand_x[k - 1], cand_top[k - 1]
            k -= 1
        cand_x[k], cand_top[k] = x, top
    best_x, best_y, best_top = -1, 0, _BIG
    if step == 1:
        if cand_x[0] >= 0:
            best_x, best_top = cand_x[0], cand_top[0]
            best_y = best_top - tmax
        return best_x, best_y, best_top
    # Fine pass: every offset around each candidate.
    for j in range(refine):
        if cand_x[j] < 0:
            continue
        for x in range(max(cand_x[j] - step + 1, 0), min(cand_x[j] + step, width - w + 1)):
            limit = min(height, best_top) - tmax
            if known[slot, x] == UNKNOWN:
                ys[slot, x] = max(_gap_bound(low, x, b, hcl), ys[slot, x])
                known[slot, x] = BOUNDED
            lb = ys[slot, x]
            if lb > 0 and lb >= limit:
                continue
            if known[slot, x] == EXACT:
                y = lb if lb < limit or lb == 0 else -1
            else:
                y = _lowest_y(starts, ends, count, x, b, t, limit, ptr, lb)
                if y >= 0:
                    ys[slot, x], known[slot, x] = y, EXACT
                else:
                    ys[slot, x] = max(ys[slot, x], -1 - y)
            if y >= 0 and (y + tmax < best_top or (y + tmax == best_top and x < best_x)):
                best_x, best_y, best_top = x, y, y + tmax
    return best_x, best_y, best_top


@numba.njit(cache=True)
def _occupy(starts, ends, count, col, lo, hi):
    """Add the occupied rows [lo, hi) to a column's sorted, disjoint intervals; when
    the column is full, the two intervals with the smallest gap between them merge
    (the gap is given up). Returns how many rows the column's intervals grew by."""
    n = count[col]
    before = 0
    for k in range(n):
        before += ends[col, k] - starts[col, k]
    # Merge with every interval touching [lo, hi).
    out_s = np.empty(n + 1, np.int64)
    out_e = np.empty(n + 1, np.int64)
    m = 0
    placed = False
    for k in range(n):
        s, e = starts[col, k], ends[col, k]
        if e < lo:
            out_s[m], out_e[m] = s, e
            m += 1
        elif s > hi:
            if not placed:
                out_s[m], out_e[m] = lo, hi
                m += 1
                placed = True
            out_s[m], out_e[m] = s, e
            m += 1
        else:
            lo, hi = min(lo, s), max(hi, e)
    if not placed:
        out_s[m], out_e[m] = lo, hi
        m += 1
    cap = starts.shape[1]
    while m > cap:
        g, best = 0, _BIG
        for k in range(m - 1):
            if out_s[k + 1] - out_e[k] < best:
                g, best = k, out_s[k + 1] - out_e[k]
        out_e[g] = out_e[g + 1]
        for k in range(g + 1, m - 1):
            out_s[k], out_e[k] = out_s[k + 1], out_e[k + 1]
        m -= 1
    after = 0
    for k in range(m):
        starts[col, k], ends[col, k] = out_s[k], out_e[k]
        after += out_e[k] - out_s[k]
    count[col] = m
    return after - before


@numba.njit(cache=True)
def empty_bin(width, cap):  # pragma: no cover - numba
    """A bin ``width`` columns wide, each with room for ``cap`` intervals: ``(starts, ends,
    count, low)``, every column empty (every gap starts at 0)."""
    return (np.zeros((width, cap), np.int64), np.zeros((width, cap), np.int64), np.zeros(width, np.int64),
            np.zeros((width, GAP_HEIGHTS), np.int64))


@numba.njit(cache=True)
def fill(starts, ends, count, low, col, lo, hi):  # pragma: no cover - numba
    """Occupy rows [lo, hi) of column ``col`` (:func:`_occupy`) and bring its gap table up to
    date; returns how many rows the column's intervals grew by."""
    grown = _occupy(starts, ends, count, col, lo, hi)
    _gaps(starts, ends, count, col, low)
    return grown

