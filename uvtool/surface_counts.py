"""The counts that describe a mesh's surface (``uvtool info``'s ``mesh`` section):
vertices, edges, components, Euler characteristic and genus, boundary loops and the
defects (non-manifold edges and vertices, orientation conflicts, degenerate, duplicate
and unreferenced), on welded positions; :attr:`uvtool.Topology.counts` keeps them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .connectivity import EdgeTopology, edge_topology, face_components, graph_components
from .geometry import DEGENERATE_AREA, bbox_diagonal, double_areas, used_vertices
from .grouping import unique_rows
from .layers import no_face_repeats

__all__ = ["TopologyCounts", "surface_counts"]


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


def surface_counts(V: np.ndarray, F: np.ndarray, Fw: np.ndarray, edges: EdgeTopology | None = None) -> TopologyCounts:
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
    dup_faces = 0 if not m or no_face_repeats(Fs, et) else m - len(unique_rows(np.sort(Fs, axis=1))[0])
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
    more faces share (every such face is joined to the edge's first face). Only
    corners of one vertex are ever joined, so each fan (component) has one
    vertex, and a vertex's fans are counted by scattering that vertex to its
    fans (no sort of (vertex, fan) pairs: 2.6 s of 11 at 5M faces).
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
    count, fan = graph_components(3 * m, a, b)
    vertex_of = np.empty(count, dtype=corner_v.dtype)
    vertex_of[fan] = corner_v
    return int(np.count_nonzero(np.bincount(vertex_of) > 1))
