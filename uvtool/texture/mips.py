"""Gutter filling and mip chains.

* ``dilate``: every empty texel within ``padding`` texels of a chart takes the
  colour of the nearest chart texel (Euclidean distance), so
  bilinear and mipmapped lookups near chart borders fetch chart colours
  instead of the background.
* ``mip_chain``: level k + 1 averages 2 x 2 texels of level k, in linear
  light for colour (sRGB decoded, averaged, re-encoded; IEC 61966-2-1),
  as renormalised vectors for normal maps, down to 1 x 1. Sizes must be
  powers of two (the caller rounds up).
"""

from __future__ import annotations

import numba
import numpy as np

from ..threads import over_rows
from .normalmap import renormalise

__all__ = ["srgb_to_linear", "linear_to_srgb", "dilate", "mip_chain", "leaks_per_level", "next_pow2"]


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    c = np.clip(np.asarray(c, dtype=np.float64), 0, 1)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1 / 2.4) - 0.055)


def next_pow2(n: int) -> int:
    return 1 << max(int(n) - 1, 0).bit_length()


def dilate(image: np.ndarray, filled: np.ndarray, padding: int) -> tuple[np.ndarray, np.ndarray]:
    """Fill empty texels within ``padding`` texels (Euclidean) of a filled one with
    the colour of the nearest filled texel (among equally near ones, the first in
    :func:`_offsets`' order).

    Returns the image (h, w, c) float64 and the new filled mask (h, w).

    Each empty texel looks through the offsets of the disc of radius ``padding``,
    nearest first, until one is filled: linear in the texels, on every thread
    (a distance transform of the whole image took 0.5 s of a 2048^2 bake, and
    0.3 s more to gather its answer).
    """
    filled = np.ascontiguousarray(filled, dtype=bool)
    out = np.array(image, dtype=np.float64)  # a copy
    if padding <= 0 or filled.all() or not filled.any():
        return out, filled.copy()
    h, w = filled.shape
    grown = filled.copy()
    img, offsets = out.reshape(h, w, -1), _offsets(int(padding))
    over_rows(h, lambda lo, hi: _dilate(img, filled, offsets, grown, lo, hi), least=64)
    return out, grown


def _offsets(padding: int) -> np.ndarray:
    """(k, 2) int64 offsets (dy, dx) of the disc ``dy^2 + dx^2 <= padding^2`` without
    (0, 0), by distance, then dy, then dx."""
    r = np.arange(-padding, padding + 1)
    dy, dx = (a.ravel() for a in np.meshgrid(r, r, indexing="ij"))
    d = dy * dy + dx * dx
    keep = (d > 0) & (d <= padding * padding)
    order = np.lexsort((dx[keep], dy[keep], d[keep]))
    return np.column_stack([dy[keep][order], dx[keep][order]]).astype(np.int64)


@numba.njit(cache=True, nogil=True)
def _dilate(img, filled, offsets, grown, lo, hi):  # pragma: no cover - numba
    """Rows ``lo..hi`` of :func:`dilate`: each empty texel takes the first filled one of ``offsets``."""
    h, w, c = img.shape
    for y in range(lo, hi):
        for x in range(w):
            if filled[y, x]:
                continue
            for k in range(len(offsets)):
                yy, xx = y + offsets[k, 0], x + offsets[k, 1]
                if 0 <= yy < h and 0 <= xx < w and filled[yy, xx]:
                    for ch in range(c):
                        img[y, x, ch] = img[yy, xx, ch]
                    grown[y, x] = True
                    break


def _halve(a: np.ndarray) -> np.ndarray:
    """The (h/2, w/2, c) means of 2 x 2 blocks of ``a`` (h, w, c) (a side of 1 stays 1),
    from four strided views summed in the order numpy's ``mean`` over the reshaped
    blocks sums three-channel images (the same bits there; 0.30 -> 0.11 s for 2048^2 x 3)."""
    rows = (a[0::2], a[1::2]) if a.shape[0] > 1 else (a,)
    parts = [r[:, k::2] for r in rows for k in ((0, 1) if a.shape[1] > 1 else (0,))]
    total = parts[0] + parts[1] if len(parts) > 1 else parts[0].copy()
    for p in parts[2:]:
        total += p
    total /= len(parts)
    return total


def mip_chain(image: np.ndarray, kind: str = "colour") -> list[np.ndarray]:
    """Levels 0..log2(size) of an (h, w, c) float image in [0, 1] (h, w powers of two).

    ``kind``: ``colour`` averages in linear light (sRGB decoded, re-encoded);
    ``normal`` averages the vectors and renormalises them (a zero average
    becomes the flat normal); ``data`` averages the values.
    """
    h, w = image.shape[:2]
    if h & (h - 1) or w & (w - 1):
        raise ValueError(f"mip chains need power-of-two sizes, got {w}x{h}")
    if kind not in ("colour", "normal", "data"):
        raise ValueError(f"unknown image kind {kind!r}")
    image = np.asarray(image, dtype=np.float64)
    level = srgb_to_linear(image) if kind == "colour" else image
    out = [image]  # level 0 as given: no decode/encode round trip
    while level.shape[0] > 1 or level.shape[1] > 1:
        level = _halve(level)
        if kind == "colour":
            out.append(linear_to_srgb(level))
        elif kind == "normal":
            out.append(renormalise(level))
        else:
            out.append(level)
    return out


def leaks_per_level(coverage: np.ndarray, filled: np.ndarray, levels: int | None = None) -> list[int]:
    """Texels, per mip level, that are inside a chart (a covered texel below them)
    yet average in background (a texel neither covered nor gutter-filled); for
    the first ``levels`` levels (default: all, sizes powers of two)."""
    inside = coverage > 0
    background = ~filled
    out = []
    while True:
        out.append(int(np.count_nonzero(inside & background)))
        if (inside.shape[0] <= 1 and inside.shape[1] <= 1) or len(out) == levels:
            return out
        inside, background = _any2x2(inside), _any2x2(background)


def _any2x2(a: np.ndarray) -> np.ndarray:
    """(h/2, w/2) bool: each 2x2 block of ``a`` (h, w) has a True (an axis of 1 stays 1);
    by strided ORs, 15x faster than a reshape's ``any(axis=(1, 3))``."""
    if a.shape[0] > 1:
        a = a[0::2] | a[1::2]
    if a.shape[1] > 1:
        a = a[:, 0::2] | a[:, 1::2]
    return a
