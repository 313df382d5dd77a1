"""Grouping equal keys, rows and positions: the sorts every topology is built on.

Everything is vectorised; keys are non-negative int64 unless said otherwise.
"""

from __future__ import annotations

import numpy as np

__all__ = ["argsort_keys", "sort_keys", "unique_keys", "unique_rows", "weld_exact", "compact_labels"]


def argsort_keys(keys: np.ndarray, bound: int) -> np.ndarray:
    """A permutation sorting non-negative int64 ``keys`` (r,), all below ``bound``.

    When ``bound * r`` fits in 63 bits, each key carries its index in its low
    bits and one value sort replaces the argsort (measured: 0.07 s against
    0.31 s for 3.9M edge keys); equal keys come out in index order.
    """
    return sort_keys(keys, bound)[1]


def sort_keys(keys: np.ndarray, bound: int) -> tuple[np.ndarray, np.ndarray]:
    """``keys`` sorted and the permutation that sorts them (equal keys in index
    order), as :func:`argsort_keys`: ``(keys[order], order)``.

    Keys too wide to carry their index in 63 bits (an edge key of a mesh over
    about 2M vertices) are first split by their top bits, in one radix pass
    (numpy's stable sort of 8- or 16-bit integers), and each part sorted with the
    indices packed in (5M faces' 15.7M edge keys: 1.3 -> 0.8 s, against a stable
    argsort)."""
    r = len(keys)
    shift = max(r - 1, 1).bit_length()
    room = 63 - shift  # key bits that fit beside an index
    if bound.bit_length() <= room:
        mask = np.int64((1 << shift) - 1)
        packed = np.left_shift(keys, np.int64(shift), dtype=np.int64)
        _or_indices(packed)
        packed.sort()  # in place: each 3.9M-key temporary costs page faults on a first call
        order = packed & mask
        packed >>= np.int64(shift)
        return packed, order
    parts = ((bound - 1) >> room) + 1
    if room < 8 or parts > 1 << 16:
        order = np.argsort(keys, kind="stable")
        return keys[order], order
    top = np.right_shift(keys, np.int64(room)).astype(np.uint8 if parts <= 1 << 8 else np.uint16)
    order = np.argsort(top, kind="stable")  # a radix sort: by part, each in index order
    ends = np.cumsum(np.bincount(top, minlength=parts))
    packed = keys[order]
    packed &= np.int64((1 << room) - 1)
    packed <<= np.int64(shift)
    packed |= order
    begin = 0
    for end in ends:
        packed[begin:end].sort()
        begin = end
    order = packed & np.int64((1 << shift) - 1)
    packed >>= np.int64(shift)
    begin = 0
    for part, end in enumerate(ends):
        packed[begin:end] += np.int64(part << room)
        begin = end
    return packed, order


def _or_indices(packed: np.ndarray) -> None:
    """``packed[i] |= i`` for every row, in place, the indices made in chunks (no array of
    all of them: page faults on a first call)."""
    for s0 in range(0, len(packed), 1 << 20):
        packed[s0:s0 + (1 << 20)] |= np.arange(s0, min(len(packed), s0 + (1 << 20)), dtype=packed.dtype)


def unique_keys(keys: np.ndarray, bound: int):
    """Unique values of non-negative int64 ``keys`` (r,), all below ``bound``.

    Returns
    -------
    values : (u,) int64
        The distinct keys, ascending.
    inverse : (r,) int64
        ``values[inverse] == keys``.
    order : (r,) int64
        A permutation sorting ``keys`` (equal keys in index order).
    starts : (u,) int64
        Where each distinct key's run begins in ``order``.
    """
    r = len(keys)
    if r == 0:
        empty = np.zeros(0, np.int64)
        return empty, empty, empty, empty
    sorted_keys, order = sort_keys(keys, bound)
    new = np.empty(r, dtype=bool)
    new[0] = True
    np.not_equal(sorted_keys[1:], sorted_keys[:-1], out=new[1:])
    rank = np.cumsum(new)
    rank -= 1
    inverse = np.empty(r, dtype=np.int64)
    inverse[order] = rank
    starts = np.flatnonzero(new)
    return sorted_keys[starts], inverse, order, starts


def compact_labels(labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(labels, return_inverse=True)`` of non-negative integer labels (m,),
    by counting instead of sorting (linear in ``m`` and the largest label: 1.3M chart
    labels 0.1 s -> 5 ms).

    Returns
    -------
    used : (u,) int64
        The labels that occur, ascending.
    dense : (m,) int64
        Each label's rank among them: ``used[dense] == labels``.
    """
    labels = np.asarray(labels)
    if len(labels) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    present = np.zeros(int(labels.max()) + 1, dtype=bool)
    present[labels] = True
    rank = np.cumsum(present, dtype=np.int64)
    rank -= 1
    return np.flatnonzero(present), rank[labels]


def unique_rows(keys: np.ndarray, return_order: bool = False):
    """Unique rows of a non-negative integer array, in order of the first column.

    Parameters
    ----------
    keys : (r, c) int64, non-negative

    Returns
    -------
    first : (u,) int64
        Index of one (arbitrary) representative of each unique row, sorted so
        that the unique rows are in lexicographic order.
    inverse : (r,) int64
        ``keys[first][inverse] == keys``.
    order : (r,) int64, if ``return_order``
        A permutation that sorts the rows (equal rows adjacent, in no
        particular order among themselves).
    """
    keys = np.asarray(keys, dtype=np.int64)
    if keys.ndim == 1:
        keys = keys[:, None]
    r = len(keys)
    if r == 0:
        empty = np.zeros(0, np.int64)
        return (empty, empty, empty) if return_order else (empty, empty)
    span = keys.max(axis=0).astype(object) + 1
    total = 1
    for s in span:
        total *= int(s)
    if total < 2**62:
        # Mixed-radix packing into one int64: a 1-D sort is much faster than a
        # lexsort over columns.
        packed = np.zeros(r, dtype=np.int64)
        for col, s in zip(keys.T, span):
            packed = packed * int(s) + col
        _, inverse, order, starts = unique_keys(packed, total)
        first = order[starts]
        return (first, inverse, order) if return_order else (first, inverse)
    order = np.lexsort(keys.T[::-1])
    sk = keys[order]
    new = np.empty(r, dtype=bool)
    new[0] = True
    new[1:] = (sk[1:] != sk[:-1]).any(axis=1)
    group = np.cumsum(new) - 1
    inverse = np.empty(r, dtype=np.int64)
    inverse[order] = group
    if return_order:
        return order[new], inverse, order
    return order[new], inverse


def _row_hash(X: np.ndarray) -> np.ndarray:
    """(n,) uint64 hash of the rows of ``X`` (n, d) float32 or float64: FNV-style mixing of each column's
    bits (:func:`_column_bits`), one column at a time, in place."""
    h = np.zeros(len(X), dtype=np.uint64)
    with np.errstate(over="ignore"):
        for k in range(X.shape[1]):
            h ^= _column_bits(X, k)
            h *= np.uint64(0x100000001B3)
            h ^= h >> np.uint64(29)
    return h


def _column_bits(X: np.ndarray, k: int) -> np.ndarray:
    """(n,) uint64 or uint32 (as ``X``'s floats): the bits of column ``k`` of ``X``, -0.0 folded
    into 0.0 (a column at a time: a copy of the whole array is 377 MB for the 15.7M corners of
    a 5M-face STL)."""
    return _bits(X[:, k] + 0.0)


def _bits(X: np.ndarray) -> np.ndarray:
    """The float array ``X`` viewed as unsigned integers of its width."""
    return X.view(np.uint64 if X.dtype.itemsize == 8 else np.uint32)


def weld_exact(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge rows with exactly equal coordinates.

    Parameters
    ----------
    X : (n, d) float64 or float32 (anything else is taken as float64)

    Returns
    -------
    first : (u,) int64
        Index of the first occurrence of each distinct row, ascending.
    inverse : (n,) int64
        Welded index of every row: ``X[first][inverse] == X``; distinct rows
        are numbered in order of first occurrence.

    Notes
    -----
    Rows are hashed to 64 bits; the hash's top ``64 - log2(n)`` bits and the
    row index share one uint64, so a single value sort groups equal hashes
    with their smallest index first (an argsort of the hashes takes 5x
    longer). Every row is then compared exactly with the one before it in that
    order (:func:`_same_as_previous`); groups where that fails (rows whose truncated hashes collide, a few in
    millions) are regrouped by their exact values. ``-0.0`` welds with ``0.0``.
    """
    X = np.asarray(X)  # not copied: the hash takes a column at a time, the check a chunk of rows
    if X.dtype not in (np.float32, np.float64):
        X = X.astype(np.float64)
    n = len(X)
    if n == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    shift = np.uint64(max(n - 1, 1).bit_length())
    packed = _row_hash(X)  # then in place: its top bits and the row index (no n-sized temporaries)
    packed >>= shift
    packed <<= shift
    _or_indices(packed)
    packed.sort()
    order = (packed & ((np.uint64(1) << shift) - np.uint64(1))).view(np.int64)
    packed >>= shift  # the truncated hashes, sorted
    new = np.empty(n, dtype=bool)
    new[0] = True
    np.not_equal(packed[1:], packed[:-1], out=new[1:])
    del packed
    run = np.cumsum(new)  # group of every row in sorted order
    run -= 1
    head = order[new]  # each group's smallest row index
    same = _same_as_previous(X, order)
    same |= new
    del new
    live = np.ones(len(head), dtype=bool)
    if not same.all():
        head, live = _regroup(X, order, run, same, head, live)
    del same
    # Number the groups in order of first occurrence, so that the numbering depends on the partition only:
    # two position arrays that weld alike (a mesh and its normalised copy) get the same arrays.
    first = head[live]
    first, by_first = sort_keys(first, n)  # first rows are distinct: a value sort, not an argsort (0.23 -> 0.05 s)
    rank = np.zeros(len(head), dtype=np.int64)  # dead groups (split by _regroup) are no row's any more
    rank[np.flatnonzero(live)[by_first]] = np.arange(len(first))
    inverse = np.empty(n, dtype=np.int64)
    inverse[order] = rank[run]
    return first, inverse


def _same_as_previous(X: np.ndarray, order: np.ndarray) -> np.ndarray:
    """(n,) bool: whether row ``order[i]`` of ``X`` equals row ``order[i - 1]`` bit for bit
    (``-0.0`` as ``0.0``; False at 0). A group of rows is all equal when every row but its
    first equals the one before it. Rows are gathered whole, a chunk at a time, by ``np.take``
    (3x faster than fancy indexing of a 2-D array, 1.6x faster than gathering each column)."""
    n = len(order)
    same = np.zeros(n, dtype=bool)
    step = 1 << 20
    for s0 in range(0, n, step):
        lo = max(s0 - 1, 0)
        rows = np.take(X, order[lo:s0 + step], axis=0)
        rows += 0.0
        bits = _bits(rows)
        out = same[lo + 1:s0 + step]
        np.equal(bits[1:, 0], bits[:-1, 0], out=out)
        for k in range(1, bits.shape[1]):
            out &= bits[1:, k] == bits[:-1, k]
    return same


def _regroup(X, order, run, same, head, live):
    """Split the hash groups of :func:`weld_exact` that hold different rows by exact
    value: their rows get new groups (appended to ``head``; ``run``, the group of
    every sorted row, updated in place) and the split groups are marked dead in
    ``live``."""
    split = np.zeros(len(head), dtype=bool)
    split[run[~same]] = True
    at = np.flatnonzero(split[run])  # sorted positions of the rows of split groups
    rows = order[at]
    by_row = np.argsort(rows)  # ascending rows, so np.unique's first index is the smallest
    at, rows = at[by_row], rows[by_row]
    folded = np.ascontiguousarray(X[rows] + 0.0)  # -0.0 is 0.0
    view = folded.view(np.dtype((np.void, X.dtype.itemsize * X.shape[1]))).ravel()
    _, first, inverse = np.unique(view, return_index=True, return_inverse=True)
    run[at] = len(head) + inverse.ravel()
    live[split] = False
    return np.concatenate([head, rows[first]]), np.concatenate([live, np.ones(len(first), dtype=bool)])
