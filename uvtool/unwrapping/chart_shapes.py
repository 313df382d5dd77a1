"""The shapes of charts, measured for packing and cutting: each chart's minimal-area
bounding rectangle (rotating calipers on its convex hull, :func:`min_box`), its points turned
by an angle (:func:`turned`), its UV area; and the same for many charts at once in numba passes
over one array of every chart's points (:func:`concatenated` builds it; :func:`distinct` finds
the charts a repeated part's copies share), with the same arithmetic as the single-chart forms."""

from __future__ import annotations

import numba
import numpy as np

from ..metrics.distortion import pairwise_sum
from ..threads import over_rows

__all__ = ["concatenated", "distinct", "min_box", "min_boxes", "turned", "turned_extents", "uv_areas"]


@numba.njit(cache=True, nogil=True)
def _hull(P):  # pragma: no cover - numba
    """Indices of the convex hull's vertices, counter-clockwise (Andrew's monotone chain; collinear points dropped).

    Only the points outside the octagon of the extreme points in eight directions are sorted
    (Akl and Toussaint's filter: no point inside it can be on the hull); of a chart's UVs that
    leaves about its boundary (a 165k-face chart's LSCM map: 7 ms instead of 35)."""
    order = _outside_octagon(P)
    order = order[np.argsort(P[order, 1], kind="mergesort")]
    order = order[np.argsort(P[order, 0], kind="mergesort")]  # by x, then y
    n = len(order)
    hull = np.empty(2 * n, np.int64)
    k, n_lower = 0, 0
    for j in range(2 * n - 1):  # the lower chain left to right, then the upper one back
        i = order[j] if j < n else order[2 * n - 2 - j]
        floor = 2 if j < n else n_lower + 1
        while k >= floor and _turn(P, hull[k - 2], hull[k - 1], i) <= 0.0:
            k -= 1
        hull[k] = i
        k += 1
        if j == n - 1:
            n_lower = k
    return hull[:k - 1]


@numba.njit(cache=True, nogil=True)
def _outside_octagon(P):  # pragma: no cover - numba
    """Indices of the points not strictly inside the polygon of the extreme points along the
    directions at 0, 45, ..., 315 degrees (counter-clockwise by construction), in index order."""
    n = len(P)
    extreme = np.zeros(8, np.int64)
    best = np.full(8, -np.inf)
    for i in range(n):
        x, y = P[i, 0], P[i, 1]
        values = (x, x + y, y, y - x, -x, -x - y, -y, x - y)
        for d in range(8):
            if values[d] > best[d]:
                best[d], extreme[d] = values[d], i
    corners = np.empty(8, np.int64)
    k = 0
    for d in range(8):  # consecutive repeats dropped (a point extreme in several directions)
        if k == 0 or extreme[d] != corners[k - 1]:
            corners[k] = extreme[d]
            k += 1
    if k > 1 and corners[k - 1] == corners[0]:
        k -= 1
    keep = np.ones(n, np.bool_)
    if k >= 3:
        for i in range(n):
            inside = True
            for j in range(k):
                if _turn(P, corners[j], corners[(j + 1) % k], i) <= 0.0:
                    inside = False
                    break
            keep[i] = not inside
    return np.flatnonzero(keep)


@numba.njit(cache=True, inline="always")
def _turn(P, a, b, c):  # pragma: no cover - numba
    return (P[b, 0] - P[a, 0]) * (P[c, 1] - P[a, 1]) - (P[b, 1] - P[a, 1]) * (P[c, 0] - P[a, 0])


def min_box(P: np.ndarray) -> tuple[float, float]:
    """The points' minimal-area bounding rectangle (rotating calipers on the
    convex hull): the angle (radians) that turns it to the axes, landscape,
    and its area."""
    if len(P) >= 3:
        angle, area = _min_box(np.ascontiguousarray(P, dtype=np.float64))
        if area >= 0:
            return float(angle), float(area)
    if len(P) < 2:  # fewer than three points, or all on a line
        return 0.0, 0.0
    d = P - P.mean(axis=0)
    _, _, vt = np.linalg.svd(d, full_matrices=False)
    return -float(np.arctan2(vt[0, 1], vt[0, 0])), 0.0


@numba.njit(cache=True, nogil=True)
def _min_box(P):  # pragma: no cover - numba
    """:func:`min_box` of three or more points in one call (a chart of a few faces spent 90 µs
    in numpy calls): the candidate angles are the hull edges' directions modulo a quarter turn,
    sorted and distinct; ``(0, -1)`` when the hull has fewer than three vertices."""
    hull = P[_hull(P)]
    n = len(hull)
    if n < 3:
        return 0.0, -1.0
    angles = np.empty(n)
    for i in range(n):
        j = (i + 1) % n
        angles[i] = np.mod(np.arctan2(hull[j, 1] - hull[i, 1], hull[j, 0] - hull[i, 0]), np.pi / 2)
    angles = np.unique(angles)
    k, w, h = _smallest_box(hull, np.cos(angles), np.sin(angles))
    angle = -angles[k]
    if h > w:
        angle -= np.pi / 2
    return angle, w * h


@numba.njit(cache=True, nogil=True)
def _smallest_box(hull, c, s):  # pragma: no cover - numba
    """The candidate ``k`` (the first of the smallest) whose turn by ``-angle`` (cosines
    ``c``, sines ``s``) gives the hull the smallest bounding box, and that box's width and
    height. One candidate at a time: the (angles, hull) arrays of the vectorised form
    took 6 GB and 15 s for a 40k-vertex round chart, whose every vertex is on the hull."""
    best, bw, bh = 0, np.inf, np.inf
    for k in range(len(c)):
        x0, x1, y0, y1 = np.inf, -np.inf, np.inf, -np.inf
        for i in range(len(hull)):
            x = hull[i, 0] * c[k] + hull[i, 1] * s[k]
            y = -hull[i, 0] * s[k] + hull[i, 1] * c[k]
            x0, x1, y0, y1 = min(x0, x), max(x1, x), min(y0, y), max(y1, y)
        w, h = x1 - x0, y1 - y0
        if w * h < bw * bh:
            best, bw, bh = k, w, h
    return best, bw, bh


def turned(P: np.ndarray, angle: float) -> np.ndarray:
    """(p, 2) points turned counter-clockwise by ``angle`` about the origin (by :func:`min_box`'s angle: its rectangle on the axes)."""
    c, s = np.cos(angle), np.sin(angle)
    return P @ np.array([[c, s], [-s, c]])


def concatenated(UVs: list, Fs: list) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Charts' UVs (p_k, 2) and local faces (q_k, 3) as one array each and the offsets
    ``p_off``, ``f_off`` (n + 1,) where each chart's rows begin: what the batched kernels
    here take."""
    UV = np.ascontiguousarray(UVs[0] if len(UVs) == 1 else np.vstack(UVs), dtype=np.float64)  # one: no copy
    F = np.ascontiguousarray(Fs[0] if len(Fs) == 1 else np.vstack(Fs), dtype=np.int64)
    p_off = np.concatenate([[0], np.cumsum([len(x) for x in UVs])]).astype(np.int64)
    f_off = np.concatenate([[0], np.cumsum([len(x) for x in Fs])]).astype(np.int64)
    return UV, F, p_off, f_off


def distinct(*columns: list) -> tuple[list[int], np.ndarray]:
    """The first of each distinct row of ``columns`` (lists of arrays, compared by identity: a
    repeated part's charts hold their representative's arrays) and which of those firsts every
    row is: ``(first, inverse)``, row ``k`` holding the same objects as row ``first[inverse[k]]``."""
    where: dict = {}
    keys = zip(*([id(a) for a in col] for col in columns))
    inverse = np.fromiter((where.setdefault(key, len(where)) for key in keys), np.int64, len(columns[0]))
    first = np.full(len(where), -1, np.int64)
    first[inverse[::-1]] = np.arange(len(inverse) - 1, -1, -1)
    return first.tolist(), inverse


def min_boxes(UV: np.ndarray, p_off: np.ndarray, to_origin: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """:func:`min_box` of every chart ``UV[p_off[k]:p_off[k + 1]]`` (moved to the origin first
    with ``to_origin``): (n,) angles and (n,) areas, the same values, in one numba pass (the
    charts split between the threads: a stretched kitbash's calls 0.15 -> 0.10-0.12 s) but for
    the rare chart of fewer than three points or all on a line."""
    n = len(p_off) - 1
    angles, areas, found = np.zeros(n), np.zeros(n), np.zeros(n, np.bool_)
    over_rows(n, lambda lo, hi: _boxes(UV, p_off, to_origin, angles, areas, found, lo, hi), least=1000)
    for k in np.flatnonzero(~found):
        part = UV[p_off[k]:p_off[k + 1]]
        angles[k], areas[k] = min_box(part - part.min(axis=0) if to_origin else part)
    return angles, areas


@numba.njit(cache=True, nogil=True)
def _boxes(UV, p_off, to_origin, angles, areas, found, lo, hi):  # pragma: no cover - numba
    """Charts ``lo..hi``'s :func:`_min_box` into ``angles``, ``areas``, and whether it found one
    (``found``: three or more points, not all on a line)."""
    for k in range(lo, hi):
        P = UV[p_off[k]:p_off[k + 1]]
        if len(P) < 3:
            continue
        Q = np.empty_like(P)
        for c in range(2):
            Q[:, c] = P[:, c] - P[:, c].min() if to_origin else P[:, c]
        angle, area = _min_box(Q)
        if area >= 0:
            angles[k], areas[k], found[k] = angle, area, True


@numba.njit(cache=True, nogil=True)
def uv_areas(UV, F, p_off, f_off):  # pragma: no cover - numba
    """(n,) ``np.abs(double_areas(UV_k, F_k)).sum() / 2`` of every chart (``F_k`` local to its
    UVs), summed as numpy sums."""
    n = len(p_off) - 1
    out = np.zeros(n)
    for k in range(n):
        out[k] = _uv_area(UV[p_off[k]:p_off[k + 1]], F[f_off[k]:f_off[k + 1]])
    return out


@numba.njit(cache=True, nogil=True)
def _uv_area(P, F):  # pragma: no cover - numba
    """``np.abs(double_areas(P, F)).sum() / 2``, the same bits."""
    twice = np.empty(len(F))
    for f in range(len(F)):
        a, b, c = F[f, 0], F[f, 1], F[f, 2]
        twice[f] = abs((P[b, 0] - P[a, 0]) * (P[c, 1] - P[a, 1]) - (P[b, 1] - P[a, 1]) * (P[c, 0] - P[a, 0]))
    return pairwise_sum(twice, 0, len(F)) / 2


@numba.njit(cache=True, nogil=True)
def _turned(P, cos, sin):  # pragma: no cover - numba
    """:func:`turned` by the angle of ``cos`` and ``sin``: the same BLAS product, the same bits."""
    R = np.empty((2, 2))
    R[0, 0], R[0, 1], R[1, 0], R[1, 1] = cos, sin, -sin, cos
    return np.dot(np.ascontiguousarray(P), R)


@numba.njit(cache=True, nogil=True)
def turned_extents(UV, p_off, cos, sin):  # pragma: no cover - numba
    """(n, 2) ``np.ptp(turned(UV_k, angle_k), axis=0)`` of every chart (cosines and sines of the
    angles given), the turn by :func:`turned`'s product."""
    n = len(p_off) - 1
    out = np.zeros((n, 2))
    for k in range(n):
        if p_off[k + 1] == p_off[k]:
            continue
        T = _turned(UV[p_off[k]:p_off[k + 1]], cos[k], sin[k])
        for c in range(2):
            out[k, c] = T[:, c].max() - T[:, c].min()
    return out
