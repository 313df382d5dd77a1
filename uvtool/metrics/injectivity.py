"""Orientation of UV faces judged per chart, as TexMetro counts folds, and a
cheap certificate of injectivity for charts with one boundary loop.

A chart mirrored as a whole is not flipped: within each chart the majority
orientation (by number of faces; ties go to the larger UV area, then to
counter-clockwise) is taken as right, and the faces of the other orientation
are flipped.
"""

from __future__ import annotations

import numba
import numpy as np

from .grid import bin_boxes

__all__ = ["flipped_per_chart", "simple_boundary_loop"]


def flipped_per_chart(area_uv: np.ndarray, labels: np.ndarray, measured: np.ndarray) -> np.ndarray:
    """(m,) bool: faces whose signed UV area opposes their chart's majority.

    Parameters
    ----------
    area_uv : (m,) float64 signed UV areas
    labels : (m,) int64 chart of each face
    measured : (m,) bool faces with a defined orientation (positive 3D and UV area)
    """
    n = int(labels.max()) + 1 if len(labels) else 0
    pos = measured & (area_uv > 0)
    neg = measured & (area_uv < 0)
    n_pos = np.bincount(labels[pos], minlength=n)
    n_neg = np.bincount(labels[neg], minlength=n)
    a_pos = np.bincount(labels[pos], weights=area_uv[pos], minlength=n)
    a_neg = np.bincount(labels[neg], weights=-area_uv[neg], minlength=n)
    chart_negative = (n_neg > n_pos) | ((n_neg == n_pos) & (a_neg > a_pos))
    return np.where(chart_negative[labels], pos, neg)


def simple_boundary_loop(UV: np.ndarray, F: np.ndarray) -> bool:
    """True when the faces' boundary is one closed loop of edges whose UV image
    is a simple polygon (no two edges cross or touch, beyond neighbours sharing
    their endpoint).

    With every face counter-clockwise and of positive UV area this certifies
    the map injective, without the all-pairs face test: the number of
    preimages of a UV point is locally constant off the boundary image, 0 far
    away, and changes by one across a simple boundary curve, so it is at most
    1 everywhere. False means "not certified" (several loops, a pinched or
    self-touching boundary, or a crossing), not "overlapping".

    Parameters
    ----------
    UV : (k, 2) float64
    F : (m, 3) int64 corner indices into UV (shared corners join faces)
    """
    a = F.ravel()
    b = F[:, [1, 2, 0]].ravel()
    n = int(F.max()) + 1 if F.size else 0
    border = _without_twin(np.ascontiguousarray(a, dtype=np.int64), np.ascontiguousarray(b, dtype=np.int64), n)
    if not border.any():
        return False  # closed surface: not a chart with a boundary
    sa, sb = a[border], b[border]
    # One loop: every boundary vertex starts exactly one and ends exactly one boundary edge, and
    # following the edges from one of them visits them all.
    if len(np.unique(sa)) != len(sa) or not np.array_equal(np.sort(sa), np.sort(sb)):
        return False
    nxt = np.full(n, -1, dtype=np.int64)
    nxt[sa] = sb
    if _loop_length(nxt, sa[0]) != len(sa):
        return False
    return not _segments_touch(np.ascontiguousarray(UV, dtype=np.float64), sa, sb)


@numba.njit(cache=True)
def _without_twin(a, b, n):
    """(h,) bool: half-edges ``a[i] -> b[i]`` with no half-edge ``b -> a``
    (half-edges listed per source vertex; linear in the mesh)."""
    h = len(a)
    start = np.zeros(n + 1, np.int64)
    for i in range(h):
        start[a[i] + 1] += 1
    for v in range(n):
        start[v + 1] += start[v]
    fill = start[:-1].copy()
    dst = np.empty(h, np.int64)
    for i in range(h):
        dst[fill[a[i]]] = b[i]
        fill[a[i]] += 1
    out = np.ones(h, np.bool_)
    for i in range(h):
        v, w = b[i], a[i]
        for k in range(start[v], start[v + 1]):
            if dst[k] == w:
                out[i] = False
                break
    return out


@numba.njit(cache=True)
def _loop_length(nxt, start):
    k, v = 1, nxt[start]
    while v != start and k <= len(nxt):
        v = nxt[v]
        k += 1
    return k


@numba.njit(cache=True)
def _orient(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@numba.njit(cache=True)
def _segments_touch(UV, sa, sb):
    """Whether two boundary segments cross or touch (neighbours: whether they fold back
    onto each other). Near-degenerate cases within a relative 1e-12 count as touching."""
    s = len(sa)
    lo_x, lo_y, hi_x, hi_y = 1e300, 1e300, -1e300, -1e300
    for i in range(s):
        for v in (sa[i], sb[i]):
            lo_x, lo_y = min(lo_x, UV[v, 0]), min(lo_y, UV[v, 1])
            hi_x, hi_y = max(hi_x, UV[v, 0]), max(hi_y, UV[v, 1])
    span = max(hi_x - lo_x, hi_y - lo_y)
    if not span > 0:
        return True
    eps = 1e-12 * span * span
    g = max(1, int(np.sqrt(s)))
    cell = span / g * (1 + 1e-9)
    c0 = np.empty((s, 2), np.int64)
    c1 = np.empty((s, 2), np.int64)
    for i in range(s):
        ax, ay, bx, by = UV[sa[i], 0], UV[sa[i], 1], UV[sb[i], 0], UV[sb[i], 1]
        c0[i, 0] = min(int((min(ax, bx) - lo_x) / cell), g - 1)
        c0[i, 1] = min(int((min(ay, by) - lo_y) / cell), g - 1)
        c1[i, 0] = min(int((max(ax, bx) - lo_x) / cell), g - 1)
        c1[i, 1] = min(int((max(ay, by) - lo_y) / cell), g - 1)
    starts, items = bin_boxes(c0, c1, g, g * g)
    for cidx in range(g * g):
        for p in range(starts[cidx], starts[cidx + 1]):
            i = items[p]
            ax, ay, bx, by = UV[sa[i], 0], UV[sa[i], 1], UV[sb[i], 0], UV[sb[i], 1]
            for q in range(p + 1, starts[cidx + 1]):
                j = items[q]
                cx, cy, dx, dy = UV[sa[j], 0], UV[sa[j], 1], UV[sb[j], 0], UV[sb[j], 1]
                if max(ax, bx) < min(cx, dx) or max(cx, dx) < min(ax, bx) or \
                        max(ay, by) < min(cy, dy) or max(cy, dy) < min(ay, by):
                    continue
                if sb[i] == sa[j] or sb[j] == sa[i]:
                    # Neighbours share one endpoint: they touch elsewhere only by folding back
                    # (collinear, pointing the same way from the shared vertex).
                    if sb[i] == sa[j]:
                        px, py, ux, uy, wx, wy = bx, by, ax, ay, dx, dy
                    else:
                        px, py, ux, uy, wx, wy = ax, ay, bx, by, cx, cy
                    if abs(_orient(px, py, ux, uy, wx, wy)) <= eps and \
                            (ux - px) * (wx - px) + (uy - py) * (wy - py) > 0:
                        return True
                    continue
                o1 = _orient(ax, ay, bx, by, cx, cy)
                o2 = _orient(ax, ay, bx, by, dx, dy)
                o3 = _orient(cx, cy, dx, dy, ax, ay)
                o4 = _orient(cx, cy, dx, dy, bx, by)
                if (o1 > eps and o2 > eps) or (o1 < -eps and o2 < -eps):
                    continue
                if (o3 > eps and o4 > eps) or (o3 < -eps and o4 < -eps):
                    continue
                return True  # crossing, touching or collinear overlap (bounding boxes meet)
    return False
