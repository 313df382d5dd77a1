"""Combinatorics of triangle meshes: edges, components and the Topology built once per mesh
(its counts are :mod:`uvtool.surface_counts`, repeated faces :mod:`uvtool.layers`).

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
from typing import TYPE_CHECKING

import numpy as np

from .grouping import unique_keys, weld_exact

if TYPE_CHECKING:
    from .surface_counts import TopologyCounts

__all__ = ["EdgeTopology", "edge_topology", "index_dtype", "graph_components", "face_components", "Topology",
           "topology"]


@dataclass(frozen=True)
class EdgeTopology:
    """Undirected edges and how the half-edges of ``F`` use them.

    Every array is of :func:`index_dtype` (int32 below 2^31 half-edges: half the memory
    of int64, 315 MB less at 5M faces); products of its entries (keys) need int64 first.

    Attributes
    ----------
    edges : (e, 2) int32
        Vertex pairs, ``edges[:, 0] < edges[:, 1]``, sorted.
    he_edge : (3m,) int32
        Edge of every half-edge.
    he_order : (3m,) int32
        Half-edges sorted by edge, so the half-edges of edge ``k`` are
        ``he_order[start[k]:start[k] + count[k]]`` (in no particular order).
    start : (e,) int32
    count : (e,) int32
        Number of faces on each edge: 1 boundary, 2 manifold, >2 non-manifold.
    he_first : (3m,) int32
        The first half-edge (in ``he_order``) of each half-edge's edge: one
        representative every half-edge of the edge is compared with.
    """

    edges: np.ndarray
    he_edge: np.ndarray
    he_order: np.ndarray
    start: np.ndarray
    count: np.ndarray
    he_first: np.ndarray


NUMBA_PAYS = 6_000_000  # graph edges or half-edges (2M faces) beyond which importing numba pays for itself


def _numba_pays(size: int) -> bool:
    """Whether a job over ``size`` graph edges or half-edges takes the numba kernels: when
    numba is loaded already (unwrap, analyze and bake load it), or when the job is big
    enough that importing it (~0.5 s, and ~0.4 s more for its first call) costs less
    than the numpy paths save (:data:`NUMBA_PAYS`: ``uvtool info`` of a 5.2M-face mesh
    11 -> 4 s). Small meshes keep ``info``, ``convert`` and ``project`` free of numba's
    import. Both paths give the same arrays (tests/test_topology.py compares them)."""
    if "numba" in sys.modules:
        return True
    if size < NUMBA_PAYS:
        return False
    import numba  # noqa: F401

    return True


def _union_find(size: int):
    """:mod:`uvtool.union_find` when :func:`_numba_pays` for ``size``, else None.

    Union-find in numba labels 1.3M faces 10x faster than the vectorised
    rounds (0.015 against 0.15 s)."""
    if not _numba_pays(size):
        return None
    from . import union_find

    return union_find


def edge_topology(F: np.ndarray) -> EdgeTopology:
    """Build :class:`EdgeTopology` for faces ``F`` (m, 3) int64.

    Faces with a repeated vertex contribute their degenerate edges ``(a, a)``
    as well; callers that want a clean surface drop such faces first.

    With numba (:func:`_numba_pays`), half-edges are counted into rows by vertex
    (:func:`uvtool.csr.undirected_edges`, linear: 1.3M faces 0.18-0.37 -> 0.09-0.10 s);
    without, their edge keys are sorted. Both give the same arrays.
    """
    F = np.asarray(F, dtype=np.int64)
    kernels = _csr(F.size)
    if len(F) and kernels is not None:
        return _counted_edges(F, kernels)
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
    index = index_dtype(max(len(src), n))
    he_edge, he_order, start = he_edge.astype(index), he_order.astype(index), start.astype(index)
    edges = np.empty((len(keys), 2), dtype=index)
    np.divmod(keys, n, out=(edges[:, 0], edges[:, 1]), casting="unsafe")  # values < n: in place, no temporaries
    count = np.diff(start, append=index(len(src)))
    he_first = he_order[start][he_edge]
    return EdgeTopology(edges, he_edge, he_order, start, count, he_first)


def _csr(size: int):
    """:mod:`uvtool.csr` when :func:`_numba_pays` for ``size``, else None."""
    if not _numba_pays(size):
        return None
    from . import csr

    return csr


def _counted_edges(F: np.ndarray, kernels) -> EdgeTopology:
    """:func:`edge_topology` by :func:`uvtool.csr.undirected_edges`."""
    r, n = F.size, int(F.max()) + 1
    index = index_dtype(max(r, n))
    he_order, far, he_edge, run = (np.empty(r, index) for _ in range(4))
    row_edges = np.empty(n, np.int64)
    e = kernels.undirected_edges(np.ascontiguousarray(F), n, he_order, far, he_edge, run, row_edges)
    start = run[:e].copy()
    del run
    edges = np.empty((e, 2), dtype=index)
    edges[:, 0] = np.repeat(np.arange(n, dtype=index), row_edges)
    edges[:, 1] = far[start]
    del far
    count = np.diff(start, append=index(r))
    return EdgeTopology(edges, he_edge, he_order, start, count, he_order[start][he_edge])


def index_dtype(size: int) -> type:
    """np.int32 for indices below ``size`` when they fit in it, else np.int64."""
    return np.int32 if size < 2**31 else np.int64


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
    With numba (:func:`_numba_pays`), union-find (:mod:`uvtool.union_find`). Without:
    vectorised union by minimum label, every round hooking the larger of the
    two roots of each edge onto the smaller and compressing every path to its
    root, until no edge joins two roots (a few rounds on meshes; linear memory,
    no numba or scipy import, which keeps ``uvtool info`` quick to start).
    """
    a = np.asarray(a, dtype=np.int64)
    b = np.asarray(b, dtype=np.int64)
    kernels = _union_find(len(a))
    if kernels is not None:
        count, labels = kernels.components(n, np.ascontiguousarray(a), np.ascontiguousarray(b))
        return int(count), labels
    index = index_dtype(n)  # half the memory of every round's arrays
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
    kernels = _union_find(3 * m)
    if kernels is not None:  # no pair arrays (five half-edge-sized temporaries: 600 MB at 5M faces)
        count, labels = kernels.face_components(m, et.he_first, np.zeros(0, np.bool_) if joins is None
                                                else np.ascontiguousarray(joins, dtype=np.bool_))
        return int(count), labels
    he = np.arange(3 * m)
    keep = he != et.he_first
    if joins is not None:
        keep &= joins
    a = he[keep] // 3
    b = et.he_first[keep] // 3
    n, labels = graph_components(m, a, b)
    return int(n), labels.astype(np.int64)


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
    Fw : (m, 3) int64, read-only
        Faces over welded vertices (``F`` itself when no two positions are equal).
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

    def __post_init__(self):
        # Fw read-only always (a view where it was writable): Fw is the mesh's own frozen F when the weld is the
        # identity, and numba compiles a kernel apart for read-only and writable arrays (twice the first-use
        # compiles otherwise, one set per kind of mesh).
        if self.Fw.flags.writeable:
            Fw = self.Fw.view()
            Fw.setflags(write=False)
            object.__setattr__(self, "Fw", Fw)

    @cached_property
    def counts(self) -> "TopologyCounts":
        """:class:`~uvtool.surface_counts.TopologyCounts` of the surface."""
        from .surface_counts import surface_counts

        return surface_counts(self.V, self.F, self.Fw, self.edges)

    @cached_property
    def parts(self) -> tuple[int, np.ndarray]:
        """``(count, labels)``: the connected parts of faces joined across shared edges
        (:func:`face_components`), labels (m,) int64."""
        return face_components(len(self.Fw), self.edges)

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
    # No two positions equal (a mesh that shares its vertices): the weld is the identity and Fw is F itself
    # (126 MB not copied at 5M faces).
    Fw = F if len(first) == len(V) else weld[F] if len(F) else F.reshape(0, 3)
    return Topology(V, F, first, weld, Fw, edge_topology(Fw))
