"""Chart segmentation: grow charts over the surface by normal deviation.

A chart grows from a seed face across edges shared by exactly two faces,
taking a neighbour while the angle between its normal and the chart's
area-weighted mean normal stays within ``angle_limit``. Charts never cross
non-manifold edges, edges of orientation conflicts, and (with
``respect_seams``) existing UV seams and sharp edges (dihedral angle above
``angle_limit``). Seeds are taken in order of decreasing face area.

On a rough surface (scans, noise; :mod:`.roughness`) charts grow on
smoothed normals instead of the faces' own.

Grown charts have saw-tooth borders (a face joins whichever chart reaches it
first). Border smoothing then moves every face with two or three edge
neighbours in one other chart into it, while its normal stays within
``angle_limit`` of that chart's, until nothing moves (at most 10 rounds); such
a face has at most one neighbour left in its own chart, so no chart is cut in
two. On the benchmark meshes this shortens seams by 3-21% (kitten 31.3 -> 27.6,
armadillo 59.7 -> 53.3, skull 61.1 -> 53.9, mountain 23.4 -> 18.5, as
``seams.length_normalized``) at equal L2 and utilization within +-0.03.

Every border between two charts is then redrawn along a minimum cut
(:mod:`.borders`): shorter and straighter, each face within
:func:`relaxed_limit` of its chart's normal; teeth several faces deep (long
thin triangles) and small charts inside a neighbour's band go.

Charts of fewer than 20 faces are then merged into the neighbour they share
most edges with, if all their faces lie within :func:`relaxed_limit`
(``angle_limit + 20`` degrees, at most 80) of its normal. Because every face of a chart lies within less
than 90 degrees of the chart's normal, the orthographic projection of the chart onto the plane
perpendicular to that normal reverses no face: a flip-free starting point
(and fallback) for every parametrisation. (Grown on smoothed normals, a rough
face may lie further from it; such a chart fails the checks and is split, down
to single faces if need be.)

The mesh is first welded (exactly equal positions are one vertex), so files
that store split vertices segment like shared ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from ..seams import uv_charts
from ..connectivity import EdgeTopology, Topology, edge_topology, topology
from ..geometry import cross_normals, group_normals
from ..grouping import compact_labels
from ..metrics.distortion import pairwise_sum
from ..radix import stable_argsort
from .borders import straighten_borders
from .roughness import growth_normals

__all__ = ["ChartSet", "ChartMesh", "segment", "relaxed_limit", "chart_meshes", "chart_areas", "mean_normal",
           "face_adjacency", "merge_fragments"]


@dataclass(frozen=True)
class ChartSet:
    """Faces grouped into charts.

    Attributes
    ----------
    labels : (m,) int64
        Chart of every face, 0..count-1.
    count : int
    normals : (count, 3) float64
        Unit area-weighted mean normal of every chart (of the faces' own normals).
    roughness : float
        :func:`~uvtool.unwrapping.roughness.roughness` of the roughest connected part of at least
        :data:`~uvtool.unwrapping.roughness.ROUGH_MIN_FACES` faces (of the roughest part when none is that
        large), degrees.
    smoothing : int
        Rounds of normal smoothing the rough parts' charts grew on (0: every
        chart grew on the faces' own normals).
    rough_faces : (m,) bool, optional
        The faces of the parts judged rough
        (:func:`~uvtool.unwrapping.roughness.growth_normals`).
    """

    labels: np.ndarray
    count: int
    normals: np.ndarray
    roughness: float = 0.0
    smoothing: int = 0
    rough_faces: np.ndarray | None = None


def face_adjacency(Fw: np.ndarray, blocked_edges: np.ndarray | None = None,
                   et: EdgeTopology | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Faces joined across manifold, consistently oriented edges, as CSR.

    Parameters
    ----------
    Fw : (m, 3) int64 faces over welded vertices
    blocked_edges : (e,) bool over ``edge_topology(Fw).edges``, optional
        Edges that must not be crossed.
    et : EdgeTopology, optional
        ``edge_topology(Fw)``, if already built.

    Returns
    -------
    start : (m + 1,) int64
    neighbours : (k,) int64
        The faces next to face ``f`` are ``neighbours[start[f]:start[f + 1]]``.
    """
    et = et or edge_topology(Fw)
    blocked = np.zeros(0, np.bool_) if blocked_edges is None else np.ascontiguousarray(blocked_edges, dtype=np.bool_)
    return _adjacency(np.ascontiguousarray(Fw, dtype=np.int64), et.he_edge, et.he_first, et.count, blocked)


@numba.njit(cache=True, nogil=True)
def _adjacency(Fw, he_edge, he_first, count, blocked):  # pragma: no cover - numba
    """:func:`face_adjacency` by counting, with no half-edge-sized temporaries: every
    half-edge ``h`` of a two-face edge that is not its edge's first, runs against it and is
    not blocked (``blocked`` empty: none is) joins face ``h // 3`` and the first's face;
    each face lists first the faces its own such half-edges reach, then those reaching it,
    each in half-edge order (what :func:`~uvtool.csr.both_ways` of the pairs gives)."""
    m = len(Fw)
    check = len(blocked) > 0
    start = np.zeros(m + 1, np.int64)
    own = np.zeros(m, np.int64)
    for h in range(3 * m):
        h0, e = he_first[h], he_edge[h]
        if count[e] != 2 or h == h0 or Fw[h // 3, h % 3] == Fw[h0 // 3, h0 % 3] or (check and blocked[e]):
            continue  # opposite directions only: consistently wound
        start[h // 3 + 1] += 1
        start[h0 // 3 + 1] += 1
        own[h // 3] += 1
    for f in range(m):
        start[f + 1] += start[f]
    mine = start[:-1].copy()
    theirs = mine + own
    nbr = np.empty(start[m], np.int64)
    for h in range(3 * m):
        h0, e = he_first[h], he_edge[h]
        if count[e] != 2 or h == h0 or Fw[h // 3, h % 3] == Fw[h0 // 3, h0 % 3] or (check and blocked[e]):
            continue  # the first loop's test, written out again: as a shared helper the kernel ran 2x slower
        a, b = h // 3, h0 // 3
        nbr[mine[a]] = b
        mine[a] += 1
        nbr[theirs[b]] = a
        theirs[b] += 1
    return start, nbr


@numba.njit(cache=True)
def _grow(start, nbr, normals, areas, seeds, cos_limit, labels):
    count = 0
    queue = np.empty(len(labels), dtype=np.int64)
    for seed in seeds:
        if labels[seed] >= 0:
            continue
        labels[seed] = count
        nx, ny, nz = normals[seed, 0] * areas[seed], normals[seed, 1] * areas[seed], normals[seed, 2] * areas[seed]
        head, tail = 0, 1
        queue[0] = seed
        while head < tail:
            f = queue[head]
            head += 1
            norm = np.sqrt(nx * nx + ny * ny + nz * nz)
            if norm == 0.0:
                norm = 1.0
            for k in range(start[f], start[f + 1]):
                g = nbr[k]
                if labels[g] >= 0:
                    continue
                dot = (normals[g, 0] * nx + normals[g, 1] * ny + normals[g, 2] * nz) / norm
                if dot >= cos_limit:
                    labels[g] = count
                    nx += normals[g, 0] * areas[g]
                    ny += normals[g, 1] * areas[g]
                    nz += normals[g, 2] * areas[g]
                    queue[tail] = g
                    tail += 1
        count += 1
    return count


@numba.njit(cache=True)
def _smooth_borders(start, nbr, normals, areas, labels, count, cos_limit, passes):
    """Move every border face that has two or three edge neighbours in one other
    chart into that chart, while its normal stays within the limit of that
    chart's mean normal; repeat until nothing moves (at most ``passes``).

    A face moved has at most one neighbour left in its own chart, so no chart
    is cut in two (a chart of that one face disappears). Returns the moves."""
    sums = np.zeros((count, 3))
    for f in range(len(labels)):
        c = labels[f]
        for k in range(3):
            sums[c, k] += normals[f, k] * areas[f]
    moved = 0
    for _ in range(passes):
        changed = 0
        for f in range(len(labels)):
            own = labels[f]
            best, hits = -1, 0
            for a in range(start[f], start[f + 1]):
                c = labels[nbr[a]]
                if c == own:
                    continue
                n = 0
                for b in range(start[f], start[f + 1]):
                    if labels[nbr[b]] == c:
                        n += 1
                if n > hits:
                    best, hits = c, n
            if hits < 2:
                continue
            norm = np.sqrt(sums[best, 0] ** 2 + sums[best, 1] ** 2 + sums[best, 2] ** 2)
            if norm == 0.0:
                continue
            dot = (normals[f, 0] * sums[best, 0] + normals[f, 1] * sums[best, 1] + normals[f, 2] * sums[best, 2]) / norm
            if dot < cos_limit:
                continue
            for k in range(3):
                sums[own, k] -= normals[f, k] * areas[f]
                sums[best, k] += normals[f, k] * areas[f]
            labels[f] = best
            changed += 1
        moved += changed
        if changed == 0:
            break
    return moved


def segment(
    V: np.ndarray,
    F: np.ndarray,
    angle_limit: float = 45.0,
    uv=None,
    respect_seams: bool = False,
    topo: Topology | None = None,
) -> ChartSet:
    """Grow charts by normal deviation (see the module docstring).

    Parameters
    ----------
    V : (n, 3) float64
    F : (m, 3) int64
    angle_limit : float
        Degrees, in (0, 90).
    uv : UVSet, optional
        Existing UVs, whose seams charts keep when ``respect_seams``.
    respect_seams : bool
        Keep existing UV seams and sharp edges as chart borders.
    topo : Topology, optional
        ``topology(V, F)``, if already built.

    Returns
    -------
    ChartSet
    """
    if not 0.0 < angle_limit < 90.0:
        raise ValueError("angle_limit must be between 0 and 90 degrees")
    topo = topo or topology(V, F)
    Fw, et = topo.Fw, topo.edges
    unit = cross_normals(V, F)  # made unit in place: one (m, 3) array, not two
    areas = np.sqrt(np.einsum("ij,ij->i", unit, unit))
    np.divide(unit, areas[:, None], out=unit, where=areas[:, None] > 0)
    unit[~(areas > 0)] = 0.0
    blocked = None
    if respect_seams:
        he = np.arange(3 * len(F))
        h0 = et.he_first
        sharp_he = (unit[he // 3] * unit[h0 // 3]).sum(axis=1) < np.cos(np.radians(angle_limit))
        blocked = np.zeros(len(et.edges), dtype=bool)
        blocked[et.he_edge[sharp_he & (he != h0)]] = True
        if uv is not None:
            # uv_charts uses the same weld, so its seam edges are pairs of the same welded ids.
            seams = uv_charts(topo, uv).seam_edges
            n_w = int(Fw.max()) + 1
            edges = et.edges.astype(np.int64)  # int32: keys need int64
            blocked |= np.isin(edges[:, 0] * n_w + edges[:, 1], seams[:, 0] * n_w + seams[:, 1])
    start, nbr = face_adjacency(Fw, blocked, et)
    grow_on, rough_faces, smoothing, rough = growth_normals(start, nbr, unit, areas, topo.parts)
    labels = np.full(len(F), -1, dtype=np.int64)
    seeds = stable_argsort(-areas)  # the largest face first, ties in face order
    count = _grow(start, nbr, grow_on, areas, seeds, float(np.cos(np.radians(angle_limit))), labels)
    if BORDER_PASSES:
        _smooth_borders(start, nbr, grow_on, areas, labels, count, float(np.cos(np.radians(angle_limit))), BORDER_PASSES)
        _, labels = compact_labels(labels)  # charts emptied by the moves
        count = int(labels.max()) + 1 if len(labels) else 0
    relaxed = relaxed_limit(angle_limit)
    labels, _ = straighten_borders(labels, start, nbr, Fw, V[topo.weld_first], grow_on, areas,
                                   float(np.cos(np.radians(relaxed))))
    count = int(labels.max()) + 1 if len(labels) else 0
    labels, count = merge_fragments(labels, count, start, nbr, grow_on, areas, relaxed)
    return ChartSet(labels, count, _chart_normals(labels, count, unit, areas), round(rough, 2), smoothing,
                    rough_faces)


BORDER_PASSES = 10  # rounds of moving border teeth to the chart they stick into (0: off)


def relaxed_limit(angle_limit: float) -> float:
    """Degrees a face may lie from its chart's mean normal once charts are grown: 20 beyond the
    angle limit, at most 80 (the in-cone projection stays flip-free below 90). Border redrawing
    (:mod:`.borders`), fragment merging and chart merging (:mod:`.merging`) keep to it."""
    return min(angle_limit + 20.0, 80.0)


def _chart_normals(labels, count, unit, areas):
    """:func:`~uvtool.geometry.group_normals`, +z where the normals cancel."""
    n = group_normals(labels, count, unit, areas)
    n[~n.any(axis=1)] = (0.0, 0.0, 1.0)
    return n


def _entries(faces: np.ndarray, start: np.ndarray, nbr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The adjacency entries of ``faces`` (ascending): (face, neighbour) for every neighbour
    of each, faces in order, each face's neighbours in ``nbr`` order."""
    counts = start[faces + 1] - start[faces]
    a = np.repeat(faces, counts)
    offset = np.repeat(start[faces] - (np.cumsum(counts) - counts), counts)  # each run's start in nbr
    return a, nbr[offset + np.arange(len(a))]


def merge_fragments(labels, count, start, nbr, unit, areas, relaxed_limit, min_faces=20, passes=3):
    """Merge charts of fewer than ``min_faces`` faces into the neighbour they share
    the most edges with, when all their faces lie within ``relaxed_limit``
    degrees of that neighbour's normal (so its in-cone projection stays
    flip-free). Returns dense labels and the new count."""
    cos_limit = np.cos(np.radians(relaxed_limit))
    for _ in range(passes):
        size = np.bincount(labels, minlength=count)
        normals = _chart_normals(labels, count, unit, areas)
        # The adjacency entries (face, neighbour) of the small charts' faces, in adjacency order: a pair
        # whose face is in a large chart never crosses, so no (3m,)-sized pair arrays (380 MB at 5M faces).
        a, b = _entries(np.flatnonzero(size[labels] < min_faces), start, nbr)
        la, lb = labels[a], labels[b]
        cross = (la != lb) & (size[lb] >= min_faces)
        if not cross.any():
            break
        # For each small chart, the large neighbour with the most shared edges.
        pair, counts = np.unique(la[cross] * count + lb[cross], return_counts=True)  # rows (small, large) as
        keys = np.column_stack([pair // count, pair % count])  # np.unique(axis=0) orders them, 3-5x faster
        order = np.lexsort((-counts, keys[:, 0]))
        keys = keys[order]
        first = np.concatenate([[True], keys[1:, 0] != keys[:-1, 0]])
        small, target = keys[first, 0], keys[first, 1]
        # Every face of the small chart must lie in the target's relaxed cone.
        mapping = np.arange(count)
        mapping[small] = target
        face_target = mapping[labels]
        dots = np.einsum("ij,ij->i", unit, normals[face_target])
        worst = np.full(count, np.inf)
        np.minimum.at(worst, labels, dots)
        ok = worst[small] >= cos_limit
        if not ok.any():
            break
        mapping = np.arange(count)
        mapping[small[ok]] = target[ok]
        labels = mapping[labels]
        uniq, labels = compact_labels(labels)
        count = len(uniq)
    return labels.astype(np.int64), int(count)


@dataclass(frozen=True)
class ChartMesh:
    """One chart as a small mesh: ``V`` (p, 3), ``F`` (q, 3) local, ``faces`` (q,) source face ids,
    ``vertices`` (p,) source (welded) vertex ids."""

    V: np.ndarray
    F: np.ndarray
    faces: np.ndarray
    vertices: np.ndarray


def chart_areas(charts: list[ChartMesh], area: np.ndarray) -> np.ndarray:
    """(n,) every chart's ``area[chart.faces].sum()``, the same bits (numpy's pairwise sum), in one
    numba pass: a kitbashed mesh's 17,718 charts took 0.05 s of numpy calls for each of three sums."""
    if not charts:
        return np.zeros(0)
    faces = np.concatenate([c.faces for c in charts]).astype(np.int64, copy=False)
    offsets = np.zeros(len(charts) + 1, np.int64)
    np.cumsum([len(c.faces) for c in charts], out=offsets[1:])
    return _sums(np.ascontiguousarray(area, dtype=np.float64), faces, offsets)


@numba.njit(cache=True, nogil=True)
def _sums(values, items, offsets):  # pragma: no cover - numba
    out = np.empty(len(offsets) - 1)
    for k in range(len(out)):
        gathered = values[items[offsets[k] : offsets[k + 1]]]
        out[k] = pairwise_sum(gathered, 0, len(gathered))
    return out


def chart_meshes(V: np.ndarray, F: np.ndarray, labels: np.ndarray, count: int,
                 topo: Topology | None = None) -> list[ChartMesh]:
    """Split a labelled mesh into per-chart meshes (vectorised; one slice per chart).

    Vertices are welded (``topo``: ``topology(V, F)``, built if not given), so
    charts are connected through equal positions.
    """
    topo = topo or topology(V, F)
    order = np.argsort(labels, kind="stable")
    bounds = np.searchsorted(labels[order], np.arange(count + 1))
    local, vert_of, vstart = _local_vertices(np.ascontiguousarray(topo.Fw, dtype=np.int64), order, bounds,
                                             len(topo.weld_first))
    Vc = V[topo.weld_first[vert_of]]  # every chart's positions, chart after chart: each chart's V is a slice
    return [ChartMesh(Vc[vstart[c]:vstart[c + 1]], local[bounds[c]:bounds[c + 1]], order[bounds[c]:bounds[c + 1]],
                      vert_of[vstart[c]:vstart[c + 1]]) for c in range(count)]


@numba.njit(cache=True)
def _local_vertices(Fw, order, bounds, n):  # pragma: no cover - numba
    """Every chart's vertices numbered 0.. in increasing welded id, chart by chart (the faces
    of chart c are ``order[bounds[c]:bounds[c + 1]]``): (m, 3) local corners in that order
    (chart c's are rows ``bounds[c]:bounds[c + 1]``), the charts' welded vertex ids one
    chart after the other, and where each chart's begin (count + 1,)."""
    count = len(bounds) - 1
    seen = np.full(n, -1, np.int64)  # the last chart that used each vertex
    verts = np.empty(3 * len(Fw), np.int64)
    vstart = np.zeros(count + 1, np.int64)
    k = 0
    for c in range(count):
        begin = k
        for i in range(bounds[c], bounds[c + 1]):
            for j in range(3):
                v = Fw[order[i], j]
                if seen[v] != c:
                    seen[v] = c
                    verts[k] = v
                    k += 1
        verts[begin:k] = np.sort(verts[begin:k])
        vstart[c + 1] = k
    index = np.empty(n, np.int64)
    local = np.empty_like(Fw)
    for c in range(count):
        for t in range(vstart[c], vstart[c + 1]):
            index[verts[t]] = t - vstart[c]
        for i in range(bounds[c], bounds[c + 1]):
            for j in range(3):
                local[i, j] = index[Fw[order[i], j]]
    return local, verts[:k].copy(), vstart  # a copy: the 3m-long scratch is let go


def mean_normal(chart: ChartMesh) -> np.ndarray:
    """(3,) unit sum of a chart's face normals (+z when they cancel)."""
    n = cross_normals(chart.V, chart.F).sum(axis=0)
    norm = np.linalg.norm(n)
    return n / norm if norm > 0 else np.array([0.0, 0.0, 1.0])
