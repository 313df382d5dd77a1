"""Combinatorics of triangle meshes: edges, components, boundaries, defects.

Everything here is vectorised over half-edges. Half-edge ``h = 3 * f + j`` of
face ``f`` runs from ``F[f, j]`` to ``F[f, (j + 1) % 3]``.

Topology is computed on *welded* positions (:func:`uvtool.grouping.weld_exact`): files that
store a separate vertex per UV corner (glTF, STL) then describe the same
surface as files that share vertices (OBJ), and a UV seam is an edge whose two
faces disagree on their UV corners rather than a boundary.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .geometry import DEGENERATE_AREA, bbox_diagonal, double_areas, used_vertices
from .grouping import unique_keys, unique_rows, weld_exact

__all__ = [
    "EdgeTopology",
    "edge_topology",
    "graph_components",
    "face_components",
    "TopologyCounts",
    "Topology",
    "topology",
    "face_layers",
    "separate_layers",
]


@dataclass(frozen=True)
class EdgeTopology:
    """Undirected edges and how the half-edges of ``F`` use them.

    Attributes
    ----------
    edges : (e, 2) int64
        Vertex pairs, ``edges[:, 0] < edges[:, 1]``, sorted.
    he_edge : (3m,) int64
        Edge of every half-edge.
    he_order : (3m,) int64
        Half-edges sorted by edge, so the half-edges of edge ``k`` are
        ``he_order[start[k]:start[k] + count[k]]`` (in no particular order).
    start : (e,) int64
    count : (e,) int64
        Number of faces on each edge: 1 boundary, 2 manifold, >2 non-manifold.
    he_first : (3m,) int64
        The first half-edge (in ``he_order``) of each half-edge's edge: one
        representative every half-edge of the edge is compared with.
    """

    edges: np.ndarray
    he_edge: np.ndarray
    he_order: np.ndarray
    start: np.ndarray
    count: np.ndarray
    he_first: np.ndarray


def _union_find():
    """:mod:`uvtool.union_find` when numba is already loaded, else None.

    Union-find in numba labels 1.3M faces 10x faster than the vectorised
    rounds (0.015 against 0.15 s), but importing numba and loading it costs
    about a second: commands that load numba anyway (unwrap, analyze, bake)
    use it, while ``info``, ``convert`` and ``project`` run the numpy version.
    Both give identical labels (tests/test_topology.py compares them).
    """
    if "numba" not in sys.modules:
        return None
    from . import union_find

    return union_find


def edge_topology(F: np.ndarray) -> EdgeTopology:
    """Build :class:`EdgeTopology` for faces ``F`` (m, 3) int64.

    Faces with a repeated vertex contribute their degenerate edges ``(a, a)``
    as well; callers that want a clean surface drop such faces first.
    """
    F = np.asarray(F, dtype=np.int64)
    src = F.ravel()
    dst = F[:, [1, 2, 0]].ravel()
    n = int(F.max()) + 1 if F.size else 1
    hi = np.maximum(src, dst)
    key = np.minimum(src, dst, out=dst)  # in place: fewer fresh 3m-sized temporaries (page faults)
    key *= n
    key += hi
    del hi
    keys, he_edge, he_order, start = unique_keys(key, n * n)
    del key
    edges = np.empty((len(keys), 2), dtype=np.int64)
    np.divmod(keys, n, out=(edges[:, 0], edges[:, 1]))  # in place: no two temporaries and a stack
    count = np.diff(start, append=len(src))
    he_first = he_order[start][he_edge]
    return EdgeTopology(edges, he_edge, he_order, start, count, he_first)


def graph_components(n: int, a: np.ndarray, b: np.ndarray) -> tuple[int, np.ndarray]:
    """Connected components of the undirected graph on ``n`` nodes with edges ``(a[i], b[i])``.

    Parameters
    ----------
    n : int
    a, b : (e,) int64

    Returns
    -------
    count : int
    labels : (n,) int64
        Component of every node, numbered in the order of each component's
        smallest node (as scipy's ``connected_components`` numbers them).

    Notes
    -----
    With numba loaded, union-find (:mod:`uvtool.union_find`). Without:
    vectorised union by minimum label, every round hooking the larger of the
    two roots of each edge onto the smaller and compressing every path to its
    root, until no edge joins two roots (a few rounds on meshes; linear memory,
    no numba or scipy import, which keeps ``uvtool info`` quick to start).
    """
    a = np.asarray(a, dtype=np.int64)
    b = np.asarray(b, dtype=np.int64)
    kernels = _union_find()
    if kernels is not None:
        count, labels = kernels.components(n, np.ascontiguousarray(a), np.ascontiguousarray(b))
        return int(count), labels
    index = np.int32 if n < 2**31 else np.int64  # half the memory of every round's arrays
    a, b = a.astype(index), b.astype(index)
    parent = np.arange(n, dtype=index)
    while len(a):
        pa, pb = parent[a], parent[b]  # roots: parent is compressed after every round
        apart = pa != pb
        if not apart.all():
            if not apart.any():
                break
            pa, pb = pa[apart], pb[apart]
        a, b = np.minimum(pa, pb), np.maximum(pa, pb)  # an edge between two roots stands for the edge it came from
        np.minimum.at(parent, b, a)
        while True:
            grand = parent[parent]
            if np.array_equal(grand, parent):
                break
            parent = grand
    root = parent == np.arange(n)  # parent[v] <= v: the roots, ascending, are the components' smallest nodes
    return int(np.count_nonzero(root)), (np.cumsum(root, dtype=np.int64) - 1)[parent]


def face_components(m: int, et: EdgeTopology, joins: np.ndarray | None = None) -> tuple[int, np.ndarray]:
    """Connected components of faces joined across shared edges.

    Parameters
    ----------
    m : int
        Number of faces.
    et : EdgeTopology
    joins : (3m,) bool, optional
        Whether half-edge ``h`` joins its face to the face of the first
        half-edge of the same edge; default: all do.

    Returns
    -------
    count : int
    labels : (m,) int64
    """

    if m == 0:
        return 0, np.zeros(0, np.int64)
    he = np.arange(3 * m)
    keep = he != et.he_first
    if joins is not None:
        keep &= joins
    a = he[keep] // 3
    b = et.he_first[keep] // 3
    n, labels = graph_components(m, a, b)
    return int(n), labels.astype(np.int64)


@dataclass(frozen=True)
class TopologyCounts:
    """Counts that describe a mesh's surface, computed on welded positions
    (``uvtool info``'s ``mesh`` section)."""

    vertices: int  # distinct positions used by faces
    edges: int
    faces: int
    components: int  # edge-connected
    euler_characteristic: int
    genus: int | None  # only for manifold, consistently oriented meshes
    boundary_loops: int
    boundary_edges: int
    non_manifold_edges: int
    non_manifold_vertices: int
    orientation_conflicts: int
    degenerate_faces: int
    duplicate_faces: int
    unreferenced_vertices: int


@dataclass(frozen=True, eq=False)
class Topology:
    """The derived combinatorics of one mesh, computed once and handed to every
    stage that needs them (:func:`topology` builds it).

    Attributes
    ----------
    V : (n, 3) float64
    F : (m, 3) int64
        The mesh it describes (shared, not copied).
    weld_first : (w,) int64
        One source vertex for every distinct position.
    weld : (n,) int64
        Welded index of every source vertex (exactly equal positions are one).
    Fw : (m, 3) int64
        Faces over welded vertices.
    edges : EdgeTopology
        Undirected edges of ``Fw`` and how its half-edges use them.

    Notes
    -----
    ``counts`` (the figures ``uvtool info`` reports) are computed on first
    use and kept, as are the charts :func:`uvtool.seams.uv_charts` finds for
    each UV set. Build one per mesh and pass it along::

        topo = uvtool.topology(mesh)
        report = uvtool.analyze(mesh, topo=topo).report
        unwrapped = uvtool.unwrap(mesh, "auto", topo=topo)
    """

    V: np.ndarray
    F: np.ndarray
    weld_first: np.ndarray
    weld: np.ndarray
    Fw: np.ndarray
    edges: EdgeTopology
    _charts: dict = field(default_factory=dict, repr=False)  # id(UVSet) -> (UVSet, Charts), see seams.uv_charts

    @cached_property
    def counts(self) -> TopologyCounts:
        """:class:`TopologyCounts` of the surface."""
        return _counts(self.V, self.F, self.Fw, self.edges)

    @cached_property
    def reversed_faces(self) -> np.ndarray:
        """(m,) bool: the faces to reverse for a consistent winding of every
        manifold-connected part (:func:`uvtool.winding.consistent_winding`)."""
        from .winding import consistent_winding

        return consistent_winding(self.Fw, self.edges)

    def reversing(self, faces: np.ndarray) -> "Topology":
        """The topology of the mesh with the windings of ``faces`` ((m,) bool) reversed; same weld."""
        F = np.where(faces[:, None], self.F[:, ::-1], self.F)
        Fw = np.where(faces[:, None], self.Fw[:, ::-1], self.Fw)
        return Topology(self.V, F, self.weld_first, self.weld, Fw, edge_topology(Fw))

    def describes(self, V: np.ndarray, F: np.ndarray) -> bool:
        """Whether this topology was built for these very arrays (or equal ones)."""
        return (V is self.V or np.array_equal(V, self.V)) and (F is self.F or np.array_equal(F, self.F))


def topology(mesh_or_V, F: np.ndarray | None = None) -> Topology:
    """Build the :class:`Topology` of a mesh.

    Parameters
    ----------
    mesh_or_V : Mesh or (n, 3) float64
    F : (m, 3) int64, when the first argument is ``V``

    Returns
    -------
    Topology
    """
    if F is None:
        V, F = mesh_or_V.V, mesh_or_V.F
    else:
        V = np.asarray(mesh_or_V, dtype=np.float64)
        F = np.asarray(F, dtype=np.int64)
    first, weld = weld_exact(V)
    Fw = weld[F] if len(F) else F.reshape(0, 3)
    return Topology(V, F, first, weld, Fw, edge_topology(Fw))


def _no_face_repeats(Fw: np.ndarray, et: EdgeTopology) -> bool:
    """True when the edges prove that no two faces of ``Fw`` (m, 3) are on the same three
    vertices: every edge has at most two faces, no face repeats a vertex, and the two
    faces of every edge differ in their third vertex (two faces on vertices ``{a, b, c}``
    would both be the faces of edge ``{a, b}``). False means: look (sort the faces).

    Linear, and 10x cheaper than sorting the faces' rows (1.3M faces 0.28 -> 0.03 s)."""
    if (et.count > 2).any() or ((Fw[:, 0] == Fw[:, 1]) | (Fw[:, 1] == Fw[:, 2]) | (Fw[:, 2] == Fw[:, 0])).any():
        return False
    at = et.start[et.count == 2]  # each two-face edge's half-edges: he_order[at], he_order[at + 1]
    opposite = Fw[:, [2, 0, 1]].ravel()  # half-edge 3 f + j's opposite vertex, Fw[f, (j + 2) % 3]
    return not (opposite[et.he_order[at]] == opposite[et.he_order[at + 1]]).any()


def face_layers(Fw: np.ndarray, edges: EdgeTopology | None = None) -> np.ndarray:
    """(m,) int64: 0 for the first face on each set of three (welded) vertices,
    1 for the next face on the same vertices, and so on (in face order).

    A double-sided sheet stored as every triangle twice (corpus
    ``chair_model.obj``) is layers 0 and 1. ``edges``, the edge topology of
    ``Fw`` if built, usually shows in linear time that no face repeats another.
    """
    m = len(Fw)
    if m == 0:
        return np.zeros(0, np.int64)
    if edges is not None and _no_face_repeats(Fw, edges):
        return np.zeros(m, np.int64)
    first, group = unique_rows(np.sort(Fw, axis=1))
    if len(first) == m:  # no face repeats another's vertices (the usual case): all layer 0, no sort
        return np.zeros(m, np.int64)
    order = np.argsort(group, kind="stable")
    g = group[order]
    run = np.flatnonzero(np.concatenate([[True], g[1:] != g[:-1]]))
    rank = np.arange(m) - np.repeat(run, np.diff(np.append(run, m)))
    layer = np.empty(m, np.int64)
    layer[order] = rank
    return layer


def separate_layers(topo: Topology, layer: np.ndarray) -> Topology:
    """The topology of the mesh with every layer > 0 on vertices of its own.

    Faces of different layers then share no vertex, so the copies of a
    duplicated face are separate surfaces rather than a non-manifold edge
    fan. Face order is kept; the new vertices (copies of those the faces of
    layer k use, for each k > 0) follow the original ones, welded within their
    layer as the originals are.

    Parameters
    ----------
    topo : Topology
    layer : (m,) int64, :func:`face_layers` of ``topo.Fw``

    Returns
    -------
    Topology
        Of ``(V', F')``: ``V'`` extends ``topo.V``; ``F'`` is ``topo.F`` with
        the faces of layers > 0 renumbered.
    """
    V, F, weld, first = topo.V, topo.F.copy(), topo.weld, topo.weld_first
    Vs, welds, firsts = [V], [weld], [first]
    n, w = len(V), len(first)
    for k in range(1, int(layer.max()) + 1 if len(layer) else 1):
        faces = layer == k
        used, local = np.unique(F[faces], return_inverse=True)
        F[faces] = n + local.reshape(-1, 3)
        kept, pos, wl = np.unique(weld[used], return_index=True, return_inverse=True)  # welded vertices it uses
        Vs.append(V[used])
        welds.append(w + wl)
        firsts.append(n + pos)
        n, w = n + len(used), w + len(kept)
    V2, weld2, first2 = np.vstack(Vs), np.concatenate(welds), np.concatenate(firsts)
    Fw = weld2[F]
    return Topology(V2, F, first2, weld2, Fw, edge_topology(Fw))


def _counts(V: np.ndarray, F: np.ndarray, Fw: np.ndarray, edges: EdgeTopology | None = None) -> TopologyCounts:
    """:class:`TopologyCounts` of ``(V, F)`` with welded faces ``Fw`` (and their edges, if built).

    A face is degenerate if it repeats a (welded) vertex or its area is at most
    ``DEGENERATE_AREA * diag**2`` (``diag``: bounding-box diagonal). Faces
    that repeat a welded vertex are left out of the surface counts (vertices,
    edges, components, Euler characteristic), as they have no area and no
    proper edges. ``genus`` is ``(2 C - chi - b) / 2`` and is given only when
    there are no non-manifold edges or vertices and no orientation conflicts.
    """
    repeated = (Fw[:, 0] == Fw[:, 1]) | (Fw[:, 1] == Fw[:, 2]) | (Fw[:, 2] == Fw[:, 0])
    diag = bbox_diagonal(V)
    tiny = double_areas(V, F) <= 2 * DEGENERATE_AREA * diag**2 if len(F) else np.zeros(0, bool)
    degenerate = int(np.count_nonzero(repeated | tiny))
    n_used_all = int(np.count_nonzero(used_vertices(F, len(V))))
    Fs = Fw[~repeated]
    m = len(Fs)
    et = edges if edges is not None and m == len(Fw) else edge_topology(Fs)  # Fs is Fw when no face repeats a vertex
    dup_faces = 0 if not m or _no_face_repeats(Fs, et) else m - len(unique_rows(np.sort(Fs, axis=1))[0])
    n_used = int(np.count_nonzero(used_vertices(Fs, int(Fs.max()) + 1))) if m else 0
    n_comp, _ = face_components(m, et)
    chi = n_used - len(et.edges) + m

    boundary = et.count == 1
    nm_edges = int(np.count_nonzero(et.count > 2))
    b_loops = _count_loops(et.edges[boundary])

    # Orientation: an edge with exactly two faces must be traversed in opposite directions.
    src = Fs.ravel()
    he_first = et.he_first
    same_dir = src == src[he_first]
    two = et.count[et.he_edge] == 2
    conflicts = int(np.count_nonzero(two & same_dir & (np.arange(3 * m) != he_first)))

    nm_vertices = _non_manifold_vertices(Fs, et)
    manifold = nm_edges == 0 and nm_vertices == 0 and conflicts == 0
    genus = None
    if manifold and m:
        g2 = 2 * n_comp - chi - b_loops
        genus = g2 // 2 if g2 % 2 == 0 and g2 >= 0 else None
    return TopologyCounts(
        vertices=n_used,
        edges=len(et.edges),
        faces=len(F),
        components=n_comp,
        euler_characteristic=int(chi),
        genus=genus,
        boundary_loops=b_loops,
        boundary_edges=int(np.count_nonzero(boundary)),
        non_manifold_edges=nm_edges,
        non_manifold_vertices=nm_vertices,
        orientation_conflicts=conflicts,
        degenerate_faces=degenerate,
        duplicate_faces=int(dup_faces),
        unreferenced_vertices=len(V) - n_used_all,
    )


def _count_loops(edges: np.ndarray) -> int:
    """Connected components of the graph formed by ``edges`` (e, 2)."""

    if len(edges) == 0:
        return 0
    verts, inv = np.unique(edges, return_inverse=True)
    inv = inv.reshape(-1, 2)
    return graph_components(len(verts), inv[:, 0], inv[:, 1])[0]


def _non_manifold_vertices(F: np.ndarray, et: EdgeTopology) -> int:
    """Vertices whose incident faces form two or more fans.

    A fan is a set of the vertex's corners connected through edges that two or
    more faces share (every such face is joined to the edge's first face).
    """

    m = len(F)
    if m == 0:
        return 0
    he = np.arange(3 * m)
    h0 = et.he_first
    keep = he != h0
    he, h0 = he[keep], h0[keep]
    start = he  # corner index of a half-edge's start vertex is the half-edge index
    end = (he // 3) * 3 + (he % 3 + 1) % 3
    start0 = h0
    end0 = (h0 // 3) * 3 + (h0 % 3 + 1) % 3
    corner_v = F.ravel()
    same = corner_v[start] == corner_v[start0]
    a = np.concatenate([start, end])
    b = np.concatenate([np.where(same, start0, end0), np.where(same, end0, start0)])
    _, fan = graph_components(3 * m, a, b)
    fans = unique_rows(np.stack([corner_v, fan], axis=1))[0]
    per_vertex = np.bincount(corner_v[fans])
    return int(np.count_nonzero(per_vertex > 1))
