"""A uniform grid over boxes in the plane: the broad phase of the overlap test
and of the chart-boundary certificate."""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["bin_boxes"]


@numba.njit(cache=True)
def bin_boxes(c0, c1, nx, ncells):
    """CSR lists of the boxes that cover each grid cell.

    Parameters
    ----------
    c0, c1 : (k, 2) int64
        Lowest and highest cell (x, y) of every box, inclusive.
    nx : int
        Cells per row; cell ``(x, y)`` has index ``y * nx + x``.
    ncells : int

    Returns
    -------
    starts : (ncells + 1,) int64
    items : (starts[-1],) int64
        The boxes in cell ``c`` are ``items[starts[c]:starts[c + 1]]``.
    """
    counts = np.zeros(ncells + 1, dtype=np.int64)
    for f in range(c0.shape[0]):
        for y in range(c0[f, 1], c1[f, 1] + 1):
            for x in range(c0[f, 0], c1[f, 0] + 1):
                counts[y * nx + x + 1] += 1
    starts = np.cumsum(counts)
    items = np.empty(starts[-1], dtype=np.int64)
    fill = starts[:-1].copy()
    for f in range(c0.shape[0]):
        for y in range(c0[f, 1], c1[f, 1] + 1):
            for x in range(c0[f, 0], c1[f, 0] + 1):
                cell = y * nx + x
                items[fill[cell]] = f
                fill[cell] += 1
    return starts, items
