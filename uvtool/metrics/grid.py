"""A uniform grid over boxes in the plane: the broad phase of the overlap test
and of the injectivity certificate's segment test."""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from ..csr import sort_row

__all__ = ["bin_boxes", "sort_cells", "face_boxes", "FaceGrid", "face_grid"]


@numba.njit(cache=True, nogil=True)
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


@dataclass(frozen=True)
class FaceGrid:
    """Triangles binned into a uniform grid over their bounding box.

    Attributes
    ----------
    lo, hi : (k, 2) float64
        Bounding box of every triangle.
    origin : (2,) float64
    h : float
        Cell size.
    nx, ny : int
    c0, c1 : (k, 2) int64
        First and last cell (x, y) of every triangle's box, inclusive.
    starts, items : see :func:`bin_boxes`; each cell's boxes ascending by
        their lower x (ties in index order)
    diag : float
        Diagonal of the boxes' bounding box (1 if it is a point): the scale
        of the tolerances of the tests made on the grid.
    """

    lo: np.ndarray
    hi: np.ndarray
    origin: np.ndarray
    h: float
    nx: int
    ny: int
    c0: np.ndarray
    c1: np.ndarray
    starts: np.ndarray
    items: np.ndarray
    diag: float


def face_grid(T: np.ndarray) -> FaceGrid:
    """Bin triangles ``T`` (k, 3, 2), k > 0, into cells about twice their median extent
    (and no more than about four cells per triangle)."""
    return FaceGrid(*_face_grid(np.ascontiguousarray(T, dtype=np.float64)))


@numba.njit(cache=True, nogil=True)
def _face_grid(T):  # pragma: no cover - numba
    """:func:`face_grid`'s fields in one call (a chart of 76 faces spent 120 µs in the
    numpy calls around the kernels, checked once or twice per chart and merge trial)."""
    lo, hi = face_boxes(T)
    return _binned(lo, hi)


@numba.njit(cache=True, nogil=True)
def _binned(lo, hi):  # pragma: no cover - numba
    """The :class:`FaceGrid` fields of the boxes ``lo``, ``hi`` (k, 2)."""
    k = len(lo)
    origin = np.empty(2)
    top = np.empty(2)
    size = np.empty(k)
    for c in range(2):
        origin[c] = lo[:, c].min()
        top[c] = hi[:, c].max()
    for f in range(k):
        size[f] = max(hi[f, 0] - lo[f, 0], hi[f, 1] - lo[f, 1])
    ex, ey = top[0] - origin[0], top[1] - origin[1]
    diag = np.hypot(ex, ey)
    if diag == 0.0:
        diag = 1.0
    h = max(2.0 * np.median(size), max(ex, ey) / 4096, diag * 1e-9)
    while (int(ex / h) + 1) * (int(ey / h) + 1) > 4 * k + 1024:
        h *= 1.5
    nx = int(ex / h) + 1
    ny = int(ey / h) + 1
    c0, c1 = _cells(lo, hi, origin, h, nx, ny)
    starts, items = bin_boxes(c0, c1, nx, nx * ny)
    sort_cells(starts, items, lo)
    return lo, hi, origin, h, nx, ny, c0, c1, starts, items, diag


@numba.njit(cache=True, nogil=True)
def sort_cells(starts, items, lo):  # pragma: no cover - numba
    """Each cell's boxes ascending by their lower x, stably, in place (:func:`uvtool.csr.sort_row`):
    a scan of a cell's pairs then stops looking right of a box at the first box that starts past
    its end (a sweep), so a crowded cell costs its pairs that overlap in x rather than all its pairs.

    Parameters
    ----------
    starts : (cells + 1,) int64
    items : (r,) int64
        :func:`bin_boxes`' lists, reordered within each cell.
    lo : (k, 2) float64
        The boxes' lower corners."""
    x = lo[:, 0].copy()
    for c in range(len(starts) - 1):
        sort_row(items[starts[c]:starts[c + 1]], x)


@numba.njit(cache=True, nogil=True)
def face_boxes(T):
    """Bounding boxes (lo, hi), each (k, 2), of triangles (k, 3, 2)."""
    k = len(T)
    lo = np.empty((k, 2))
    hi = np.empty((k, 2))
    for f in range(k):
        for c in range(2):
            a, b, d = T[f, 0, c], T[f, 1, c], T[f, 2, c]
            lo[f, c] = min(a, min(b, d))
            hi[f, c] = max(a, max(b, d))
    return lo, hi


@numba.njit(cache=True, nogil=True)
def _cells(lo, hi, origin, h, nx, ny):
    """First and last grid cell (x, y) of every box, clamped to the grid."""
    k = len(lo)
    c0 = np.empty((k, 2), np.int64)
    c1 = np.empty((k, 2), np.int64)
    last = (nx - 1, ny - 1)
    for f in range(k):
        for c in range(2):
            c0[f, c] = min(int((lo[f, c] - origin[c]) / h), last[c])
            c1[f, c] = min(int((hi[f, c] - origin[c]) / h), last[c])
    return c0, c1
