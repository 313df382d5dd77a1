"""Adjacency lists built by counting (compressed rows), in numba: linear; a row is sorted only
where it is long (a hub vertex's), and looked up by binary search there.

Half-edge ``j`` of face ``f`` runs from ``F[f, j]`` to ``F[f, (j + 1) % 3]``.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["half_edges", "outgoing", "both_ways", "by_key", "sort_row", "sort_long_rows", "occurrences", "undirected_edges",
           "SHORT_ROW"]

SHORT_ROW = 32  # rows up to this long are insertion-sorted; longer ones (a hub vertex's) merge-sorted


@numba.njit(cache=True, nogil=True)
def by_key(key, n):  # pragma: no cover - numba
    """The indices of ``key`` (r,), values in 0..n-1, grouped by value (a counting sort).

    Returns
    -------
    start : (n + 1,) int64
    items : (r,) int64
        The indices with value ``k`` are ``items[start[k]:start[k + 1]]``, ascending.
    """
    start = np.zeros(n + 1, np.int64)
    for i in range(len(key)):
        start[key[i] + 1] += 1
    for k in range(n):
        start[k + 1] += start[k]
    fill = start[:-1].copy()
    items = np.empty(len(key), np.int64)
    for i in range(len(key)):
        items[fill[key[i]]] = i
        fill[key[i]] += 1
    return start, items


@numba.njit(cache=True, nogil=True)
def half_edges(F, n):  # pragma: no cover - numba
    """The half-edges out of every vertex of the faces ``F`` (q, 3) on ``n`` vertices.

    Returns
    -------
    start : (n + 1,) int64
    corners : (3q,) int64
        ``corners[start[v]:start[v + 1]]``: the corners ``3 f + j`` at ``v``, in face order.
    target : (3q,) int64
        Where the half-edge out of each of those corners ends.
    """
    start, corners = by_key(F.ravel(), n)
    target = np.empty(len(corners), np.int64)
    for i in range(len(corners)):
        h = corners[i]
        target[i] = F[h // 3, (h % 3 + 1) % 3]
    return start, corners, target


@numba.njit(cache=True, nogil=True)
def outgoing(F, n):  # pragma: no cover - numba
    """:func:`half_edges` without the corners: the half-edges out of ``v`` end at
    ``target[start[v]:start[v + 1]]``, in face order."""
    start, _, target = half_edges(F, n)
    return start, target


@numba.njit(cache=True, nogil=True)
def both_ways(a, b, m):  # pragma: no cover - numba
    """The undirected pairs ``(a[i], b[i])`` (e,) on ``m`` nodes as rows of neighbours.

    Returns
    -------
    start : (m + 1,) int64
    nbr : (2e,) int64
        Node ``f``'s neighbours are ``nbr[start[f]:start[f + 1]]``: first those of the
        pairs where it is ``a``, then those where it is ``b``, each in pair order (what a
        stable sort of the two concatenated gives).
    pair : (2e,) int64
        The pair ``i`` each entry comes from.
    """
    start = np.zeros(m + 1, np.int64)
    for i in range(len(a)):
        start[a[i] + 1] += 1
        start[b[i] + 1] += 1
    for f in range(m):
        start[f + 1] += start[f]
    fill = start[:-1].copy()
    nbr = np.empty(start[m], np.int64)
    pair = np.empty(start[m], np.int64)
    for i in range(len(a)):
        nbr[fill[a[i]]], pair[fill[a[i]]] = b[i], i
        fill[a[i]] += 1
    for i in range(len(b)):
        nbr[fill[b[i]]], pair[fill[b[i]]] = a[i], i
        fill[b[i]] += 1
    return start, nbr, pair


@numba.njit(cache=True, nogil=True)
def sort_row(row, key):  # pragma: no cover - numba
    """``row`` (k,) (indices into ``key``) in place, stably by ``key[row]``: insertion
    sort up to :data:`SHORT_ROW` entries (a mesh row has a handful), a merge sort beyond
    (a fan's hub has thousands: quadratic there)."""
    if len(row) > SHORT_ROW:
        row[:] = row[np.argsort(key[row], kind="mergesort")]
        return
    for i in range(1, len(row)):
        t = row[i]
        j = i
        while j > 0 and key[row[j - 1]] > key[t]:
            row[j] = row[j - 1]
            j -= 1
        row[j] = t


@numba.njit(cache=True, nogil=True)
def sort_long_rows(start, values):  # pragma: no cover - numba
    """Every row ``values[start[v]:start[v + 1]]`` longer than :data:`SHORT_ROW` sorted in
    place, so that :func:`occurrences` finds a value there by binary search."""
    for v in range(len(start) - 1):
        if start[v + 1] - start[v] > SHORT_ROW:
            values[start[v]:start[v + 1]].sort()


@numba.njit(cache=True, nogil=True, inline="always")
def occurrences(row, x):  # pragma: no cover - numba
    """How often ``x`` is in ``row`` (a row of :func:`sort_long_rows`): counted along a short
    row, by binary search in a long one, so a hub's thousands of lookups stay linear overall."""
    if len(row) > SHORT_ROW:
        return np.searchsorted(row, x, side="right") - np.searchsorted(row, x)
    c = 0
    for y in row:
        c += y == x
    return c


@numba.njit(cache=True, nogil=True)
def undirected_edges(F, n, order, far, he_edge, run, row_edges):  # pragma: no cover - numba
    """The half-edges of ``F`` (m, 3) on ``n`` vertices grouped by undirected edge, in
    linear time: counted into rows by their smaller vertex, each row sorted stably by the
    larger one (insertion sort up to :data:`SHORT_ROW`, merge sort beyond), which is the
    order of a stable sort by the key ``(smaller, larger)``.

    Fills ``order`` (3m,) (the half-edges in that order) and ``far`` (3m,) (the larger
    vertex of each, in that order), ``he_edge`` (3m,) (the edge of every half-edge,
    edges numbered in that order), ``run[:e]`` (where edge ``k``'s half-edges begin in
    ``order``) and ``row_edges`` (n,) (the edges whose smaller vertex is ``v``); returns
    the number of edges ``e``. ``F`` is read in order, the half-edges' keys once."""
    m = F.shape[0]
    start = np.zeros(n + 1, np.int64)
    for f in range(m):
        for j in range(3):
            start[min(F[f, j], F[f, (j + 1) % 3]) + 1] += 1
    for v in range(n):
        start[v + 1] += start[v]
    fill = start[:-1].copy()
    for f in range(m):
        for j in range(3):
            a, b = F[f, j], F[f, (j + 1) % 3]
            v = min(a, b)
            order[fill[v]] = 3 * f + j
            far[fill[v]] = max(a, b)
            fill[v] += 1
    e = 0
    for v in range(n):
        s, t = start[v], start[v + 1]
        if t - s > SHORT_ROW:  # a hub's row
            perm = np.argsort(far[s:t], kind="mergesort")
            order[s:t] = order[s:t][perm]
            far[s:t] = far[s:t][perm]
        else:
            for i in range(s + 1, t):
                h, k = order[i], far[i]
                i2 = i
                while i2 > s and far[i2 - 1] > k:
                    order[i2], far[i2] = order[i2 - 1], far[i2 - 1]
                    i2 -= 1
                order[i2], far[i2] = h, k
        e0 = e
        for i in range(s, t):
            if i == s or far[i] != far[i - 1]:
                run[e] = i
                e += 1
            he_edge[order[i]] = e - 1
        row_edges[v] = e - e0
    return e
