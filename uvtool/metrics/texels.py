"""Texel use of a UV layout at a texture resolution.

The layout is rasterised into an R x R chart map over [0,1]^2 (UVs outside it
are not wrapped): a texel is *covered* by a face when its centre
``((i + 0.5) / R, (j + 0.5) / R)`` lies in the face's closed triangle.

* utilization: covered texels / R^2.
* clashes per mip level L (texel blocks of 2^L x 2^L level-0 texels, as a
  mip level averages them): blocks whose covered texels belong to two or more
  charts, so filtering there mixes charts (TexMetro's texel clashes).
* density: texels per unit of surface length of each face,
  ``sqrt(|A_uv| R^2 / A_3d)``; area-weighted p10, p50, p90.
"""

from __future__ import annotations

import numba
import numpy as np

from ..geometry import stacked_copies
from ..strips import SPAN_COLUMNS, next_open, open_links, row_span
from .distortion import weighted_quantile

__all__ = ["chart_map", "clash_blocks", "clash_levels", "clashes_per_mip", "covered_blocks", "texel_summary"]

EMPTY, MIXED = -1, -2


@numba.njit(cache=True, nogil=True)
def _raster(UV, FUV, chart, valid, R, out):
    """Every valid face's texels into ``out`` (chart id, or MIXED where two charts meet).
    A mixed texel can change no more, so each row keeps, by path-halving links, the next
    texel not yet mixed (``ahead``), and faces walk only those: faces stacked many deep (each
    over much of the texture, in charts of their own) cost their rows once the texels under
    them are mixed, not their texels again."""
    eps = 1e-12
    ahead = open_links(R, R)
    for f in range(FUV.shape[0]):
        if not valid[f]:
            continue
        u0, u1, u2 = FUV[f, 0], FUV[f, 1], FUV[f, 2]
        x0, y0 = UV[u0, 0] * R, UV[u0, 1] * R
        x1, y1 = UV[u1, 0] * R, UV[u1, 1] * R
        x2, y2 = UV[u2, 0] * R, UV[u2, 1] * R
        area = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)
        if area == 0.0 or not np.isfinite(area):
            continue
        s = 1.0 if area > 0 else -1.0
        tol = eps * abs(area)
        # Clamp in floating point before converting: a UV of 1e20 must not overflow the integers.
        i0 = int(max(np.floor(min(x0, x1, x2) - 0.5), 0.0))
        i1 = int(min(np.ceil(max(x0, x1, x2) - 0.5), R - 1.0))
        j0 = int(max(np.floor(min(y0, y1, y2) - 0.5), 0.0))
        j1 = int(min(np.ceil(max(y0, y1, y2) - 0.5), R - 1.0))
        c = chart[f]
        wide = i1 - i0 > SPAN_COLUMNS
        for j in range(j0, j1 + 1):
            py = j + 0.5
            a, b = row_span(x0, y0, x1, y1, x2, y2, py, i0, i1) if wide else (i0, i1)
            if a > b:  # a face beside the texture, or a row its box adds beyond it
                continue
            i = next_open(ahead, j, a)
            while i <= b:
                px = i + 0.5
                w0 = s * ((x1 - px) * (y2 - py) - (y1 - py) * (x2 - px))
                w1 = s * ((x2 - px) * (y0 - py) - (y2 - py) * (x0 - px))
                w2 = s * ((x0 - px) * (y1 - py) - (y0 - py) * (x1 - px))
                if w0 >= -tol and w1 >= -tol and w2 >= -tol:
                    cur = out[j, i]
                    if cur == -1:
                        out[j, i] = c
                    elif cur != c:
                        out[j, i] = -2
                        ahead[j, i] = i + 1
                i = next_open(ahead, j, i + 1)


def chart_map(UV: np.ndarray, FUV: np.ndarray, chart: np.ndarray, valid: np.ndarray, resolution: int) -> np.ndarray:
    """Rasterise faces into an (R, R) int64 map: chart id, ``EMPTY`` (-1) or ``MIXED`` (-2).

    Row ``j`` is ``v`` in ``[j / R, (j + 1) / R)`` (row 0 at the bottom, as UVs).

    Parameters
    ----------
    UV : (p, 2) float64
    FUV : (m, 3) int64
        The faces' UV corners (indexed where they are read: no (m, 3, 2) copy, 250 MB at 5M faces).
    chart : (m,) int64 chart of each face
    valid : (m,) bool faces to rasterise
    resolution : int
    """
    out = np.full((resolution, resolution), EMPTY, dtype=np.int64)
    UV = np.ascontiguousarray(UV, dtype=np.float64)
    FUV = np.ascontiguousarray(FUV, dtype=np.int64)
    chart, valid = np.asarray(chart, dtype=np.int64), np.asarray(valid)
    idx = np.flatnonzero(valid)
    copies = stacked_copies(UV, FUV[idx], 1.0)
    if copies is not None:
        chart, valid = _one_per_copy(chart, valid, idx, *copies)
    _raster(UV, FUV, chart, valid, resolution, out)
    return out


def _one_per_copy(chart: np.ndarray, valid: np.ndarray, idx: np.ndarray, first: np.ndarray, copy_of: np.ndarray):
    """``(chart, valid)`` with one valid face per set of copies (:func:`~uvtool.geometry.stacked_copies`
    of the valid faces ``idx``), labelled with their chart, or ``MIXED`` when they lie in several
    (their texels end mixed either way): the same chart map, as a texel's final state depends
    only on the charts covering it."""
    lo = np.full(len(first), np.iinfo(np.int64).max)
    hi = np.full(len(first), np.iinfo(np.int64).min)
    np.minimum.at(lo, copy_of, chart[idx])
    np.maximum.at(hi, copy_of, chart[idx])
    kept = idx[first]
    chart = chart.copy()
    chart[kept] = np.where(lo == hi, lo, MIXED)
    valid = np.zeros(len(valid), dtype=bool)
    valid[kept] = True
    return chart, valid


def clash_levels(cmap: np.ndarray):
    """Yield, for mip level 0, 1, ... down to 1 x 1, the (h, w) bool map of texel
    blocks holding two or more charts (row 0 at the bottom, as ``cmap``).

    Level ``L`` halves the previous level (odd sizes padded with empty texels).
    """
    big = np.iinfo(np.int64).max
    lo = np.where(cmap >= 0, cmap, big)
    hi = np.where(cmap >= 0, cmap, -1)
    mixed = cmap == MIXED
    while True:
        yield mixed | ((hi >= 0) & (lo != hi))
        if lo.shape[0] <= 1 and lo.shape[1] <= 1:
            return
        lo, hi, mixed = (_reduce(a, op, pad) for a, op, pad in ((lo, np.minimum, big), (hi, np.maximum, -1),
                                                                  (mixed, np.logical_or, False)))


def clashes_per_mip(cmap: np.ndarray) -> list[int]:
    """Texel blocks holding two or more charts, at every mip level down to 1 x 1."""
    return [int(np.count_nonzero(m)) for m in clash_levels(cmap)]


def clash_blocks(cmap: np.ndarray, level: int) -> np.ndarray:
    """(h, w) bool: the blocks of mip level ``level`` (the last level beyond it) that mix charts."""
    for k, mask in enumerate(clash_levels(cmap)):
        if k == level:
            return mask
    return mask


def covered_blocks(cmap: np.ndarray, level: int) -> np.ndarray:
    """(h, w) bool: the blocks of mip level ``level`` holding any covered texel."""
    covered = cmap != EMPTY
    for _ in range(level):
        if covered.shape[0] <= 1 and covered.shape[1] <= 1:
            break
        covered = _reduce(covered, np.logical_or, False)
    return covered


def _reduce(a: np.ndarray, op, pad):
    h, w = a.shape
    if h % 2 or w % 2:
        a = np.pad(a, ((0, h % 2), (0, w % 2)), constant_values=pad)
    return op(op(a[0::2, 0::2], a[1::2, 0::2]), op(a[0::2, 1::2], a[1::2, 1::2]))


def texel_summary(cmap: np.ndarray, area_uv: np.ndarray, area_3d: np.ndarray, measured: np.ndarray) -> dict:
    """The ``texels`` section of the report for a chart map at resolution R."""
    R = cmap.shape[0]
    density = {"p10": None, "p50": None, "p90": None}
    if measured.any():
        d = np.sqrt(np.abs(area_uv[measured]) * R * R / area_3d[measured])
        w = area_3d[measured]
        density = dict(zip(("p10", "p50", "p90"), weighted_quantile(d, w, [0.1, 0.5, 0.9]), strict=True))
    return {
        "resolution": int(R),
        "utilization": float(np.count_nonzero(cmap != EMPTY)) / (R * R),
        "clashes_per_mip": clashes_per_mip(cmap),
        "density": density,
    }
