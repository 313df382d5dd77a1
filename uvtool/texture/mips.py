"""Gutter filling and mip chains.

* ``dilate``: ``padding`` rounds; each round gives every empty texel next to a
  filled one the mean of its filled 4-neighbours, so bilinear and mipmapped
  lookups near chart borders fetch chart colours instead of the background.
* ``mip_chain``: level k + 1 averages 2 x 2 texels of level k, in linear
  light for colour (sRGB decoded, averaged, re-encoded; IEC 61966-2-1),
  down to 1 x 1. Sizes must be powers of two (the caller rounds up).
"""

from __future__ import annotations

import numpy as np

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
    """Grow ``image`` (h, w, c) from texels where ``filled`` (h, w) by ``padding`` texels.

    Returns the image and the new filled mask.
    """
    img = image.astype(np.float64).copy()
    mask = filled.astype(bool).copy()
    for _ in range(padding):
        total = np.zeros_like(img)
        count = np.zeros(mask.shape)
        for dy, dx in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            src_mask = np.roll(mask, (dy, dx), axis=(0, 1))
            src = np.roll(img, (dy, dx), axis=(0, 1))
            # no wrap-around across the image border
            if dy == 1:
                src_mask[0] = False
            elif dy == -1:
                src_mask[-1] = False
            if dx == 1:
                src_mask[:, 0] = False
            elif dx == -1:
                src_mask[:, -1] = False
            total += np.where(src_mask[..., None], src, 0.0)
            count += src_mask
        grow = ~mask & (count > 0)
        if not grow.any():
            break
        img[grow] = total[grow] / count[grow][:, None]
        mask |= grow
    return img, mask


def mip_chain(image: np.ndarray, srgb: bool = True) -> list[np.ndarray]:
    """Levels 0..log2(size) of an (h, w, c) float image in [0, 1] (h, w powers of two)."""
    h, w = image.shape[:2]
    if h & (h - 1) or w & (w - 1):
        raise ValueError(f"mip chains need power-of-two sizes, got {w}x{h}")
    level = srgb_to_linear(image) if srgb else np.asarray(image, dtype=np.float64)
    out = [level]
    while level.shape[0] > 1 or level.shape[1] > 1:
        hh, ww = max(level.shape[0] // 2, 1), max(level.shape[1] // 2, 1)
        level = level.reshape(hh, level.shape[0] // hh, ww, level.shape[1] // ww, -1).mean(axis=(1, 3))
        out.append(level)
    return [linear_to_srgb(x) for x in out] if srgb else out


def leaks_per_level(coverage: np.ndarray, filled: np.ndarray) -> list[int]:
    """Texels, per mip level, that are inside a chart (a covered texel below them)
    yet average in background (a texel neither covered nor gutter-filled)."""
    inside = coverage > 0
    background = ~filled
    out = []
    while True:
        out.append(int(np.count_nonzero(inside & background)))
        if inside.shape[0] <= 1 and inside.shape[1] <= 1:
            return out
        h, w = max(inside.shape[0] // 2, 1), max(inside.shape[1] // 2, 1)
        inside = inside.reshape(h, -1, w, inside.shape[1] // w).any(axis=(1, 3))
        background = background.reshape(h, -1, w, background.shape[1] // w).any(axis=(1, 3))
