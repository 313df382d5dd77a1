"""Faces stored more than once on the same three vertices (a double-sided sheet stored as
every triangle twice): finding them in layers and giving each layer vertices of its own."""

from __future__ import annotations

import numpy as np

from .connectivity import EdgeTopology, Topology, edge_topology
from .grouping import unique_rows

__all__ = ["no_face_repeats", "face_layers", "separate_layers"]


def no_face_repeats(Fw: np.ndarray, et: EdgeTopology) -> bool:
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
    if edges is not None and no_face_repeats(Fw, edges):
        return np.zeros(m, np.int64)
    first, group = unique_rows(np.sort(Fw, axis=1))
    if len(first) == m:  # no face repeats another's vertices: all layer 0, no sort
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
