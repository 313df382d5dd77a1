"""Orientation of UV faces judged per chart, as TexMetro counts folds, and a
linear-time certificate that a layout has no overlaps, from its boundary.

A chart mirrored as a whole is not flipped: within each chart the majority
orientation (by number of faces; ties go to the larger UV area, then to
counter-clockwise) is taken as right, and the faces of the other orientation
are flipped.
"""

from __future__ import annotations

import numba
import numpy as np

from ..csr import by_key, occurrences, sort_long_rows
from .grid import bin_boxes

__all__ = ["flipped_per_chart", "certify_injective", "certify_map"]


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


def certify_injective(T: np.ndarray, corners: np.ndarray, eps_rel: float = 1e-12) -> bool:
    """True when the triangles provably have no two interiors that intersect,
    judged from their boundary instead of all candidate pairs.

    Parameters
    ----------
    T : (k, 3, 2) float64
        UV corners of every triangle, each of nonzero area.
    corners : (k, 3) int64
        UV vertex of every corner; triangles listing the same two vertices share
        that edge (equal indices must hold equal UVs).
    eps_rel : float
        Tolerance relative to the bounding-box diagonal: contacts closer than
        it count as touching.

    Returns
    -------
    bool
        False means "not certified", not "overlapping".

    Notes
    -----
    Every triangle is taken counter-clockwise (a clockwise one with two
    corners swapped). The certificate holds when (1) every edge is used by one
    half-edge (a boundary edge) or by one in each direction, (2) every boundary
    vertex starts one boundary edge and ends one, (3) no two boundary edges
    cross or touch beyond neighbours sharing their endpoint, and (4) the
    midpoint of a boundary edge of every loop lies in no triangle but its own. Then the
    number ``c(p)`` of triangles covering a UV point ``p`` is the sum of the
    winding numbers of the boundary loops around ``p`` (interior edges cancel
    in pairs), so it changes by one across a loop and by nothing elsewhere;
    (1)-(3) make the loops disjoint simple curves. Where ``c`` is largest it
    drops across every loop bounding that region, so the region lies just
    inside (left of) each of them, where (4) found ``c = 1`` (``c`` is the same
    all along the inner side of a loop, so one midpoint a loop tells). Hence ``c <= 1``
    everywhere. Linear in the triangles (grid-binned segment and point tests; the point test bins
    the few midpoints, not the triangles, so it needs no memory beyond them).
    A chart mirrored as a whole, several charts, holes and charts nested in
    the holes of others are all certified; flips, pinched vertices, touching
    charts and faces folded over a vertex are not.
    """
    if len(T) == 0:
        return True
    corners = np.asarray(corners, dtype=np.int64)
    UV = np.zeros((int(corners.max()) + 1, 2))
    UV[corners.ravel()] = np.asarray(T, dtype=np.float64).reshape(-1, 2)
    return certify_map(UV, corners, eps_rel)


def certify_map(UV: np.ndarray, F: np.ndarray, eps_rel: float = 1e-12) -> bool:
    """:func:`certify_injective` of the triangles ``UV[F]`` (UV (n, 2) float64, F (k, 3)
    int64: triangles that list the same two vertices share that edge), without building
    them or binning them: beyond ``UV`` and ``F`` it holds 4-8 bytes a half-edge (the
    rows of half-edges out of each vertex) and the boundary."""
    if len(F) == 0:
        return True
    UV = np.ascontiguousarray(UV, dtype=np.float64)
    F = np.ascontiguousarray(F, dtype=np.int64)
    return certified(UV, F, np.empty(3 * len(F), np.int32 if len(UV) < 2**31 else np.int64), eps_rel)


@numba.njit(cache=True, nogil=True)
def certified(UV, F, target, eps_rel):  # pragma: no cover - numba
    """:func:`certify_map` in one compiled call (``target``: :func:`_oriented_boundary`'s scratch),
    for compiled callers too (:mod:`uvtool.unwrapping.small_charts`)."""
    border = _oriented_boundary(UV, F, target)
    if border is None:
        return False
    if _segments_touch(UV, border[:, 1], border[:, 2]):
        return False
    return not _midpoints_covered(UV, F, border[_one_per_loop(border, len(UV))], eps_rel)


@numba.njit(cache=True, nogil=True)
def _one_per_loop(border, n):
    """Rows of ``border`` (:func:`_oriented_boundary`), one on every boundary loop: with (1)-(3)
    of :func:`certify_injective` the loops are disjoint simple curves, so the number of
    triangles just left of a loop is the same all along it, and (4) need test one midpoint
    a loop (testing every one was quadratic on a fan: 40k rim midpoints, each in a grid
    cell that 40k slivers from the hub reach)."""
    nxt = np.full(n, -1, np.int64)  # the boundary half-edge out of each vertex (one, by (2))
    for i in range(len(border)):
        nxt[border[i, 1]] = i
    seen = np.zeros(n, np.bool_)
    out = np.empty(len(border), np.int64)
    k = 0
    for i in range(len(border)):
        v = border[i, 1]
        if seen[v]:
            continue
        out[k] = i
        k += 1
        while not seen[v]:  # walk the loop, marking its vertices
            seen[v] = True
            v = border[nxt[v], 2]
    return out[:k]


@numba.njit(cache=True, nogil=True, inline="always")
def _ccw_corner(F, ccw, f, j):
    """Corner ``j`` of triangle ``f`` taken counter-clockwise: a clockwise one's second and
    third corners swapped."""
    return F[f, j] if ccw[f] or j == 0 else F[f, 3 - j]


@numba.njit(cache=True, nogil=True)
def _oriented_boundary(UV, F, target):
    """The boundary half-edges of the triangles ``UV[F]``, each taken counter-clockwise
    (conditions 1 and 2 of :func:`certify_injective`), linear in the triangles.

    Parameters
    ----------
    UV : (n, 2) float64
    F : (k, 3) int64
    target : (3k,) int32 or int64
        Scratch for the half-edges' ends, listed by start vertex.

    Returns
    -------
    border : (b, 3) int64 or None
        Face, start and end vertex of every boundary half-edge; None when a triangle
        has no area or a condition fails.
    """
    k = len(F)
    n = len(UV)
    ccw = np.empty(k, np.bool_)
    for f in range(k):
        p, q, r = F[f, 0], F[f, 1], F[f, 2]
        d = (UV[q, 0] - UV[p, 0]) * (UV[r, 1] - UV[p, 1]) - (UV[q, 1] - UV[p, 1]) * (UV[r, 0] - UV[p, 0])
        if not d != 0.0 or not np.isfinite(d):
            return None
        ccw[f] = d > 0
    start = np.zeros(n + 1, np.int64)  # the half-edges out of every vertex: a counting sort by start vertex
    for f in range(k):
        for j in range(3):
            start[F[f, j] + 1] += 1
    for v in range(n):
        start[v + 1] += start[v]
    fill = start[:-1].copy()
    for f in range(k):
        for j in range(3):
            a = _ccw_corner(F, ccw, f, j)
            target[fill[a]] = _ccw_corner(F, ccw, f, (j + 1) % 3)
            fill[a] += 1
    sort_long_rows(start, target)  # a hub's half-edges counted by binary search, not scanned each time
    out_b = np.zeros(n, np.int32)
    in_b = np.zeros(n, np.int32)
    border = np.empty((max(64, k // 16), 3), np.int64)  # grows as needed: a boundary is usually short
    nb = 0
    for f in range(k):
        for j in range(3):
            a, b = _ccw_corner(F, ccw, f, j), _ccw_corner(F, ccw, f, (j + 1) % 3)
            same = occurrences(target[start[a]:start[a + 1]], b)
            reverse = occurrences(target[start[b]:start[b + 1]], a)
            if same > 1 or reverse > 1:
                return None  # an edge used twice one way: a fold or a non-manifold edge
            if reverse == 0:
                if out_b[a] or in_b[b]:
                    return None  # a pinched vertex: the boundary passes it twice
                out_b[a] += 1
                in_b[b] += 1
                if nb == len(border):
                    grown = np.empty((2 * nb, 3), np.int64)
                    grown[:nb] = border
                    border = grown
                border[nb, 0], border[nb, 1], border[nb, 2] = f, a, b
                nb += 1
    for v in range(n):
        if out_b[v] != in_b[v]:
            return None  # a boundary that stops: impossible with (1), kept as a guard
    return border[:nb].copy()


@numba.njit(cache=True, nogil=True)
def _midpoints_covered(UV, F, halfedges, eps_rel):
    """Whether the midpoint of one of ``halfedges`` (rows of :func:`_oriented_boundary`:
    face, start, end) lies in a closed triangle ``UV[F]`` other than its own, within
    ``eps_rel`` of the triangles' bounding-box diagonal (squared: an orientation's units).

    The midpoints (one a boundary loop: few) are binned into a grid of about one a cell
    over their bounding box, and every triangle tests those in its box (widened by
    1e-9 of the diagonal, far beyond rounding): linear in the triangles, with no
    per-triangle memory."""
    q = len(halfedges)
    if q == 0:
        return False
    x0, y0, x1, y1 = 1e300, 1e300, -1e300, -1e300
    for f in range(len(F)):
        for j in range(3):
            x0, x1 = min(x0, UV[F[f, j], 0]), max(x1, UV[F[f, j], 0])
            y0, y1 = min(y0, UV[F[f, j], 1]), max(y1, UV[F[f, j], 1])
    diag = np.hypot(x1 - x0, y1 - y0)
    if diag == 0.0:
        diag = 1.0
    eps = eps_rel * diag * diag
    margin = 1e-9 * diag  # a midpoint within rounding of a triangle's box is tested against it
    mx = np.empty(q)
    my = np.empty(q)
    for i in range(q):
        p, r = halfedges[i, 1], halfedges[i, 2]
        mx[i], my[i] = (UV[p, 0] + UV[r, 0]) / 2, (UV[p, 1] + UV[r, 1]) / 2
    ox, oy = mx.min(), my.min()
    g = max(1, int(np.sqrt(q)))
    h = max(mx.max() - ox, my.max() - oy, diag * 1e-9) / g * (1 + 1e-9)
    cell = np.empty(q, np.int64)
    for i in range(q):
        cell[i] = min(int((my[i] - oy) / h), g - 1) * g + min(int((mx[i] - ox) / h), g - 1)
    starts, items = by_key(cell, g * g)
    for f in range(len(F)):
        a, b, c = F[f, 0], F[f, 1], F[f, 2]
        lx, hx = min(UV[a, 0], UV[b, 0], UV[c, 0]) - margin, max(UV[a, 0], UV[b, 0], UV[c, 0]) + margin
        ly, hy = min(UV[a, 1], UV[b, 1], UV[c, 1]) - margin, max(UV[a, 1], UV[b, 1], UV[c, 1]) + margin
        cx0, cx1 = int((lx - ox) / h), int((hx - ox) / h)
        cy0, cy1 = int((ly - oy) / h), int((hy - oy) / h)
        if hx < ox or hy < oy or cx0 >= g or cy0 >= g:
            continue
        d = (UV[b, 0] - UV[a, 0]) * (UV[c, 1] - UV[a, 1]) - (UV[b, 1] - UV[a, 1]) * (UV[c, 0] - UV[a, 0])
        if d < 0:
            b, c = c, b
        for cy in range(max(cy0, 0), min(cy1, g - 1) + 1):
            for cx in range(max(cx0, 0), min(cx1, g - 1) + 1):
                for s in range(starts[cy * g + cx], starts[cy * g + cx + 1]):
                    i = items[s]
                    if halfedges[i, 0] == f or mx[i] < lx or mx[i] > hx or my[i] < ly or my[i] > hy:
                        continue
                    if _orient(UV[a, 0], UV[a, 1], UV[b, 0], UV[b, 1], mx[i], my[i]) >= -eps and \
                            _orient(UV[b, 0], UV[b, 1], UV[c, 0], UV[c, 1], mx[i], my[i]) >= -eps and \
                            _orient(UV[c, 0], UV[c, 1], UV[a, 0], UV[a, 1], mx[i], my[i]) >= -eps:
                        return True
    return False


@numba.njit(cache=True, nogil=True)
def _orient(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@numba.njit(cache=True, nogil=True)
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
