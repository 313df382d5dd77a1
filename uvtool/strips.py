"""Where a triangle lies within a strip of the plane: what the packer's profiles and the
rasterisers' row spans are made of (numba)."""

from __future__ import annotations

import numba

__all__ = ["strip_extent", "SPAN_COLUMNS"]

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
