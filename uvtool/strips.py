"""Where a triangle lies within a strip of the plane: what the packer's profiles and the
rasterisers' row spans are made of (numba)."""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["strip_extent", "row_span", "open_links", "next_open", "SPAN_COLUMNS"]

SPAN_COLUMNS = 4  # a rasteriser tests only a face's span in each row once its box is wider than this
# many texels: a sliver across the texture then costs the texels along it, not its box (narrower
# faces scan their box, where the span costs more than it saves)


@numba.njit(cache=True, nogil=True)
def strip_extent(ax, ay, bx, by, cx, cy, lo, hi):  # pragma: no cover - numba
    """Min and max y of the triangle ``(ax, ay), (bx, by), (cx, cy)`` inside the vertical
    strip ``lo <= x <= hi`` (``lo == hi``: on that line); ``(1e300, -1e300)`` where it
    misses the strip. Swap every x with its y for a horizontal strip."""
    ymin, ymax = 1e300, -1e300
    xs = (ax, bx, cx)
    ys = (ay, by, cy)
    for k in range(3):
        x, y = xs[k], ys[k]
        if lo <= x <= hi:
            ymin = min(ymin, y)
            ymax = max(ymax, y)
        x2, y2 = xs[(k + 1) % 3], ys[(k + 1) % 3]
        if x != x2:
            for s in (lo, hi):
                t = (s - x) / (x2 - x)
                if 0.0 <= t <= 1.0:
                    yy = y + t * (y2 - y)
                    ymin = min(ymin, yy)
                    ymax = max(ymax, yy)
    return ymin, ymax


@numba.njit(cache=True, nogil=True, inline="always")
def row_span(x0, y0, x1, y1, x2, y2, py, i0, i1):  # pragma: no cover - numba
    """The pixel columns ``a..b`` (within the box's ``i0..i1``) whose centres ``i + 0.5`` on
    the line ``y = py`` may lie in the triangle: where it meets the line
    (:func:`strip_extent`), widened by one column, so a rasteriser tests a sliver across the
    texture along itself, not its bounding box (a disc of 40k slivers from a hub at 1024:
    8.3 -> 0.4 s). Where it misses the line (a row the box adds beyond the triangle), the
    whole box row."""
    lo, hi = strip_extent(y0, x0, y1, x1, y2, x2, py, py)
    if lo > hi:
        return i0, i1
    a = int(max(np.floor(lo - 0.5) - 1.0, float(i0)))  # floats clamped first, as the box is
    b = int(min(np.ceil(hi - 0.5) + 1.0, float(i1)))
    return a, b


@numba.njit(cache=True, nogil=True, inline="always")
def next_open(ahead, j, i):  # pragma: no cover - numba
    """The first column at or after ``i`` of row ``j`` whose link ``ahead[j, i]`` is itself (not
    yet settled; the row's length past the last), halving the links walked: rasterisers link a
    settled texel to the next one (``ahead[j, i] = i + 1``) and walk only the others."""
    while ahead[j, i] != i:
        ahead[j, i] = ahead[j, ahead[j, i]]
        i = ahead[j, i]
    return i


@numba.njit(cache=True, nogil=True)
def open_links(rows, columns):  # pragma: no cover - numba
    """(rows, columns + 1) int32 links of rows where nothing is settled yet: each column its own
    (:func:`next_open`; the last, ``columns``, ends every walk)."""
    ahead = np.empty((rows, columns + 1), np.int32)
    for j in range(rows):
        for i in range(columns + 1):
            ahead[j, i] = i
    return ahead
