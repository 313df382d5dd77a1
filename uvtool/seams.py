"""Seams: edges whose two faces disagree on their UV corners, and the vertex
split that makes a mesh ready for per-vertex attributes (glTF, GPUs).

After :func:`split_vertices`, output vertex ``i`` copies source vertex
``vmap[i]`` (``V2 = V[vmap]``) and every attribute index array maps through
its own ``amap``: ``UV2 = UV[amaps[0]]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .topology import edge_topology, face_components, unique_rows, weld_exact

__all__ = ["Split", "split_vertices", "Charts", "uv_charts", "seam_stats", "seam_polylines", "weld_vertices"]


@dataclass(frozen=True)
class Split:
    """Result of :func:`split_vertices`.

    Attributes
    ----------
    vmap : (n2,) int64
        Source vertex of every output vertex, ascending.
    F2 : (m, 3) int64
        Faces over the output vertices.
    amaps : tuple of (n2,) int64
        For each attribute index array passed in, the attribute row of every
        output vertex.
    """

    vmap: np.ndarray
    F2: np.ndarray
    amaps: tuple[np.ndarray, ...]


def split_vertices(F: np.ndarray, *attribute_faces: np.ndarray) -> Split:
    """Give every distinct corner tuple ``(vertex, attr_1, ..., attr_k)`` its own vertex.

    Parameters
    ----------
    F : (m, 3) int64
        Position indices.
    *attribute_faces : (m, 3) int64
        Index arrays of per-corner attributes (``FUV``, ``FN``, ...).

    Returns
    -------
    Split
        Output vertices are ordered by source vertex, then by attribute
        indices, so a mesh whose attributes are already per vertex
        (``FUV == F``) and whose vertices are all used comes back unchanged
        (``vmap == arange(n)``).

    Examples
    --------
    >>> F = np.array([[0, 1, 2], [2, 1, 3]])
    >>> FUV = np.array([[0, 1, 2], [4, 1, 3]])  # vertex 2 has two UVs
    >>> s = split_vertices(F, FUV)
    >>> s.vmap.tolist(), s.amaps[0].tolist()
    ([0, 1, 2, 2, 3], [0, 1, 2, 4, 3])
    """
    F = np.asarray(F, dtype=np.int64)
    keys = np.stack([F.ravel()] + [np.asarray(a, dtype=np.int64).ravel() for a in attribute_faces], axis=1)
    first, inverse = unique_rows(keys)  # rows come out ordered by (vertex, attributes)
    amaps = tuple(keys[first, 1 + k] for k in range(len(attribute_faces)))
    return Split(vmap=keys[first, 0], F2=inverse.reshape(F.shape), amaps=amaps)


@dataclass(frozen=True)
class Charts:
    """UV charts and seams of one UV set, on welded positions and welded UVs.

    Attributes
    ----------
    count : int
    labels : (m,) int64
        Chart of every face. Two faces are in one chart when they are joined
        through edges on which both carry the same UV values at both ends.
    seam_edges : (s, 2) int64
        Seams as pairs of welded vertices (indices into ``V[weld_first]``):
        edges with two or more faces that disagree on the edge's UV corners.
    weld_first : (w,) int64
        One source vertex for every welded position.
    weld : (n,) int64
        Welded index of every source vertex.
    seam_halfedges : (3m,) bool
        Half-edges (``3 * face + corner``) that lie on a seam edge.
    uv_weld : (k,) int64
        Welded index of every UV row (exactly equal UVs are one).
    """

    count: int
    labels: np.ndarray
    seam_edges: np.ndarray
    weld_first: np.ndarray
    weld: np.ndarray
    seam_halfedges: np.ndarray
    uv_weld: np.ndarray


def uv_charts(V: np.ndarray, F: np.ndarray, UV: np.ndarray, FUV: np.ndarray) -> Charts:
    """Find the charts and seam edges of a UV set.

    Parameters
    ----------
    V : (n, 3) float64
    F : (m, 3) int64
    UV : (k, 2) float64
    FUV : (m, 3) int64

    Returns
    -------
    Charts

    Notes
    -----
    Positions and UVs are welded when exactly equal, so a file that stores a
    separate vertex per corner (glTF, STL) gives the same charts as one that
    shares vertices (OBJ).
    """
    weld_first, weld = weld_exact(V)
    _, uv_weld = weld_exact(UV)
    Fw = weld[F]
    Tw = uv_weld[FUV]
    et = edge_topology(Fw)
    a, b = Fw.ravel(), np.roll(Fw, -1, axis=1).ravel()
    p, q = Tw.ravel(), np.roll(Tw, -1, axis=1).ravel()
    # UV pair in the edge's canonical vertex order (smaller vertex first).
    swap = a > b
    lo = np.where(swap, q, p)
    hi = np.where(swap, p, q)
    h0 = et.he_first
    agree = (lo == lo[h0]) & (hi == hi[h0])
    degenerate = a == b  # an edge (a, a) has no order: compare as a set
    agree |= degenerate & (np.minimum(p, q) == np.minimum(p, q)[h0]) & (np.maximum(p, q) == np.maximum(p, q)[h0])
    count, labels = face_components(len(F), et, joins=agree)
    seam = np.zeros(len(et.edges), dtype=bool)
    seam[et.he_edge[~agree]] = True
    return Charts(count, labels, et.edges[seam], weld_first, weld, seam[et.he_edge], uv_weld)


def seam_stats(V: np.ndarray, F: np.ndarray, UV: np.ndarray, FUV: np.ndarray, charts: Charts | None = None) -> dict:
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
    c = charts or uv_charts(V, F, UV, FUV)
    Vw = V[c.weld_first]
    length_3d = float(np.linalg.norm(Vw[c.seam_edges[:, 0]] - Vw[c.seam_edges[:, 1]], axis=1).sum())
    he = np.flatnonzero(c.seam_halfedges)
    f, j = he // 3, he % 3
    a, b = UV[FUV[f, j]], UV[FUV[f, (j + 1) % 3]]
    length_uv = float(np.linalg.norm(a - b, axis=1).sum())
    Fw = c.weld[F].ravel()
    Tw = c.uv_weld[FUV].ravel()
    corners = len(np.unique(Fw * (int(Tw.max()) + 1) + Tw)) if len(Fw) else 0  # distinct (position, UV)
    used = int(np.count_nonzero(np.bincount(Fw))) if len(Fw) else 0
    return {
        "charts": c.count,
        "seam_edges": int(len(c.seam_edges)),
        "length_3d": length_3d,
        "length_uv": length_uv,
        "duplicated_vertices": int(corners - used),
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


def weld_vertices(V: np.ndarray, UV: np.ndarray, F: np.ndarray, tol: float = 1e-6):
    """Merge per-vertex-UV vertices that share position and UV within a tolerance.

    Parameters
    ----------
    V : (n, 3) float64
    UV : (n, 2) float64
        One UV per vertex (as after :func:`split_vertices`).
    F : (m, 3) int64
    tol : float
        Positions within ``tol * bounding-box diagonal`` and UVs within ``tol``
        (both per coordinate) merge; chains of close pairs merge as one.

    Returns
    -------
    keep : (n2,) int64
        The surviving vertices (the first of each group).
    F2 : (m, 3) int64
        Faces over the survivors: ``V[keep][F2]``.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    if tol < 0:
        raise ValueError("tolerance must be non-negative")
    diag = float(np.linalg.norm(V.max(axis=0) - V.min(axis=0))) or 1.0
    if tol == 0:
        groups = unique_rows(np.column_stack([weld_exact(V)[1], weld_exact(UV)[1]]))[1]
    else:
        X = np.column_stack([V / (tol * diag), UV / tol])
        pairs = cKDTree(X).query_pairs(1.0, p=np.inf, output_type="ndarray")
        g = coo_matrix((np.ones(len(pairs), np.int8), (pairs[:, 0], pairs[:, 1])), shape=(len(V),) * 2)
        groups = connected_components(g, directed=False)[1]
    first_of_group = np.full(groups.max() + 1, len(V), dtype=np.int64)
    np.minimum.at(first_of_group, groups, np.arange(len(V)))
    keep = np.unique(first_of_group[groups])
    new_index = np.full(len(V), -1, dtype=np.int64)
    new_index[keep] = np.arange(len(keep))
    return keep, new_index[first_of_group[groups]][F]
