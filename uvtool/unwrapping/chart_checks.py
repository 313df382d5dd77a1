"""Whether a chart can be parametrised and whether a map of it passes.

:func:`is_manifold` and :func:`is_disk` are what libigl's solvers need of a
chart (fed a non-manifold edge or an unused vertex, ``igl.lscm`` was seen to crash
or hang: tests/test_native_guards.py); :func:`chart_ok` is the test every
candidate map (:class:`~uvtool.unwrapping.param.Candidate`) must pass to be kept.
"""

from __future__ import annotations

import numba
import numpy as np

from ..csr import occurrences, outgoing, sort_long_rows
from ..metrics.distortion import pairwise_sum
from .boundary import boundary_loop

__all__ = ["is_manifold", "is_disk", "chart_ok", "MAX_COMPRESSION"]


def _edges(F: np.ndarray):
    """``(n, edges, boundary)``: the vertex count ``F.max() + 1``, the number of undirected
    edges and the boundary half-edges ``(a, b)`` (k, 2) (no face runs ``b -> a``; a
    half-edge from a vertex to itself counts as boundary, an edge of one face), or None
    when a half-edge repeats (inconsistent orientation or a non-manifold edge) or a vertex
    below ``F.max()`` is unused. One numba pass over the half-edges by source vertex (numpy's
    sorts cost 140 µs a call on a chart of a few faces), a hub's row binary-searched."""
    F = np.ascontiguousarray(F, dtype=np.int64)
    if len(F) == 0:
        return None
    ok, n, edges, boundary = _edge_summary(F)
    return (n, edges, boundary) if ok else None


@numba.njit(cache=True, nogil=True)
def _edge_summary(F):  # pragma: no cover - numba
    n = F.max() + 1  # here, not in numpy: a call's overhead is most of it on a chart of a few faces
    start, target = outgoing(F, n)
    sort_long_rows(start, target)
    is_boundary = np.zeros(len(target), np.bool_)
    k = 0
    for v in range(n):
        if start[v + 1] == start[v]:  # an unused vertex
            return False, n, 0, np.zeros((0, 2), np.int64)
        for j in range(start[v], start[v + 1]):
            w = target[j]
            if occurrences(target[start[v]:start[v + 1]], w) > 1:  # a repeated half-edge
                return False, n, 0, np.zeros((0, 2), np.int64)
            is_boundary[j] = w == v or occurrences(target[start[w]:start[w + 1]], v) == 0
            k += is_boundary[j]
    boundary = np.empty((k, 2), np.int64)
    i = 0
    for v in range(n):
        for j in range(start[v], start[v + 1]):
            if is_boundary[j]:
                boundary[i, 0], boundary[i, 1] = v, target[j]
                i += 1
    return True, n, (len(target) + k) // 2, boundary


def is_manifold(F: np.ndarray) -> bool:
    """True when every half-edge appears once, every edge has at most two faces
    and every vertex is used: what libigl's LSCM and SLIM need (fed a
    non-manifold edge or an unused vertex, ``igl.lscm`` was seen to crash or
    hang: tests/test_native_guards.py)."""
    return _edges(F) is not None


def is_disk(V: np.ndarray, F: np.ndarray) -> bool:
    """True for an edge-connected chart that is a topological disk: manifold
    (:func:`is_manifold`), the boundary one simple loop (each boundary vertex
    on exactly two boundary edges, all of them on one cycle), and
    ``V - E + F = 1``. Charts reaching here are edge-connected (grown or split
    along edges); a pinched vertex changes ``V - E + F`` or repeats a boundary
    vertex, so the counts catch it. A lean test (the full topology counts cost
    6 ms a chart); every map is checked for flips and overlaps afterwards anyway.
    """
    edges = _edges(F)
    if edges is None:
        return False
    n, count, boundary = edges
    if not len(boundary):
        return False
    degree = np.bincount(boundary.ravel())
    if (degree[degree > 0] != 2).any():
        return False
    if n - count + len(F) != 1:
        return False
    return len(boundary_loop(F)) == len(boundary)  # one loop holds every boundary edge


MAX_COMPRESSION = 1e4


def chart_ok(candidate, min_area: float = 0.0) -> bool:
    """A chart's map passes when no face with 3D area is flipped, or compressed
    more than :data:`MAX_COMPRESSION` times below the chart's mean UV/3D area
    ratio, or smaller than ``min_area`` once the chart is scaled to UV area =
    3D area (packing would collapse it), and no two of its faces overlap
    (:attr:`~uvtool.unwrapping.param.Candidate.overlap_free`)."""
    areas = np.ascontiguousarray(candidate.double_areas, dtype=np.float64)
    area_3d = np.ascontiguousarray(candidate.chart.area_3d, dtype=np.float64)
    return _areas_ok(areas, area_3d, float(min_area), MAX_COMPRESSION) and candidate.overlap_free


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _areas_ok(double_areas, area_3d, min_area, max_compression):  # pragma: no cover - numba
    """:func:`chart_ok`'s area tests in one call, the mean ratio summed as numpy sums
    (:func:`~uvtool.metrics.distortion.pairwise_sum`: the same decisions as the numpy steps,
    which cost 25 µs a chart). No face with 3D area: the ratio is NaN and nothing fails."""
    q = len(double_areas)
    a = np.empty(q)  # the UV and 3D areas of the faces with 3D area
    w = np.empty(q)
    n = 0
    for f in range(q):
        if area_3d[f] > 0:
            a[n], w[n] = double_areas[f] / 2, area_3d[f]
            if a[n] <= 0:
                return False
            n += 1
    mean_ratio = pairwise_sum(a, 0, n) / pairwise_sum(w, 0, n)
    for i in range(n):
        if a[i] < w[i] * mean_ratio / max_compression or a[i] / mean_ratio < min_area:
            return False
    return True
