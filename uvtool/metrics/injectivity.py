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

from ..csr import occurrences, outgoing, sort_long_rows
from .grid import FaceGrid, bin_boxes, map_grid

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


def certify_injective(T: np.ndarray, corners: np.ndarray, grid: FaceGrid | None = None,
                      eps_rel: float = 1e-12) -> bool:
    """True when the triangles provably have no two interiors that intersect,
    judged from their boundary instead of all candidate pairs.

    Parameters
    ----------
    T : (k, 3, 2) float64
        UV corners of every triangle, each of nonzero area.
    corners : (k, 3) int64
        UV vertex of every corner; triangles listing the same two vertices share
        that edge (equal indices must hold equal UVs).
    grid : FaceGrid, optional
        :func:`~uvtool.metrics.grid.face_grid` of ``T``, if already built.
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
    everywhere. Linear in the triangles (grid-binned segment and point tests).
    A chart mirrored as a whole, several charts, holes and charts nested in
    the holes of others are all certified; flips, pinched vertices, touching
    charts and faces folded over a vertex are not.
    """
    if len(T) == 0:
        return True
    corners = np.asarray(corners, dtype=np.int64)
    UV = np.zeros((int(corners.max()) + 1, 2))
    UV[corners.ravel()] = np.asarray(T, dtype=np.float64).reshape(-1, 2)
    return certify_map(UV, corners, grid, eps_rel)


def certify_map(UV: np.ndarray, F: np.ndarray, grid: FaceGrid | None = None, eps_rel: float = 1e-12) -> bool:
    """:func:`certify_injective` of the triangles ``UV[F]`` (UV (n, 2) float64, F (k, 3)
    int64: triangles that list the same two vertices share that edge), without building
    them; ``grid``: :func:`~uvtool.metrics.grid.map_grid` of ``UV``, ``F``, if built."""
    if len(F) == 0:
        return True
    UV = np.ascontiguousarray(UV, dtype=np.float64)
    C, border = _oriented_boundary(UV, np.ascontiguousarray(F, dtype=np.int64))
    if border is None:
        return False
    f, j = np.divmod(border, 3)
    sa, sb = C[f, j], C[f, (j + 1) % 3]
    if _segments_touch(UV, sa, sb):
        return False
    grid = grid if grid is not None else map_grid(UV, C)
    eps = eps_rel * grid.diag * grid.diag
    return not _midpoints_covered(UV, C, _one_per_loop(C, border, len(UV)), grid.starts, grid.items, grid.origin,
                                  grid.h, grid.nx, grid.ny, eps)


@numba.njit(cache=True, nogil=True)
def _one_per_loop(C, border, n):
    """One boundary half-edge (``3 * face + corner``) of every boundary loop: with (1)-(3)
    of :func:`certify_injective` the loops are disjoint simple curves, so the number of
    triangles just left of a loop is the same all along it, and (4) need test one midpoint
    a loop (testing every one was quadratic on a fan: 40k rim midpoints, each in a grid
    cell that 40k slivers from the hub reach)."""
    nxt = np.full(n, -1, np.int64)  # the boundary half-edge out of each vertex (one, by (2))
    for i in border:
        nxt[C[i // 3, i % 3]] = i
    seen = np.zeros(n, np.bool_)
    out = np.empty(len(border), np.int64)
    k = 0
    for i in border:
        v = C[i // 3, i % 3]
        if seen[v]:
            continue
        out[k] = i
        k += 1
        while not seen[v]:  # walk the loop, marking its vertices
            seen[v] = True
            h = nxt[v]
            v = C[h // 3, (h % 3 + 1) % 3]
    return out[:k]


@numba.njit(cache=True, nogil=True)
def _oriented_boundary(UV, corners):
    """The triangles ``UV[corners]`` made counter-clockwise and their boundary half-edges
    (conditions 1 and 2 of :func:`certify_injective`), linear in the triangles.

    Returns
    -------
    C : (k, 3) int64
        ``corners`` with two corners of every clockwise triangle swapped.
    border : (b,) int64 or None
        Boundary half-edges ``3 * face + corner`` (from ``C[face, corner]`` to the
        next corner); None when a triangle has no area or a condition fails.
    """
    k = len(corners)
    n = len(UV)
    C = np.empty((k, 3), np.int64)
    for f in range(k):
        p, q, r = corners[f, 0], corners[f, 1], corners[f, 2]
        d = (UV[q, 0] - UV[p, 0]) * (UV[r, 1] - UV[p, 1]) - (UV[q, 1] - UV[p, 1]) * (UV[r, 0] - UV[p, 0])
        if not d != 0.0 or not np.isfinite(d):
            return C, None
        C[f, 0] = p
        C[f, 1] = q if d > 0 else r
        C[f, 2] = r if d > 0 else q
    start, dst = outgoing(C, n)  # half-edges listed per source vertex
    sort_long_rows(start, dst)  # a hub's half-edges counted by binary search, not scanned each time
    out_b = np.zeros(n, np.int64)
    in_b = np.zeros(n, np.int64)
    border = np.empty(3 * k, np.int64)
    nb = 0
    for f in range(k):
        for j in range(3):
            a, b = C[f, j], C[f, (j + 1) % 3]
            same = occurrences(dst[start[a]:start[a + 1]], b)
            reverse = occurrences(dst[start[b]:start[b + 1]], a)
            if same > 1 or reverse > 1:
                return C, None  # an edge used twice one way: a fold or a non-manifold edge
            if reverse == 0:
                out_b[a] += 1
                in_b[b] += 1
                border[nb] = 3 * f + j
                nb += 1
    for v in range(n):
        if out_b[v] > 1 or out_b[v] != in_b[v]:
            return C, None  # a pinched vertex: the boundary passes it twice
    return C, border[:nb].copy()  # a copy: the 3k-long scratch is let go


@numba.njit(cache=True, nogil=True)
def _midpoints_covered(UV, C, halfedges, starts, items, origin, h, nx, ny, eps):
    """Whether the midpoint of a half-edge (``3 * face + corner``) lies in a
    (closed, counter-clockwise) triangle other than its own."""
    for i in halfedges:
        f, j = i // 3, i % 3
        p, q = C[f, j], C[f, (j + 1) % 3]
        mx, my = (UV[p, 0] + UV[q, 0]) / 2, (UV[p, 1] + UV[q, 1]) / 2
        cx = min(max(int((mx - origin[0]) / h), 0), nx - 1)
        cy = min(max(int((my - origin[1]) / h), 0), ny - 1)
        cell = cy * nx + cx
        for s in range(starts[cell], starts[cell + 1]):
            g = items[s]
            if g == f:
                continue
            inside = True
            for e in range(3):
                u, w = C[g, e], C[g, (e + 1) % 3]
                if _orient(UV[u, 0], UV[u, 1], UV[w, 0], UV[w, 1], mx, my) < -eps:
                    inside = False
                    break
            if inside:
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
