"""Profile packing of charts into per-column free space, holes included (after the
"Tetris" packer of Lévy et al. 2002, with bottom-left fill).

At a trial texel density each chart is described by the conservative texel
extent of its triangles in every texel column (``bottom[c]``, ``top[c]``) and
every texel row (``left[r]``, ``right[r]``): each triangle is clipped exactly
to each column or row strip, so every texel a triangle touches counts.
Profiles are dilated by ``p = ceil(padding / 2)`` texels, so two charts end at
least ``padding`` texels apart, and the bin is inset by ``p`` so charts keep
``padding`` texels from the border.

The bin keeps its free space column by column, holes included
(:mod:`.bin_columns`). Charts, largest (by w + h) first, go to the column
offset and orientation giving the lowest top (:func:`.bin_columns._place`).
Concave bottoms interlock with what lies below and small charts fill holes.
Charts of at most ``SMALL`` texels try two orientations, others four. Offsets
are first tried every ``w / STRIDE_DIV`` columns for a chart of width ``w``,
then one by one around the ``REFINE`` best (3-5x faster than every offset,
utilization within 0.01).
Orientations are rotations (never mirrors); with the dilated
width ``Wd`` and height ``Hd`` of a chart, texel-space point ``(x, y)`` maps to

========  ==========================  ============
rotation  profile (bottom, top)       (X, Y)
========  ==========================  ============
0         (bottom, top)               (x + p, y)
90        (left, right) reversed      (Hd - p - y, x)
180       (-top, -bottom) reversed    (Wd - p - x, 1 - y)
270       (-right, -left)             (y + p, 1 - x)
========  ==========================  ============

and the chart's final texel position is ``(X + x0 + p, Y - base + y0 + p)``
for its placement ``(x0, y0)`` and profile base ``min(bottom)``.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np

from ..strips import strip_extent
from ..threads import thread_budget
from .bin_columns import _BIG, CACHE_SLOTS, HOLES, _place, empty_bin, fill, forget, profile_cache
from .density_search import largest_fitting

__all__ = ["tetris_pack", "inset"]

STRIDE_DIV = 16  # offsets are first tried every width/16 columns (width/4 beyond MANY_CHARTS charts)
MANY_CHARTS = 300
COARSE_PROBES = 256  # beyond MANY_CHARTS, the coarse pass tries at most about this many offsets per chart
REFINE = 3  # the best coarse offsets, then searched offset by offset around (1 beyond MANY_CHARTS)
SMALL = 12  # texels (dilated): charts this small try two orientations, not four


@numba.njit(cache=True)
def _dilate(lo, hi, p):
    """Profiles of the chart dilated by p texels, as arrays of len(lo) + 2p (index i -> i - p)."""
    n = len(lo)
    out_lo = np.full(n + 2 * p, _BIG, dtype=np.int64)
    out_hi = np.full(n + 2 * p, -_BIG, dtype=np.int64)
    for i in range(n):
        if lo[i] >= _BIG:
            continue
        for j in range(i, i + 2 * p + 1):
            out_lo[j] = min(out_lo[j], lo[i] - p)
            out_hi[j] = max(out_hi[j], hi[i] + p)
    return out_lo, out_hi


@numba.njit(cache=True)
def _profiles(P, F, ncols, nrows):
    bottom = np.full(ncols, _BIG, dtype=np.int64)
    top = np.full(ncols, -_BIG, dtype=np.int64)
    left = np.full(nrows, _BIG, dtype=np.int64)
    right = np.full(nrows, -_BIG, dtype=np.int64)
    for f in range(F.shape[0]):
        ax, ay = P[F[f, 0], 0], P[F[f, 0], 1]
        bx, by = P[F[f, 1], 0], P[F[f, 1], 1]
        cx, cy = P[F[f, 2], 0], P[F[f, 2], 1]
        for c in range(max(int(np.floor(min(ax, bx, cx))), 0), min(int(np.floor(max(ax, bx, cx))), ncols - 1) + 1):
            y0, y1 = strip_extent(ax, ay, bx, by, cx, cy, float(c), float(c + 1))
            if y0 <= y1:
                bottom[c] = min(bottom[c], int(np.floor(y0)))
                top[c] = max(top[c], int(np.floor(y1)))
        for r in range(max(int(np.floor(min(ay, by, cy))), 0), min(int(np.floor(max(ay, by, cy))), nrows - 1) + 1):
            x0, x1 = strip_extent(ay, ax, by, bx, cy, cx, float(r), float(r + 1))
            if x0 <= x1:
                left[r] = min(left[r], int(np.floor(x0)))
                right[r] = max(right[r], int(np.floor(x1)))
    return bottom, top, left, right


@numba.njit(cache=True)
def _oriented(rot, cb, ct, rl, rr):
    if rot == 0:
        return cb, ct
    if rot == 1:
        return rl[::-1].copy(), rr[::-1].copy()
    if rot == 2:
        b = np.where(ct[::-1] > -_BIG, -ct[::-1], _BIG)
        t = np.where(cb[::-1] < _BIG, -cb[::-1], -_BIG)
        return b, t
    b = np.where(rr > -_BIG, -rr, _BIG)
    t = np.where(rl < _BIG, -rl, -_BIG)
    return b, t


@numba.njit(cache=True)
def _area(lo, hi):
    """Texels of a (dilated) profile: the rows it spans, summed over its columns."""
    a = 0
    for c in range(len(lo)):
        if hi[c] > -_BIG:
            a += hi[c] - lo[c] + 1
    return a


@numba.njit(cache=True, nogil=True)
def _all_profiles(P_all, F_all, p_off, f_off, sizes, scale, p):  # pragma: no cover - numba
    """Every chart's dilated column and row profiles at ``scale`` (:func:`_profiles`, :func:`_dilate`),
    once for the pack's bound and its placements: ``columns[:, c_off[k]:c_off[k + 1]]`` (bottom,
    top) and ``rows[:, r_off[k]:r_off[k + 1]]`` (left, right) of chart ``k``."""
    n = len(p_off) - 1
    c_off = np.zeros(n + 1, np.int64)
    r_off = np.zeros(n + 1, np.int64)
    for k in range(n):
        c_off[k + 1] = c_off[k] + int(np.floor(sizes[k, 0] * scale)) + 1 + 2 * p
        r_off[k + 1] = r_off[k] + int(np.floor(sizes[k, 1] * scale)) + 1 + 2 * p
    columns = np.empty((2, c_off[n]), np.int64)
    rows = np.empty((2, r_off[n]), np.int64)
    for k in range(n):
        P = P_all[p_off[k] : p_off[k + 1]] * scale
        F = F_all[f_off[k] : f_off[k + 1]]
        cb, ct, rl, rr = _profiles(P, F, c_off[k + 1] - c_off[k] - 2 * p, r_off[k + 1] - r_off[k] - 2 * p)
        columns[0, c_off[k] : c_off[k + 1]], columns[1, c_off[k] : c_off[k + 1]] = _dilate(cb, ct, p)
        rows[0, r_off[k] : r_off[k + 1]], rows[1, r_off[k] : r_off[k + 1]] = _dilate(rl, rr, p)
    return columns, rows, c_off, r_off


@numba.njit(cache=True, nogil=True)
def _pack(P_all, F_all, p_off, f_off, sizes, order, scale, p, width, height, cap, stride_div, refine, min_step, bound,
          out, slots=CACHE_SLOTS):
    """Place every chart; out[k] = (x0, y0, rotation, base). Returns the rows of the bin
    the placement uses, or -1 if a chart does not fit.

    Placed charts occupy disjoint texels of the bin, so once the charts still to place
    need more texels (each at least the area of its smaller dilated profile) than the
    bin has free, one of them will not fit: the pack gives up there (with many charts,
    where a failing pack used to fail only at its last, tiny charts). The same answer.
    ``slots``: profiles whose searches are kept (:func:`.bin_columns.profile_cache`; 0 keeps
    none: the same placements, slower)."""
    starts, ends, count, low = empty_bin(width, cap)
    cache = profile_cache(width, slots)
    col_spans, row_spans, c_off, r_off = _all_profiles(P_all, F_all, p_off, f_off, sizes, scale, p)
    need = np.zeros(len(order) + 1, dtype=np.int64)  # need[i]: least texels the charts order[i:] take
    if bound:
        for i in range(len(order) - 1, -1, -1):
            k = order[i]
            cs, rs = col_spans[:, c_off[k] : c_off[k + 1]], row_spans[:, r_off[k] : r_off[k + 1]]
            need[i] = need[i + 1] + min(_area(cs[0], cs[1]), _area(rs[0], rs[1]))
    free = width * height
    rows = 0
    for i in range(len(order)):
        if need[i] > free:
            return -1
        k = order[i]
        cb, ct = col_spans[0, c_off[k] : c_off[k + 1]], col_spans[1, c_off[k] : c_off[k + 1]]
        rl, rr = row_spans[0, r_off[k] : r_off[k + 1]], row_spans[1, r_off[k] : r_off[k + 1]]
        # Small charts try two orientations (their half turns change little), large ones four.
        nrot = 2 if max(len(cb), len(rl)) <= SMALL else 4
        res = np.full((4, 4), -1, dtype=np.int64)  # per rotation: x, y, top, base
        # One orientation after another: a parallel loop here opens a parallel region per chart, and
        # beside one busy process each region waits for a descheduled thread (boot, 668 charts: 23-29 s
        # against 4.8-5.8 s serial; on idle cores the parallel loop saved 15-40%).
        for rot in range(nrot):
            b, t = _oriented(rot, cb, ct, rl, rr)
            base = b.min()
            x, y, top = _place(starts, ends, count, b - base, np.where(t > -_BIG, t - base, t), width, height,
                               stride_div, refine, min_step, low, cache)
            res[rot, 0], res[rot, 1], res[rot, 2], res[rot, 3] = x, y, top, base
        best_top, best = _BIG, (-1, 0, 0, 0)
        for rot in range(nrot):
            if res[rot, 0] >= 0 and res[rot, 2] < best_top:
                best_top, best = res[rot, 2], (res[rot, 0], res[rot, 1], rot, res[rot, 3])
        x, y, rot, base = best
        if x < 0 or best_top >= height:
            return -1
        rows = max(rows, best_top + 1)
        out[k, 0], out[k, 1], out[k, 2], out[k, 3] = x, y, rot, base
        b, t = _oriented(rot, cb, ct, rl, rr)
        for c in range(len(t)):
            if t[c] > -_BIG:
                free -= fill(starts, ends, count, low, x + c, y + b[c] - base, y + t[c] - base + 1)
        forget(cache, x, x + len(t))
    return rows


@numba.njit(cache=True, nogil=True)
def _final_uv(P, p_off, sizes, scale, p, placement, resolution):  # pragma: no cover - numba
    """Every chart's UVs (p, 2) in [0,1]^2 from its placement ``(x0, y0, rot, base)``
    (module docstring's table), all charts in one call."""
    out = np.empty_like(P)
    for k in range(len(p_off) - 1):
        x0, y0, rot, base = placement[k, 0], placement[k, 1], placement[k, 2], placement[k, 3]
        Wd = int(np.floor(sizes[k, 0] * scale)) + 1 + 2 * p
        Hd = int(np.floor(sizes[k, 1] * scale)) + 1 + 2 * p
        for i in range(p_off[k], p_off[k + 1]):
            x, y = P[i, 0] * scale, P[i, 1] * scale
            if rot == 0:
                X, Y = x + p, y
            elif rot == 1:
                X, Y = (Hd - p) - y, x
            elif rot == 2:
                X, Y = (Wd - p) - x, 1 - y
            else:
                X, Y = y + p, 1 - x
            out[i, 0] = (X + x0 + p) / resolution
            out[i, 1] = (Y - base + y0 + p) / resolution
    return out


def padded_area(sizes: np.ndarray, scale: float, p: int) -> float:
    """Texels the charts' rectangles ``sizes`` (n, 2) take at ``scale``, each dilated by ``p``
    texels a side as :func:`_pack` dilates its profiles: how a packing's used height grows
    with the scale, the gaps included (they do not grow; on 17,101 small charts of a
    kitbashed mesh they are half the texture, and a power of the scale misjudged the growth)."""
    w = np.floor(sizes[:, 0] * scale) + 1 + 2 * p
    h = np.floor(sizes[:, 1] * scale) + 1 + 2 * p
    return float(np.dot(w, h))


BRACKET = (0.9, 1.0)  # the first trials: where the padded rectangles would take 0.9 and 1.0 of the bin
TOL = 5e-3  # the density search's relative width
BEYOND = 4  # with at most MANY_CHARTS charts, the scales 0.25% .. 1% above the search's answer are tried too


def _scale_for_area(sizes: np.ndarray, p: int, texels: float, scale_hi: float) -> float:
    """The scale (at most ``scale_hi``) at which :func:`padded_area` reaches ``texels``."""
    if padded_area(sizes, scale_hi, p) <= texels:
        return scale_hi
    a, b = 0.0, scale_hi
    for _ in range(40):
        mid = (a + b) / 2
        a, b = (mid, b) if padded_area(sizes, mid, p) < texels else (a, mid)
    return a


def inset(padding: int) -> int:
    """Texels the bin keeps free along each border: half the ``padding`` between charts, rounded up
    (the profiles are dilated by as much, so two charts end ``padding`` apart)."""
    return -(-padding // 2)


def tetris_pack(P_all: np.ndarray, F_all: np.ndarray, p_off: np.ndarray, f_off: np.ndarray, sizes: np.ndarray,
                resolution: int, padding: int, scale_hi: float, iterations: int = 14):
    """Pack shapes at the largest texel density that fits (:func:`~uvtool.unwrapping.density_search.largest_fitting`;
    with at most :data:`MANY_CHARTS` shapes, whose trials cost milliseconds, also the :data:`BEYOND`
    scales 0.25% apart above its answer: whether a packing fits is not monotone in the scale, and
    10 charts of a rough sphere fit 1% denser; the corpus's utilization +0.002 on average, never lower).

    Parameters
    ----------
    P_all : (p, 2) float64
        Every shape's points, each shape's minimum at the origin: shape ``k``'s are
        ``P_all[p_off[k]:p_off[k + 1]]``.
    F_all : (q, 3) int64
        Every shape's triangles, ``F_all[f_off[k]:f_off[k + 1]]`` indexing shape ``k``'s points.
    p_off, f_off : (n + 1,) int64
    sizes : (n, 2) float64
        Each shape's extent (its points' maximum).
    resolution : int
    padding : int
    scale_hi : float
        Upper bound on the density (texels per unit of P).

    Returns
    -------
    (uv, scale) : (p, 2) UVs in [0,1]^2, rows as ``P_all``'s, and the density used, or
    None if nothing fits even at the smallest density.
    """
    n = len(p_off) - 1
    # Largest first by half-perimeter (w + h): on the benchmark meshes never below ordering by the
    # longer side, up to 0.03 above it.
    order = np.argsort(-sizes.sum(axis=1), kind="stable").astype(np.int64)
    # Offsets every w/16 columns and three local searches; with many charts (boot's 643), w/4 (at least
    # width/COARSE_PROBES: tiny charts no longer try every column of the texture) and one.
    many = n > MANY_CHARTS
    stride_div, refine = (STRIDE_DIV // 4, 1) if many else (STRIDE_DIV, REFINE)

    p = inset(padding)
    size = resolution - 2 * p

    def fits(scale):
        """(placement, fraction of the bin's height it uses), or None."""
        out = np.zeros((n, 4), dtype=np.int64)
        rows = _pack(P_all, F_all, p_off, f_off, sizes, order, scale, p, size, size, HOLES, stride_div, refine,
                     max(1, size // COARSE_PROBES) if many else 1, many, out)
        return (out, rows / size) if rows >= 0 else None

    lo, hi = (_scale_for_area(sizes, p, size * size * share, scale_hi) for share in BRACKET)
    pool = ThreadPoolExecutor(2) if thread_budget() > 1 else None  # on one core nothing is tried ahead
    try:
        best = largest_fitting(fits, lo, hi, scale_hi, iterations, TOL, pool, fill=lambda placed: placed[1],
                               model=lambda scale: padded_area(sizes, scale, p))
        if best is not None and not many:  # cheap trials: look past the search's answer (fits are not monotone)
            above = [s for s in best[0] * (1 + TOL / 2 * np.arange(1, BEYOND + 1)) if s <= scale_hi]
            placed = list(pool.map(fits, above)) if pool is not None else [fits(s) for s in above]
            best = max([best] + [(s, q) for s, q in zip(above, placed) if q is not None], key=lambda t: t[0])
    finally:
        if pool is not None:  # a scale tried ahead and not needed finishes on its own
            pool.shutdown(wait=False, cancel_futures=True)
    if best is None:
        placed = fits(1e-9)
        if placed is None:
            return None
        best = (1e-9, placed)
    scale, (placement, _) = best
    return _final_uv(P_all, p_off, sizes, float(scale), p, placement, resolution), scale
