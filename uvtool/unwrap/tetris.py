"""Profile ("Tetris") packing of charts on a per-column skyline (after Lévy et al. 2002).

At a trial texel density each chart is described by the conservative texel
extent of its triangles in every texel column (``bottom[c]``, ``top[c]``) and
every texel row (``left[r]``, ``right[r]``): each triangle is clipped exactly
to each column or row strip, so every texel a triangle touches counts.
Profiles are dilated by ``p = ceil(padding / 2)`` texels, so two charts end at
least ``padding`` texels apart, and the bin is inset by ``p`` so charts keep
``padding`` texels from the border.

Charts, largest first, drop onto a skyline of per-column heights at the
column offset and 90-degree orientation giving the lowest top; the skyline
then rises to the chart's top profile. Concave bottoms interlock with what
lies below. Orientations are rotations (never mirrors); with the dilated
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

import numba
import numpy as np

__all__ = ["tetris_pack"]

_BIG = 1 << 40


@numba.njit(cache=True)
def _strip_extent(ax, ay, bx, by, cx, cy, lo, hi):
    """Min and max y of a triangle inside the vertical strip lo <= x <= hi."""
    ymin, ymax = 1e300, -1e300
    xs = (ax, bx, cx)
    ys = (ay, by, cy)
    for k in range(3):
        x, y = xs[k], ys[k]
        if lo <= x <= hi:
            ymin = min(ymin, y)
            ymax = max(ymax, y)
        x2, y2 = xs[(k + 1) % 3], ys[(k + 1) % 3]
        if x != x2:
            for s in (lo, hi):
                t = (s - x) / (x2 - x)
                if 0.0 <= t <= 1.0:
                    yy = y + t * (y2 - y)
                    ymin = min(ymin, yy)
                    ymax = max(ymax, yy)
    return ymin, ymax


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
            y0, y1 = _strip_extent(ax, ay, bx, by, cx, cy, float(c), float(c + 1))
            if y0 <= y1:
                bottom[c] = min(bottom[c], int(np.floor(y0)))
                top[c] = max(top[c], int(np.floor(y1)))
        for r in range(max(int(np.floor(min(ay, by, cy))), 0), min(int(np.floor(max(ay, by, cy))), nrows - 1) + 1):
            x0, x1 = _strip_extent(ay, ax, by, bx, cy, cx, float(r), float(r + 1))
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
def _place(sky, b, t, width):
    """Column offset with the lowest resulting top (then leftmost); (x, y, top)."""
    w = len(b)
    best_x, best_y, best_top = -1, 0, _BIG
    for x in range(0, width - w + 1):
        y = 0
        for c in range(w):
            if b[c] < _BIG:
                need = sky[x + c] - b[c]
                if need > y:
                    y = need
        top = -_BIG
        for c in range(w):
            if t[c] > -_BIG and y + t[c] > top:
                top = y + t[c]
        if top < best_top:
            best_x, best_y, best_top = x, y, top
    return best_x, best_y, best_top


@numba.njit(cache=True)
def _pack(P_all, F_all, p_off, f_off, sizes, order, scale, p, width, height, out):
    """Place every chart; out[k] = (x0, y0, rotation, base). False if one does not fit."""
    sky = np.zeros(width, dtype=np.int64)
    for k in order:
        P = P_all[p_off[k] : p_off[k + 1]] * scale
        F = F_all[f_off[k] : f_off[k + 1]]
        ncols = int(np.floor(sizes[k, 0] * scale)) + 1
        nrows = int(np.floor(sizes[k, 1] * scale)) + 1
        cb, ct, rl, rr = _profiles(P, F, ncols, nrows)
        cb, ct = _dilate(cb, ct, p)
        rl, rr = _dilate(rl, rr, p)
        best_top, best = _BIG, (-1, 0, 0, 0)
        for rot in range(4):
            b, t = _oriented(rot, cb, ct, rl, rr)
            base = b.min()
            x, y, top = _place(sky, b - base, np.where(t > -_BIG, t - base, t), width)
            if x >= 0 and top < best_top:
                best_top, best = top, (x, y, rot, base)
        x, y, rot, base = best
        if x < 0 or best_top >= height:
            return False
        out[k, 0], out[k, 1], out[k, 2], out[k, 3] = x, y, rot, base
        b, t = _oriented(rot, cb, ct, rl, rr)
        for c in range(len(t)):
            if t[c] > -_BIG:
                sky[x + c] = max(sky[x + c], y + t[c] - base + 1)
    return True


def _final_uv(P: np.ndarray, size: np.ndarray, scale: float, p: int, placement: np.ndarray, resolution: int):
    x0, y0, rot, base = (int(v) for v in placement)
    Q = P * scale
    Wd = int(np.floor(size[0] * scale)) + 1 + 2 * p
    Hd = int(np.floor(size[1] * scale)) + 1 + 2 * p
    x, y = Q[:, 0], Q[:, 1]
    if rot == 0:
        X, Y = x + p, y
    elif rot == 1:
        X, Y = Hd - p - y, x
    elif rot == 2:
        X, Y = Wd - p - x, 1 - y
    else:
        X, Y = y + p, 1 - x
    return np.column_stack([X + x0 + p, Y - base + y0 + p]) / resolution


def tetris_pack(shapes: list, resolution: int, padding: int, scale_hi: float, iterations: int = 14):
    """Pack shapes at the largest texel density that fits (binary search).

    Parameters
    ----------
    shapes : list of (P (p_i, 2) float64 with its minimum at the origin, F (q_i, 3) int64)
    resolution : int
    padding : int
    scale_hi : float
        Upper bound on the density (texels per unit of P).

    Returns
    -------
    (uvs, scale) : list of (p_i, 2) UVs in [0,1]^2 and the density used, or None if
    nothing fits even at the smallest density.
    """
    p = -(-padding // 2)
    width = height = resolution - 2 * p
    P_all = np.ascontiguousarray(np.vstack([P for P, _ in shapes]), dtype=np.float64)
    F_all = np.ascontiguousarray(np.vstack([F for _, F in shapes]), dtype=np.int64)
    p_off = np.concatenate([[0], np.cumsum([len(P) for P, _ in shapes])]).astype(np.int64)
    f_off = np.concatenate([[0], np.cumsum([len(F) for _, F in shapes])]).astype(np.int64)
    sizes = np.array([P.max(axis=0) for P, _ in shapes], dtype=np.float64)
    order = np.lexsort((-sizes.min(axis=1), -sizes.max(axis=1))).astype(np.int64)
    out = np.zeros((len(shapes), 4), dtype=np.int64)

    def fits(scale):
        return _pack(P_all, F_all, p_off, f_off, sizes, order, scale, p, width, height, out)

    # Most packings reach a utilization between 0.3 and 0.85: bracket the density there first.
    lo, hi, best = scale_hi * np.sqrt(0.3), scale_hi * np.sqrt(0.85), None
    if fits(lo):
        best = (lo, out.copy())
        if fits(hi):
            lo, hi, best = hi, scale_hi, (hi, out.copy())
    else:
        lo, hi = 0.0, lo
    for _ in range(iterations):
        mid = (lo + hi) / 2 if best is not None else hi / 2
        if fits(mid):
            lo, best = mid, (mid, out.copy())
        else:
            hi = mid
        if best is not None and hi - lo < 5e-3 * hi:
            break
    if best is None:
        if not _pack(P_all, F_all, p_off, f_off, sizes, order, 1e-9, p, width, height, out):
            return None
        best = (1e-9, out.copy())
    scale, placement = best
    uvs = [_final_uv(P, sizes[k], scale, p, placement[k], resolution) for k, (P, _) in enumerate(shapes)]
    return uvs, scale
