"""Packing charts into [0,1]^2 at a texture resolution.

1. Every chart is scaled to one texel density (its UV area equals its 3D
   area) and, with ``rotate``, turned to its minimal-area bounding rectangle
   (rotating calipers on the convex hull), lying landscape.
2. Rectangles, in whole texels, are packed bottom-left on a skyline, tallest
   first, inside ``[padding, R - padding]^2``, each followed by ``padding`` free
   texels: charts never share a texel, and border texels stay empty.
3. A binary search finds the largest texel density that fits.

With ``mip_safe=K`` rectangles are measured and placed in blocks of 2^K
texels, with at least one free block between charts, so no texel of mip
level K holds two charts (and bilinear filtering at level K does not reach
into a neighbour).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from scipy.spatial import ConvexHull, QhullError

from ..errors import MeshDataError
from ..topology import double_areas

__all__ = ["PackResult", "pack_charts", "min_area_rotation"]


@dataclass(frozen=True)
class PackResult:
    """UVs in [0,1]^2 and the packing's figures.

    Attributes
    ----------
    uv : list of (p_i, 2) float64, one per chart
    texels_per_unit : float
        Texels per unit of surface length.
    used_height : int
        Texel rows the packing used (of ``resolution``).
    """

    uv: list
    texels_per_unit: float
    used_height: int


def min_area_rotation(P: np.ndarray) -> float:
    """Angle (radians) that turns the points' minimal-area bounding rectangle to the axes, landscape."""
    if len(P) < 3:
        d = P[-1] - P[0] if len(P) > 1 else np.array([1.0, 0.0])
        return -float(np.arctan2(d[1], d[0]))
    try:
        hull = P[ConvexHull(P).vertices]
    except QhullError:  # collinear points
        d = P - P.mean(axis=0)
        _, _, vt = np.linalg.svd(d, full_matrices=False)
        return -float(np.arctan2(vt[0, 1], vt[0, 0]))
    edges = np.roll(hull, -1, axis=0) - hull
    angles = np.unique(np.mod(np.arctan2(edges[:, 1], edges[:, 0]), np.pi / 2))
    c, s = np.cos(angles), np.sin(angles)
    # Rotate the hull by -angle for each candidate, take the bounding-box area.
    x = hull[:, 0][None] * c[:, None] + hull[:, 1][None] * s[:, None]
    y = -hull[:, 0][None] * s[:, None] + hull[:, 1][None] * c[:, None]
    w, h = np.ptp(x, axis=1), np.ptp(y, axis=1)
    k = int(np.argmin(w * h))
    angle = -angles[k]
    if h[k] > w[k]:
        angle -= np.pi / 2
    return float(angle)


def _rotate(P: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return P @ np.array([[c, s], [-s, c]])


@numba.njit(cache=True)
def _skyline(widths, heights, order, bin_w, bin_h, xs, ys):
    """Bottom-left skyline packing; returns False if a rectangle does not fit."""
    sx = np.zeros(len(widths) * 2 + 2, dtype=np.int64)  # skyline segments: x start, width, height
    sw = np.zeros_like(sx)
    sh = np.zeros_like(sx)
    n = 1
    sx[0], sw[0], sh[0] = 0, bin_w, 0
    for r in order:
        w, h = widths[r], heights[r]
        best_y, best_x, best_i = 1 << 60, 1 << 60, -1
        for i in range(n):
            if sx[i] + w > bin_w:
                break
            # Height of the skyline under [sx[i], sx[i] + w).
            y = 0
            j = i
            covered = 0
            while covered < w:
                if sh[j] > y:
                    y = sh[j]
                covered += sw[j] if j > i else sw[j]
                j += 1
                if covered < w and j >= n:
                    y = 1 << 60
                    break
            if y + h <= bin_h and (y < best_y or (y == best_y and sx[i] < best_x)):
                best_y, best_x, best_i = y, sx[i], i
        if best_i < 0:
            return False
        xs[r], ys[r] = best_x, best_y
        # Replace the covered part of the skyline by one segment at best_y + h.
        x0, x1 = best_x, best_x + w
        nx_ = np.empty_like(sx)
        nw_ = np.empty_like(sw)
        nh_ = np.empty_like(sh)
        k = 0
        inserted = False
        for i in range(n):
            a, b = sx[i], sx[i] + sw[i]
            if b <= x0 or a >= x1:
                if a >= x1 and not inserted:
                    nx_[k], nw_[k], nh_[k] = x0, w, best_y + h
                    k += 1
                    inserted = True
                nx_[k], nw_[k], nh_[k] = a, sw[i], sh[i]
                k += 1
                continue
            if a < x0:
                nx_[k], nw_[k], nh_[k] = a, x0 - a, sh[i]
                k += 1
            if not inserted:
                nx_[k], nw_[k], nh_[k] = x0, w, best_y + h
                k += 1
                inserted = True
            if b > x1:
                nx_[k], nw_[k], nh_[k] = x1, b - x1, sh[i]
                k += 1
        if not inserted:
            nx_[k], nw_[k], nh_[k] = x0, w, best_y + h
            k += 1
        # Merge neighbours of equal height.
        n = 0
        for i in range(k):
            if n > 0 and nh_[i] == sh[n - 1] and sx[n - 1] + sw[n - 1] == nx_[i]:
                sw[n - 1] += nw_[i]
            else:
                sx[n], sw[n], sh[n] = nx_[i], nw_[i], nh_[i]
                n += 1
    return True


def pack_charts(
    charts: list,
    resolution: int = 1024,
    padding: int = 2,
    rotate: bool = True,
    mip_safe: int | None = None,
) -> PackResult:
    """Pack charts into [0,1]^2.

    Parameters
    ----------
    charts : list of (UV, F, area_3d)
        Each chart's UVs (p, 2), local faces (q, 3) and total 3D area.
    resolution : int
        Texture size in texels.
    padding : int
        Free texels between charts and along the border.
    rotate : bool
        Turn charts to their minimal-area bounding rectangle.
    mip_safe : int, optional
        Make mip level ``mip_safe`` free of texels shared between charts.

    Raises
    ------
    MeshDataError
        If the charts cannot fit at this resolution even at one texel each.
    """
    if resolution < 4 or padding < 0:
        raise MeshDataError("resolution must be at least 4 and padding non-negative")
    block = 1 << mip_safe if mip_safe else 1
    gap = max(padding, block if mip_safe else 0)
    bin_size = resolution - 2 * padding
    if bin_size <= gap:
        raise MeshDataError(f"padding {padding} leaves no room in a {resolution} texture")
    shapes = []
    total = 0.0
    for UV, F, area3d in charts:
        P = UV - UV.min(axis=0)
        if rotate:
            P = _rotate(P, min_area_rotation(P))
        uv_area = float(np.abs(double_areas(P, F)).sum()) / 2
        density = np.sqrt(area3d / uv_area) if uv_area > 0 and area3d > 0 else 1.0
        P = (P - P.min(axis=0)) * density  # world units: UV area = 3D area
        shapes.append(P)
        total += float(area3d)
    ext = np.array([P.max(axis=0) for P in shapes])  # (c, 2)
    bins = (bin_size + gap) // block

    def attempt(scale):
        w = np.ceil(ext[:, 0] * scale).astype(np.int64) + gap
        h = np.ceil(ext[:, 1] * scale).astype(np.int64) + gap
        w, h = -(-w // block), -(-h // block)
        order = np.lexsort((-w, -h)).astype(np.int64)
        xs = np.zeros(len(w), dtype=np.int64)
        ys = np.zeros(len(w), dtype=np.int64)
        ok = _skyline(w, h, order, bins, bins, xs, ys)
        return ok, xs * block, ys * block, int((ys + h).max() * block)

    # Largest texel density that fits: at most utilization 1, at least one texel per chart.
    hi = bin_size / np.sqrt(max(total, 1e-300))
    lo = 0.0
    ok, xs, ys, used = attempt(lo)
    if not ok:
        raise MeshDataError(
            f"{len(shapes)} charts do not fit in a {resolution}x{resolution} texture with padding {padding}; "
            "raise --resolution or lower --padding"
        )
    best = (lo, xs, ys, used)
    while hi - lo > 1e-3 * hi:
        mid = (lo + hi) / 2
        ok, xs, ys, used = attempt(mid)
        if ok:
            lo, best = mid, (mid, xs, ys, used)
        else:
            hi = mid
    scale, xs, ys, used = best
    out = [(P * scale + [x + padding, y + padding]) / resolution for P, x, y in zip(shapes, xs, ys, strict=True)]
    return PackResult(out, float(scale), used)
