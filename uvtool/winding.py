"""Winding: which faces run against their neighbours, and the reversals that
make every part of a mesh consistently oriented.

Two faces joined across an edge agree on their winding when they traverse the
edge in opposite directions. Triangle soups exported by CAD tools (corpus
``inverted_triangles.obj``: 23,889 of its 37,000 edges) wind faces at random;
a chart cannot grow across such an edge and a UV map that is right on the
surface looks flipped face by face, so unwrapping works on reversed copies of
the faces that disagree and analysis judges flips on the corrected windings.
"""

from __future__ import annotations

import numba
import numpy as np

from .breadth_first import flood
from .csr import both_ways
from .connectivity import EdgeTopology, graph_components

__all__ = ["winding_parity", "consistent_winding"]


@numba.njit(cache=True)
def _parity(start, nbr, pair, same):  # pragma: no cover - numba
    """Breadth-first over the face graph (:func:`~uvtool.csr.both_ways`), flipping the
    parity across every join whose pair has ``same``."""
    m = len(start) - 1
    row = np.empty(len(nbr), np.int64)  # the face whose row each entry is in
    for f in range(m):
        for k in range(start[f], start[f + 1]):
            row[k] = f
    parity = np.zeros(m, np.bool_)
    labels = np.full(m, -1, np.int64)
    side = np.zeros(m, np.int64)
    dist, queue, via = np.empty(m, np.int64), np.empty(m, np.int64), np.empty(m, np.int64)
    n = 0
    for root in range(m):
        if labels[root] < 0:
            reached = flood(start, nbr, root, side, labels, n, dist, queue, via)
            for i in range(1, reached):  # in the order reached: a face's tree parent comes first
                g = queue[i]
                parity[g] = parity[row[via[g]]] ^ same[pair[via[g]]]
            n += 1
    return parity


def winding_parity(F: np.ndarray, partner: np.ndarray) -> np.ndarray:
    """(m,) bool: faces wound against the first face of their component.

    Parameters
    ----------
    F : (m, 3) int64
        Faces over welded vertices (``Topology.Fw``).
    partner : (3m,) int32 or int64
        The half-edge each half-edge joins its face to (on the same edge), or
        itself for none. Across a join whose two half-edges run the same way
        the windings differ; where the joins disagree around a cycle (a Möbius
        strip) the breadth-first tree decides.

    Returns
    -------
    (m,) bool; all False, without a search, when no join runs the same way.
    """
    m = len(F)
    F = np.ascontiguousarray(F, dtype=np.int64)
    partner = np.ascontiguousarray(partner)  # int32 or int64, as given: no copy
    if not _any_same_way(F.ravel(), partner):  # the usual case, found without five (3m,) temporaries
        return np.zeros(m, bool)
    he = np.arange(3 * m)
    src, dst = F.ravel(), F[:, [1, 2, 0]].ravel()
    keep = (partner != he) & (src != dst)
    same = src == src[partner]
    return _parity(*both_ways(he[keep] // 3, partner[keep] // 3, m), same[keep])


@numba.njit(cache=True, nogil=True)
def _any_same_way(src, partner):  # pragma: no cover - numba
    """Whether a join (a half-edge ``h`` with ``partner[h] != h`` on a non-degenerate edge)
    has both half-edges leaving the same vertex: :func:`winding_parity`'s ``keep & same``."""
    for h in range(len(src)):
        p = partner[h]
        if p != h and src[h] != src[h - h % 3 + (h % 3 + 1) % 3] and src[h] == src[p]:
            return True
    return False


def consistent_winding(F: np.ndarray, et: EdgeTopology) -> np.ndarray:
    """(m,) bool: the faces to reverse so that every part joined by manifold
    edges is consistently wound, each part keeping the winding most of its faces
    have (ties: its first face's).

    Parameters
    ----------
    F : (m, 3) int64
        Faces over welded vertices.
    et : EdgeTopology
        ``edge_topology(F)``.
    """
    he = np.arange(3 * len(F))
    manifold = (et.count[et.he_edge] == 2) & (F.ravel() != F[:, [1, 2, 0]].ravel())
    partner = np.where(manifold, et.he_first, he)
    parity = winding_parity(F, partner)
    if not parity.any():
        return parity
    joined = partner != he
    _, labels = graph_components(len(F), he[joined] // 3, partner[joined] // 3)  # the parts the search went through
    against = np.bincount(labels, weights=parity)
    return parity ^ (against > np.bincount(labels) - against)[labels]
