"""Breadth-first search over a face adjacency in CSR form (``start``, ``nbr``:
the faces next to face ``f`` are ``nbr[start[f]:start[f + 1]]``), in numba:
hop distances, the connected parts of a labelling, and the search tree the
winding parity follows."""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["flood", "hops", "side_components"]


@numba.njit(cache=True)
def flood(start, nbr, seed, side, labels, label, dist, queue, via):  # pragma: no cover - numba
    """Breadth-first from ``seed`` through faces of ``seed``'s side only: each
    reached face gets ``label``, its hop distance and ``via``, the CSR slot it
    was reached through (-1 for the seed). ``queue`` ends with the faces in the
    order reached; returns how many."""
    labels[seed] = label
    dist[seed] = 0
    via[seed] = -1
    queue[0] = seed
    head, tail = 0, 1
    while head < tail:
        f = queue[head]
        head += 1
        for k in range(start[f], start[f + 1]):
            g = nbr[k]
            if labels[g] < 0 and side[g] == side[f]:
                labels[g] = label
                dist[g] = dist[f] + 1
                via[g] = k
                queue[tail] = g
                tail += 1
    return tail


@numba.njit(cache=True)
def hops(start, nbr, source):  # pragma: no cover - numba
    """Hop distance of every face from ``source`` (-1: unreachable)."""
    q = len(start) - 1
    dist = np.full(q, -1, dtype=np.int64)
    flood(start, nbr, source, np.zeros(q, dtype=np.int64), np.full(q, -1, dtype=np.int64), 0, dist,
          np.empty(q, dtype=np.int64), np.empty(q, dtype=np.int64))
    return dist


@numba.njit(cache=True)
def side_components(start, nbr, side):  # pragma: no cover - numba
    """Label the edge-connected parts of each side (faces joined only within their side)."""
    q = len(start) - 1
    labels = np.full(q, -1, dtype=np.int64)
    dist = np.empty(q, dtype=np.int64)
    queue = np.empty(q, dtype=np.int64)
    via = np.empty(q, dtype=np.int64)
    n = 0
    for seed in range(q):
        if labels[seed] < 0:
            flood(start, nbr, seed, side, labels, n, dist, queue, via)
            n += 1
    return n, labels
