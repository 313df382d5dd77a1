"""Connected components by union-find in numba, for
:func:`uvtool.connectivity.graph_components` when numba is already loaded
(every command that unwraps, analyses or bakes loads it), so that ``uvtool
info`` and ``project`` start without numba; both give the same labels.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["components"]


@numba.njit(cache=True, nogil=True)
def components(n, a, b):  # pragma: no cover - numba
    """:func:`uvtool.connectivity.graph_components` by union-find (the smaller root wins,
    so every root is its component's smallest node): ``count, labels``."""
    parent = np.arange(n)
    for i in range(len(a)):
        x, y = a[i], b[i]
        while parent[x] != x:  # path halving
            parent[x] = parent[parent[x]]
            x = parent[x]
        while parent[y] != y:
            parent[y] = parent[parent[y]]
            y = parent[y]
        if x < y:
            parent[y] = x
        elif y < x:
            parent[x] = y
    labels = np.empty(n, np.int64)
    count = 0
    for v in range(n):  # parent[v] <= v: a node's root is numbered before it
        if parent[v] == v:
            labels[v] = count
            count += 1
        else:
            labels[v] = labels[parent[v]]
    return count, labels
