"""Exact detection of UV faces that overlap with positive area.

Two triangles *overlap* when their interiors intersect: a shared edge or
vertex, or touching along a line, does not count. Candidates come from a
uniform grid over the UV bounding box (cell size about twice the median face
extent); a pair is examined only in the grid cell that holds the lower-left
corner of the intersection of the two bounding boxes, so each pair is seen
once. A candidate is confirmed by the separating-axis test on the six edge
normals (a gap of at most ``eps`` separates), and its intersection area is
computed exactly by clipping one triangle against the other.

Time is O(m + c) for m faces and c candidate pairs (bounding boxes that
overlap; each cell's boxes run by lower x, so a crowded cell costs its pairs
that overlap in x); memory O(m + cells). A full count stops counting at
:data:`PAIR_BUDGET` overlapping pairs (or one per face, if more) and goes on only
to find which faces overlap, passing over the pairs of two faces already known
to: the number of pairs grows as the square of the faces where many overlap many,
and past the budget it is reported as a lower bound. Up to :data:`FEW_FACES` faces
every pair is examined instead, with the same test and no grid. When the faces' shared corners are given, a
layout proved injective by its boundary (:mod:`uvtool.metrics.injectivity`)
costs O(m) with no candidate pairs at all. The loops are compiled with numba.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from ..grouping import weld_exact
from .grid import FaceGrid, face_boxes, face_grid, sort_cells
from .injectivity import certified, certify_injective, certify_map

__all__ = ["Overlaps", "find_overlaps", "map_overlaps", "overlap_free", "triangle_overlap_area", "PAIR_BUDGET"]


@dataclass(frozen=True)
class Overlaps:
    """Result of :func:`find_overlaps`.

    Attributes
    ----------
    pairs : int
        Face pairs whose interiors intersect.
    area : float
        Sum over those pairs of the area of the intersection.
    per_face : (m,) int64
        Number of faces each face overlaps.
    complete : bool
        False when the count stopped at its budget (:data:`PAIR_BUDGET`): ``pairs``
        and ``per_face`` are then lower bounds and ``area`` is the part counted, while
        ``per_face > 0`` still marks exactly the faces that overlap.
    """

    pairs: int
    area: float
    per_face: np.ndarray
    complete: bool = True


@numba.njit(cache=True, nogil=True)
def _separated(A, B, eps):
    """True if an edge normal of A or B separates the triangles (gap >= -eps)."""
    for tri in range(2):
        P = A if tri == 0 else B
        for e in range(3):
            x0, y0 = P[e, 0], P[e, 1]
            x1, y1 = P[(e + 1) % 3, 0], P[(e + 1) % 3, 1]
            nx, ny = y1 - y0, x0 - x1
            norm = np.sqrt(nx * nx + ny * ny)
            if norm == 0.0:
                continue
            nx /= norm
            ny /= norm
            amin = 1e300
            amax = -1e300
            bmin = 1e300
            bmax = -1e300
            for k in range(3):
                pa = A[k, 0] * nx + A[k, 1] * ny
                pb = B[k, 0] * nx + B[k, 1] * ny
                amin = min(amin, pa)
                amax = max(amax, pa)
                bmin = min(bmin, pb)
                bmax = max(bmax, pb)
            if amax <= bmin + eps or bmax <= amin + eps:
                return True
    return False


@numba.njit(cache=True, nogil=True)
def _clip_area(A, B):
    """Area of the intersection of triangles A and B (Sutherland-Hodgman)."""
    poly = np.empty((12, 2))
    out = np.empty((12, 2))
    n = 3
    for k in range(3):
        poly[k, 0] = A[k, 0]
        poly[k, 1] = A[k, 1]
    orient = (B[1, 0] - B[0, 0]) * (B[2, 1] - B[0, 1]) - (B[1, 1] - B[0, 1]) * (B[2, 0] - B[0, 0])
    sign = 1.0 if orient > 0 else -1.0
    for e in range(3):
        ax, ay = B[e, 0], B[e, 1]
        bx, by = B[(e + 1) % 3, 0], B[(e + 1) % 3, 1]
        m = 0
        for i in range(n):
            px, py = poly[i, 0], poly[i, 1]
            qx, qy = poly[(i + 1) % n, 0], poly[(i + 1) % n, 1]
            dp = sign * ((bx - ax) * (py - ay) - (by - ay) * (px - ax))
            dq = sign * ((bx - ax) * (qy - ay) - (by - ay) * (qx - ax))
            if dp >= 0:
                out[m, 0] = px
                out[m, 1] = py
                m += 1
            if (dp >= 0) != (dq >= 0):
                t = dp / (dp - dq)
                out[m, 0] = px + t * (qx - px)
                out[m, 1] = py + t * (qy - py)
                m += 1
        n = m
        for i in range(n):
            poly[i, 0] = out[i, 0]
            poly[i, 1] = out[i, 1]
        if n == 0:
            return 0.0
    area = 0.0
    for i in range(n):
        j = (i + 1) % n
        area += poly[i, 0] * poly[j, 1] - poly[j, 0] * poly[i, 1]
    return abs(area) / 2.0


@numba.njit(cache=True, nogil=True)
def _overlap(T, lo, hi, i, j, eps, A, B):
    """Whether faces i and j overlap (neither their boxes are apart nor an edge normal
    separates them); their corners left in A, B (3, 2) scratch."""
    if lo[i, 0] >= hi[j, 0] - eps or lo[j, 0] >= hi[i, 0] - eps:
        return False
    if lo[i, 1] >= hi[j, 1] - eps or lo[j, 1] >= hi[i, 1] - eps:
        return False
    for k in range(3):
        A[k, 0] = T[i, k, 0]
        A[k, 1] = T[i, k, 1]
        B[k, 0] = T[j, k, 0]
        B[k, 1] = T[j, k, 1]
    return not _separated(A, B, eps)


@numba.njit(cache=True, nogil=True)
def _pair(T, lo, hi, i, j, eps, A, B):
    """Intersection area of faces i and j, or -1 when they do not overlap; A, B (3, 2) scratch."""
    if not _overlap(T, lo, hi, i, j, eps, A, B):
        return -1.0
    return _clip_area(A, B)


@numba.njit(cache=True, nogil=True)
def _scan(T, lo, hi, c0, c1, cell_start, cell_items, origin, h, nx, eps, per_face, stop, weight, flag_rest):
    """Count the overlapping pairs, their area and each face's pairs in ``per_face``;
    each cell's boxes ascending by lower x (:func:`~uvtool.metrics.grid.face_grid`'s).
    Face ``i`` stands for ``weight[i]`` identical copies (all 1 when ``weight`` is empty):
    a pair counts ``weight[i] * weight[j]`` times. Returns ``(pairs, area, complete)``.

    With ``stop`` > 0 the count ends (``complete`` False) once that many distinct pairs
    are found: the scan returns (a yes/no question, ``stop`` 1), or with ``flag_rest``
    goes on through the remaining pairs only to find which faces overlap: a pair whose
    two faces are known to overlap is passed over unexamined, any other is tested, and
    one that overlaps is counted without its area, so ``pairs`` and ``per_face`` are then
    lower bounds and ``per_face > 0`` exactly the faces that overlap."""
    pairs = 0
    found = 0
    area = 0.0
    counting = True
    unit = len(weight) == 0
    A = np.empty((3, 2))
    B = np.empty((3, 2))
    ncells = len(cell_start) - 1
    for cell in range(ncells):
        s, e = cell_start[cell], cell_start[cell + 1]
        cx, cy = cell % nx, cell // nx
        for a in range(s, e):
            i = cell_items[a]
            for b in range(a + 1, e):
                j = cell_items[b]
                if lo[j, 0] >= hi[i, 0] - eps:  # this box and the cell's later ones start right of i's
                    break  # (a sweep: _overlap's first test)
                if not counting and per_face[i] > 0 and per_face[j] > 0:
                    continue
                # Examine the pair only in the cell of the lower-left corner of the box intersection.
                ox = min(max(int((max(lo[i, 0], lo[j, 0]) - origin[0]) / h), max(c0[i, 0], c0[j, 0])),
                         min(c1[i, 0], c1[j, 0]))
                oy = min(max(int((max(lo[i, 1], lo[j, 1]) - origin[1]) / h), max(c0[i, 1], c0[j, 1])),
                         min(c1[i, 1], c1[j, 1]))
                if ox != cx or oy != cy:
                    continue
                if counting:
                    x = _pair(T, lo, hi, i, j, eps, A, B)
                    if x < 0:
                        continue
                elif not _overlap(T, lo, hi, i, j, eps, A, B):
                    continue
                wi, wj = (1, 1) if unit else (weight[i], weight[j])
                pairs += wi * wj
                per_face[i] += wj
                per_face[j] += wi
                if counting:
                    area += x * (wi * wj)
                    found += 1
                    if stop > 0 and found >= stop:
                        if not flag_rest:
                            return pairs, area, False
                        counting = False
    return pairs, area, counting


@numba.njit(cache=True, nogil=True)
def _self_pairs(T, lo, hi, weight, eps, per_face):  # pragma: no cover - numba
    """The pairs among the ``weight[i]`` identical copies of each face ``i``: all of them
    overlap when the face overlaps itself (it has an interior wider than ``eps``), each
    by the face's area as :func:`_pair` measures it."""
    pairs = 0
    area = 0.0
    A = np.empty((3, 2))
    B = np.empty((3, 2))
    for i in range(len(weight)):
        w = weight[i]
        if w < 2:
            continue
        x = _pair(T, lo, hi, i, i, eps, A, B)
        if x < 0:
            continue
        pairs += w * (w - 1) // 2
        area += x * (w * (w - 1) // 2)
        per_face[i] += w - 1
    return pairs, area


FEW_FACES = 48  # up to this many faces every pair is examined (1,128 pairs): building a grid costs more


@numba.njit(cache=True, nogil=True)
def _few(T, eps_rel, per_face, stop):  # pragma: no cover - numba
    """:func:`_scan` of faces ``T`` (k, 3, 2) all in one cell, every pair examined, with the
    tolerance ``eps_rel`` times the diagonal of their bounding box (1 when it is a point): one
    call, as charts' validity tests ask it of thousands of small charts (the numpy set-up
    around :func:`_scan` cost 50 µs a call)."""
    k = len(T)
    lo, hi = face_boxes(T)
    x0, y0, x1, y1 = np.inf, np.inf, -np.inf, -np.inf
    for f in range(k):
        x0, y0 = min(x0, lo[f, 0]), min(y0, lo[f, 1])
        x1, y1 = max(x1, hi[f, 0]), max(y1, hi[f, 1])
    diag = np.hypot(x1 - x0, y1 - y0)
    if diag == 0.0:
        diag = 1.0
    cell = np.zeros((k, 2), np.int64)
    start, items = np.array([0, k]), np.arange(k)
    sort_cells(start, items, lo)  # one cell, its boxes by lower x as _scan's sweep needs
    return _scan(T, lo, hi, cell, cell, start, items, np.array([x0, y0]), 1.0, 1, eps_rel * diag, per_face, stop,
                 np.zeros(0, np.int64), False)


def find_overlaps(T: np.ndarray, valid: np.ndarray, corners: np.ndarray | None = None,
                  eps_rel: float = 1e-12, stop: int = 0) -> Overlaps:
    """Find face pairs whose UV interiors intersect.

    Parameters
    ----------
    T : (m, 3, 2) float64
        UV corners of every face.
    valid : (m,) bool
        Faces to consider (finite UVs and positive UV area).
    corners : (m, 3) int64, optional
        UV vertex of every corner: faces that list the same two vertices share
        that edge (equal indices must hold equal UVs, e.g. exactly welded UVs).
        With it, a layout that :func:`~uvtool.metrics.injectivity.certify_injective`
        proves free of overlaps skips the pairwise scan (linear instead of
        the candidate pairs; the answer is the same).
    eps_rel : float
        Separation tolerance, relative to the UV bounding-box diagonal.
    stop : int
        Stop counting once this many pairs are found (0: count them all, up to
        the budget, :data:`PAIR_BUDGET`). A chart's validity test asks only
        whether there is one: an overlapping map of a 4,000-face CAD chart has
        150,000 pairs (0.14 s to count).

    Returns
    -------
    Overlaps
        With ``stop``, at most ``stop`` pairs and their area and faces (``complete``
        False if it stopped there).
    """
    m = len(T)
    per_face = np.zeros(m, dtype=np.int64)
    idx = np.flatnonzero(valid)
    if len(idx) < 2:
        return Overlaps(0, 0.0, per_face)
    every = len(idx) == m  # the usual case: no copy of the corners (63 MB at 1.3M faces)
    Tv = np.ascontiguousarray(T if every else T[idx], dtype=np.float64)
    if len(idx) <= FEW_FACES:  # every pair examined, no grid built
        local = per_face if every else np.zeros(len(idx), dtype=np.int64)
        pairs, area, _ = _few(Tv, eps_rel, local, stop)
        if not every:
            per_face[idx] = local
        return Overlaps(int(pairs), float(area), per_face)
    if corners is not None:
        corners = np.asarray(corners, dtype=np.int64)
        if certify_injective(Tv, corners if every else corners[idx], eps_rel):
            return Overlaps(0, 0.0, per_face)
    return _scanned(Tv, face_grid(Tv), eps_rel, stop, per_face, None if every else idx)


def map_overlaps(UV: np.ndarray, F: np.ndarray, valid: np.ndarray, eps_rel: float = 1e-12, stop: int = 0) -> Overlaps:
    """``find_overlaps(UV[F], valid, corners=F, eps_rel, stop)``, the triangles ``UV[F]`` built
    only if the boundary certificate fails (48 bytes a face: 63 MB and 0.1-0.2 s at 1.3M
    faces). ``UV`` (n, 2) float64, ``F`` (m, 3) int64: faces that list the same two
    vertices share that edge (welded UVs)."""
    m = len(F)
    per_face = np.zeros(m, dtype=np.int64)
    idx = np.flatnonzero(valid)
    if len(idx) <= FEW_FACES:
        few = find_overlaps(UV[F[idx]], np.ones(len(idx), dtype=bool), None, eps_rel, stop)
        per_face[idx] = few.per_face
        return Overlaps(few.pairs, few.area, per_face)
    every = len(idx) == m
    UV = np.ascontiguousarray(UV, dtype=np.float64)
    Fv = np.ascontiguousarray(F if every else F[idx], dtype=np.int64)
    if certify_map(UV, Fv, eps_rel):
        return Overlaps(0, 0.0, per_face)
    Tv = np.ascontiguousarray(UV[Fv])
    return _scanned(Tv, face_grid(Tv), eps_rel, stop, per_face, None if every else idx)


def _scanned(Tv: np.ndarray, grid: FaceGrid, eps_rel: float, stop: int, per_face: np.ndarray,
             idx: np.ndarray | None) -> Overlaps:
    """The grid scan of the triangles ``Tv`` (the faces ``idx`` of ``per_face``'s, or all).

    Where the grid's cells hold more than :data:`CROWDED` candidate pairs a face, copies of
    one triangle (the same corners in the same order) are looked for first (every face of a
    mesh given the whole texture, or parts sharing one set of UVs: candidate pairs grow as
    the square of the copies) and each distinct triangle is scanned once, standing for its
    copies: the same pairs and per-face counts, the area summed in another order.

    A full count (``stop`` 0) stops counting at :data:`PAIR_BUDGET` distinct pairs or one
    per face, whichever is more, and then only flags the faces that overlap."""
    local = per_face if idx is None else np.zeros(len(idx), dtype=np.int64)
    eps = eps_rel * grid.diag
    budget = stop or max(PAIR_BUDGET, len(Tv))
    cells = np.diff(grid.starts)
    weight, copy_of, g, T = np.zeros(0, np.int64), None, grid, Tv
    if stop == 0 and float((cells * (cells - 1)).sum()) / 2 > CROWDED * len(Tv):
        first, copies = weld_exact(Tv.reshape(len(Tv), 6))
        if len(first) < len(Tv):
            T = np.ascontiguousarray(Tv[first])
            weight = np.bincount(copies, minlength=len(first)).astype(np.int64)
            g, copy_of = face_grid(T), copies
    counts = local if copy_of is None else np.zeros(len(T), dtype=np.int64)
    pairs, area, complete = _scan(T, g.lo, g.hi, g.c0, g.c1, g.starts, g.items, g.origin, g.h, g.nx, eps, counts,
                                  budget, weight, stop == 0)
    if copy_of is not None:
        same, same_area = _self_pairs(T, g.lo, g.hi, weight, eps, counts)
        pairs, area = pairs + same, area + same_area
        local[:] = counts[copy_of]
    if idx is not None:
        per_face[idx] = local
    return Overlaps(int(pairs), float(area), per_face, complete)


CROWDED = 32  # candidate pairs a face in the grid's cells beyond which copies of one triangle are merged first
# Distinct overlapping pairs a full count examines one by one, or one per face if that is more (~0.7 s a
# million): counting every pair where many faces overlap many grows as the square of the faces (the parts of
# a kitbashed mesh under one spherical projection: 17M pairs, 13 s; 20k distinct triangles stacked: 210M,
# 47 s), while a layout stacked in two (mirrored halves: each face on its twin) has half a pair a face.
PAIR_BUDGET = 1_000_000


def overlap_free(UV: np.ndarray, F: np.ndarray, eps_rel: float = 1e-12) -> bool:
    """Whether no two faces ``F`` (q, 3) of the map ``UV`` (p, 2) overlap: ``find_overlaps(UV[F],
    every face, corners=F, stop=1).pairs == 0``, in one call up to :data:`FEW_FACES` faces
    (a chart's validity test, asked of every candidate map: the set-up around the scan cost
    30 µs a chart)."""
    if len(F) <= FEW_FACES:
        return bool(_few_free(np.ascontiguousarray(UV, dtype=np.float64), np.ascontiguousarray(F, dtype=np.int64),
                              eps_rel))
    return map_overlaps(UV, F, np.ones(len(F), dtype=bool), eps_rel, stop=1).pairs == 0


@numba.njit(cache=True, nogil=True)
def _few_free(UV, F, eps_rel):  # pragma: no cover - numba
    """:func:`overlap_free` of a few faces: the boundary certificate first
    (:func:`~uvtool.metrics.injectivity.certified`, which proves it in linear time: 5 against
    17 µs on the merge trials of a kitbashed mesh, 15 faces on average; where it holds, the
    pairwise test finds no pair, as :func:`find_overlaps` relies on above FEW_FACES), else
    every pair examined."""
    q = F.shape[0]
    if certified(UV, F, np.empty(3 * q, np.int32), eps_rel):
        return True
    T = np.empty((q, 3, 2))
    for f in range(q):
        for k in range(3):
            T[f, k, 0], T[f, k, 1] = UV[F[f, k], 0], UV[F[f, k], 1]
    return _few(T, eps_rel, np.zeros(q, np.int64), 1)[0] == 0


def triangle_overlap_area(A: np.ndarray, B: np.ndarray) -> float:
    """Area of the intersection of two triangles (3, 2) (0 if they only touch)."""
    return float(_clip_area(np.asarray(A, dtype=np.float64), np.asarray(B, dtype=np.float64)))
