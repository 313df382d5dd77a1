"""Connected components by union-find in numba, for
:func:`uvtool.connectivity.graph_components` and ``face_components`` when numba is already loaded
(every command that unwraps, analyses or bakes loads it), so that ``uvtool
info`` and ``project`` start without numba; both give the same labels.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["components", "face_components", "join", "labelled"]


@numba.njit(cache=True, nogil=True, inline="always")
def join(parent, x, y):  # pragma: no cover - numba
    """Union of the sets of ``x`` and ``y``, the smaller root winning (path halving on the way up)."""
    while parent[x] != x:
        parent[x] = parent[parent[x]]
        x = parent[x]
    while parent[y] != y:
        parent[y] = parent[parent[y]]
        y = parent[y]
    if x < y:
        parent[y] = x
    elif y < x:
        parent[x] = y


@numba.njit(cache=True, nogil=True)
def labelled(parent):  # pragma: no cover - numba
    """``count, labels`` of a forest ``parent`` (n,) whose every pointer goes to a smaller node
    (as :func:`join` leaves it): roots numbered in order, each node its root's number."""
    n = len(parent)
    labels = np.empty(n, np.int64)
    count = 0
    for v in range(n):  # parent[v] <= v: a node's root is numbered before it
        if parent[v] == v:
            labels[v] = count
            count += 1
        else:
            labels[v] = labels[parent[v]]
    return count, labels


@numba.njit(cache=True, nogil=True)
def components(n, a, b):  # pragma: no cover - numba
    """:func:`uvtool.connectivity.graph_components` by union-find (the smaller root wins,
    so every root is its component's smallest node): ``count, labels``."""
    parent = np.arange(n)
    for i in range(len(a)):
        join(parent, a[i], b[i])
    return labelled(parent)


@numba.njit(cache=True, nogil=True)
def face_components(m, he_first, joins):  # pragma: no cover - numba
    """:func:`uvtool.connectivity.face_components` of ``m`` faces without the pair
    arrays: every half-edge ``h`` other than its edge's first (``he_first`` (3m,)) for
    which ``joins[h]`` holds (``joins`` empty: every one) joins face ``h // 3`` to the
    first's face, in half-edge order, as the pairs would be joined."""
    parent = np.arange(m)
    check = len(joins) > 0
    for h in range(3 * m):
        if he_first[h] != h and (not check or joins[h]):
            join(parent, h // 3, he_first[h] // 3)
    return labelled(parent)
