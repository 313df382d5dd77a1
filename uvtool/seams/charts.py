"""Seams and charts of a UV set: edges whose two faces disagree on their UV
corners, the face groups they bound, their lengths and polylines."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..mesh import UVSet
from ..connectivity import Topology, graph_components
from ..geometry import usable_uvs
from .split import split_vertices

__all__ = ["Charts", "uv_charts", "chart_winding", "seam_stats", "seam_polylines"]


@dataclass(frozen=True)
class Charts:
    """UV charts and seams of one UV set, on welded positions and welded UVs.

    Attributes
    ----------
    count : int
    labels : (m,) int64
        Chart of every face. Two faces are in one chart when they are joined
        through edges on which both carry the same UV values at both ends
        (on an edge of more than two faces, the faces carrying the same UV
        pair are joined).
    seam_edges : (s, 2) int64
        Seams as pairs of welded vertices (indices into ``V[weld_first]``):
        edges with two or more faces where some face's UV corners on the edge
        are shared by no other face of it (on an edge of two faces: they
        disagree; a sheet stored twice with one layout a side has none).
    weld_first : (w,) int64
        One source vertex for every welded position.
    weld : (n,) int64
        Welded index of every source vertex.
    seam_halfedges : (3m,) bool
        Half-edges (``3 * face + corner``) that lie on a seam edge.
    uv_weld : (k,) int64
        Welded index of every UV row (exactly equal UVs are one).
    partner : (3m,) int32 (:func:`uvtool.connectivity.index_dtype`)
        The half-edge of the same edge, with the same UV pair, that each
        half-edge joins its face to (itself for none): the adjacency ``labels``
        are components of.
    """

    count: int
    labels: np.ndarray
    seam_edges: np.ndarray
    weld_first: np.ndarray
    weld: np.ndarray
    seam_halfedges: np.ndarray
    uv_weld: np.ndarray
    partner: np.ndarray


def uv_charts(topo: Topology, uv: UVSet) -> Charts:
    """Find the charts and seam edges of a UV set.

    Parameters
    ----------
    topo : Topology
        Of the mesh the UV set belongs to (:func:`uvtool.topology`).
    uv : UVSet

    Returns
    -------
    Charts
        Computed once per UV set object and kept on ``topo``.

    Notes
    -----
    Positions and UVs are welded when exactly equal, so a file that stores a
    separate vertex per corner (glTF, STL) gives the same charts as one that
    shares vertices (OBJ).
    """
    key = id(uv)
    hit = topo._charts.get(key)
    if hit is None or hit[0] is not uv:
        hit = (uv, _find_charts(topo, uv))
        topo._charts[key] = hit
    return hit[1]


def _find_charts(topo: Topology, uv: UVSet) -> Charts:
    UV, FUV, uv_weld = uv.UV, uv.FUV, uv.weld
    Fw = topo.Fw
    Tw = uv_weld[FUV]
    et = topo.edges
    m = len(Fw)
    k = np.int64(len(UV))
    key, degenerate = _uv_pair_keys(Fw, Tw, k)
    h0 = et.he_first
    agree = np.empty(len(key), dtype=bool)
    step = 1 << 20  # a chunk at a time: key[h0] whole is a 126 MB temporary at 5M faces
    for s0 in range(0, len(key), step):
        np.equal(key[s0:s0 + step], key[h0[s0:s0 + step]], out=agree[s0:s0 + step])
    if len(degenerate):  # an edge (a, a) has no order: its UV pairs compared as sets (its first half-edge is one too)
        Tf = Tw.ravel()

        def pair(h):
            p, q = Tf[h], Tf[h - h % 3 + (h + 1) % 3]
            return np.minimum(p, q) * k + np.maximum(p, q)

        agree[degenerate] = pair(degenerate) == pair(h0[degenerate])
    del Tw
    # Join each half-edge to the first half-edge of its edge; on an edge of more than two faces (a sheet stored
    # twice, a fin), to the first half-edge of its edge with the same UV pair, so that every side keeps its chart.
    # A seam edge has a half-edge that no other half-edge of the edge shares its UV pair with.
    partner = h0.copy()
    kept = ~agree  # half-edges that stay their own partner: those that disagree, and (below) each edge's first
    alone = np.flatnonzero(kept)
    partner[alone] = alone
    seam = np.zeros(len(et.edges), dtype=bool)
    fans = len(et.count) and et.count.max() > 2
    if not fans:
        seam[et.he_edge[alone]] = True
        kept[h0] = True
        joined = np.flatnonzero(~kept)
    else:
        fan = et.count[et.he_edge] > 2
        seam[et.he_edge[~agree & ~fan]] = True
        fan = np.flatnonzero(fan)
        order = fan[np.lexsort((key[fan], et.he_edge[fan]))]
        run = np.concatenate([[True], (et.he_edge[order[1:]] != et.he_edge[order[:-1]])
                              | (key[order[1:]] != key[order[:-1]])])
        starts = np.flatnonzero(run)
        partner[order] = order[starts][np.cumsum(run) - 1]
        single = np.diff(np.append(starts, len(order))) == 1
        seam[et.he_edge[order[starts[single]]]] = True
        joined = np.flatnonzero(partner != np.arange(3 * m))
    del key, agree, alone, kept
    across = partner[joined]
    joined //= 3
    across //= 3
    count, labels = graph_components(m, joined, across)
    return Charts(count, labels, et.edges[seam].astype(np.int64), topo.weld_first, topo.weld, seam[et.he_edge], uv_weld,
                  partner)


def _uv_pair_keys(Fw: np.ndarray, Tw: np.ndarray, k: np.int64) -> tuple[np.ndarray, np.ndarray]:
    """Every half-edge's UV pair in its edge's canonical vertex order (the smaller vertex's UV
    first) as one key ``first * k + second``, (3m,) int64, and the half-edges whose edge joins a
    vertex to itself (which have no such order). Built a corner at a time (m-sized temporaries,
    not 3m-sized ones: a third of the memory), in a function of its own so that none of them,
    nor a view of ``Tw`` (m, 3), outlives it."""
    key = np.empty((len(Fw), 3), dtype=np.int64)
    degenerate = []
    for j in range(3):
        a, b, p, q = Fw[:, j], Fw[:, (j + 1) % 3], Tw[:, j], Tw[:, (j + 1) % 3]
        first = np.where(a > b, q, p)  # the smaller vertex's UV
        col = key[:, j]
        np.add(p, q, out=col)
        col -= first
        first *= k
        col += first
        degenerate.append(3 * np.flatnonzero(a == b) + j)
    return key.ravel(), np.concatenate(degenerate)


def chart_winding(topo: Topology, uv: UVSet) -> np.ndarray:
    """(m,) bool: faces wound against their chart (the first face of it).

    All False on a consistently wound mesh. Where the input winds faces at
    random, a UV map that is right on the surface runs clockwise on the faces
    wound the other way; analysis judges flips on windings corrected by this.
    """
    from ..winding import winding_parity

    return winding_parity(topo.Fw, uv_charts(topo, uv).partner)


def seam_stats(topo: Topology, uv: UVSet) -> dict:
    """Seam counts and lengths of a UV set, JSON-ready.

    Returns
    -------
    dict
        ``charts``; ``seam_edges``; ``length_3d`` (sum of the seam edges' 3D
        lengths); ``length_uv`` (sum of the UV lengths of every side of every
        seam edge: a seam cut open shows both sides in UV);
        ``duplicated_vertices`` (vertices a per-vertex-UV mesh needs beyond the
        distinct positions the faces use, counting exactly equal positions
        and UVs once, so it does not depend on how a file stores vertices).
    """
    c = uv_charts(topo, uv)
    V, UV, FUV = topo.V, uv.UV, uv.FUV
    Vw = V[c.weld_first]
    length_3d = float(np.linalg.norm(Vw[c.seam_edges[:, 0]] - Vw[c.seam_edges[:, 1]], axis=1).sum())
    he = np.flatnonzero(c.seam_halfedges)
    f, j = he // 3, he % 3
    a, b = UV[FUV[f, j]], UV[FUV[f, (j + 1) % 3]]
    usable = usable_uvs(a) & usable_uvs(b)  # NaN/infinite/out-of-range UVs have no length (analyze counts them)
    length_uv = float(np.linalg.norm(a[usable] - b[usable], axis=1).sum())
    Fw = topo.Fw.ravel()
    used = int(np.count_nonzero(np.bincount(Fw))) if len(Fw) else 0
    corners = len(split_vertices(topo.Fw, c.uv_weld[FUV]).vmap)  # distinct (position, UV) pairs
    return {
        "charts": c.count,
        "seam_edges": int(len(c.seam_edges)),
        "length_3d": length_3d,
        "length_uv": length_uv,
        "duplicated_vertices": corners - used,
    }


def seam_polylines(edges: np.ndarray) -> list[list[int]]:
    """Chain edges (e, 2) into polylines of vertex indices.

    A polyline ends where the seam graph branches or stops (vertex degree other
    than 2); a closed loop repeats its first vertex at the end.
    """
    edges = np.asarray(edges, dtype=np.int64)
    if len(edges) == 0:
        return []
    adjacency: dict[int, list[int]] = {}
    for k, (a, b) in enumerate(edges.tolist()):
        adjacency.setdefault(a, []).append(k)
        adjacency.setdefault(b, []).append(k)
    used = np.zeros(len(edges), dtype=bool)
    lines = []

    def walk(start: int, k: int) -> list[int]:
        line = [start]
        v = start
        while True:
            used[k] = True
            a, b = edges[k]
            v = int(b if a == v else a)
            line.append(v)
            nxt = [e for e in adjacency[v] if not used[e]] if len(adjacency[v]) == 2 else []
            if not nxt:
                return line
            k = nxt[0]

    ends = [v for v, ks in adjacency.items() if len(ks) != 2]
    for v in ends:
        for k in adjacency[v]:
            if not used[k]:
                lines.append(walk(v, k))
    for k in range(len(edges)):  # what is left are closed loops
        if not used[k]:
            lines.append(walk(int(edges[k, 0]), k))
    return lines
