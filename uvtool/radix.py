"""A stable argsort of float64 keys by radix (numba): the permutation numpy's
``np.argsort(keys, kind="stable")`` gives, in linear time.

numpy's stable sort of float64 is a timsort (0.1-0.14 s for 1.3M keys); four passes of
16-bit digits over order-preserving integer images of the keys take a fraction of that.
Used where an unwrap sorts one key per face (the chart growth's seeds, the roughness
medians), so the same decisions follow, bit for bit.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["stable_argsort"]


def stable_argsort(keys: np.ndarray) -> np.ndarray:
    """``np.argsort(keys, kind="stable")`` of float64 ``keys`` (n,), as (n,) int64.

    Equal keys (``-0.0`` and ``0.0`` among them) keep their index order; with a NaN among
    the keys numpy's own sort is used (it puts every NaN last)."""
    keys = np.ascontiguousarray(keys, dtype=np.float64)
    if len(keys) < 2 or np.isnan(keys).any():
        return np.argsort(keys, kind="stable")
    return _radix_argsort((keys + 0.0).view(np.uint64))  # + 0.0: -0.0 becomes 0.0, as numpy compares them


@numba.njit(cache=True, nogil=True)
def _radix_argsort(bits):  # pragma: no cover - numba
    """Least significant digit first, 16 bits a pass, each pass stable; the float64 bit
    patterns ``bits`` (n,) uint64 mapped to integers in the floats' order (sign bit set:
    all bits flipped; else the sign bit set). A pass whose digit is the same for all keys
    is skipped."""
    n = len(bits)
    top = np.uint64(1) << np.uint64(63)
    key = np.empty(n, np.uint64)
    for i in range(n):
        b = bits[i]
        key[i] = ~b if b & top else b | top
    order = np.arange(n)
    key2 = np.empty(n, np.uint64)
    order2 = np.empty(n, np.int64)
    mask = np.uint64(0xFFFF)
    for p in range(4):
        shift = np.uint64(16 * p)
        count = np.zeros(65537, np.int64)
        for i in range(n):
            count[np.int64((key[i] >> shift) & mask) + 1] += 1
        if count.max() == n:
            continue
        for d in range(65536):
            count[d + 1] += count[d]
        for i in range(n):
            d = np.int64((key[i] >> shift) & mask)
            at = count[d]
            count[d] = at + 1
            key2[at] = key[i]
            order2[at] = order[i]
        key, key2 = key2, key
        order, order2 = order2, order
    return order
