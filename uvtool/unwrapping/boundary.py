"""A chart's boundary loop, in numba: linear in the chart.

libigl's ``boundary_loop`` builds the whole triangle-triangle adjacency first:
85 ms on a 165k-face chart, a second of a 1.3M-face unwrap (one call per
chart and per merge trial). Here the outgoing half-edges of every vertex are
bucketed once (a counting sort), a half-edge ``a -> b`` is on the boundary when
``b`` has no half-edge back to ``a``, and the boundary is walked vertex to
vertex: 9 ms on the same chart.
"""

from __future__ import annotations

import numba
import numpy as np

from ..csr import outgoing

__all__ = ["boundary_loop", "boundary_edges", "boundary_half_edges"]


def boundary_loop(F: np.ndarray) -> np.ndarray:
    """The longest boundary loop of the faces ``F`` (q, 3), vertex ids in walking order.

    Parameters
    ----------
    F : (q, 3) int
        Faces of a manifold, consistently oriented chart (what LSCM and SLIM
        take; see :func:`~uvtool.unwrapping.chart_checks.is_manifold`).

    Returns
    -------
    (k,) int64
        The vertices of the loop with the most vertices (the first such one
        found on a tie), each once, in the faces' orientation: vertex ``i + 1``
        follows vertex ``i`` along a face's edge, as ``F`` runs. Empty when
        ``F`` has no boundary (or no faces). Where the boundary touches itself
        at a vertex (not manifold there), the walk takes the first way out not
        yet walked, and such a vertex appears once per pass.
    """
    F = np.ascontiguousarray(F, dtype=np.int64)
    if F.size == 0:
        return np.zeros(0, dtype=np.int64)
    return _longest_loop(F)


def boundary_edges(F: np.ndarray) -> np.ndarray:
    """The boundary half-edges of the faces ``F`` (q, 3): those with no half-edge back.

    Returns
    -------
    (k, 2) int64
        ``(a, b)`` for every half-edge ``a -> b`` of a face that no face runs
        ``b -> a``, grouped by ``a`` in increasing order.
    """
    F = np.ascontiguousarray(F, dtype=np.int64)
    if F.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    out, ends = boundary_half_edges(F, int(F.max()) + 1)
    return np.column_stack([np.repeat(np.arange(len(out) - 1), np.diff(out)), ends])


@numba.njit(cache=True, nogil=True)
def boundary_half_edges(F, n):  # pragma: no cover - numba
    """CSR of the boundary half-edges by source vertex: those out of ``v`` end at
    ``ends[out[v]:out[v + 1]]``."""
    q = F.shape[0]
    start, target = outgoing(F, n)
    out = np.zeros(n + 1, np.int64)
    boundary = np.zeros(3 * q, np.bool_)
    for a in range(n):
        for k in range(start[a], start[a + 1]):
            b = target[k]
            back = False
            for i in range(start[b], start[b + 1]):
                if target[i] == a:
                    back = True
                    break
            if not back:
                boundary[k] = True
                out[a + 1] += 1
    for v in range(n):
        out[v + 1] += out[v]
    ends = np.empty(out[n], np.int64)
    fill = out[:-1].copy()
    for a in range(n):
        for k in range(start[a], start[a + 1]):
            if boundary[k]:
                ends[fill[a]] = target[k]
                fill[a] += 1
    return out, ends


@numba.njit(cache=True, nogil=True)
def _longest_loop(F):  # pragma: no cover - numba
    n = F.max() + 1  # here, not in numpy: a call's overhead is most of it on a chart of a few faces
    out, ends = boundary_half_edges(F, n)
    used = np.zeros(out[n], np.bool_)
    walk = np.empty(out[n], np.int64)
    best = np.empty(0, np.int64)
    for v0 in range(n):
        for h0 in range(out[v0], out[v0 + 1]):
            if used[h0]:
                continue
            length, v, h = 0, v0, h0
            while h >= 0:  # one half-edge after the other, each once, the first free way out of a vertex
                used[h] = True
                walk[length] = v
                length += 1
                v = ends[h]
                h = -1
                for k in range(out[v], out[v + 1]):
                    if not used[k]:
                        h = k
                        break
            if v == v0 and length > len(best):  # back at its start: a loop
                best = walk[:length].copy()
    return best
