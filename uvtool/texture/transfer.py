"""Moving a texture from one UV layout to another of the same faces.

Every texel sample of the target layout knows its face and barycentric point,
hence its coordinates in the source layout; the source image is sampled
there bilinearly, in linear light (sRGB decoded, interpolated, re-encoded),
with the source's wrap mode per axis (repeat, clamp or mirror).
"""

from __future__ import annotations

import numpy as np

from ..mesh import CLAMP_TO_EDGE, MIRRORED_REPEAT, REPEAT
from .mips import linear_to_srgb, srgb_to_linear

__all__ = ["sample_bilinear"]


def _wrap(x: np.ndarray, n: int, mode: int) -> np.ndarray:
    if mode == CLAMP_TO_EDGE:
        return np.clip(x, 0, n - 1)
    if mode == MIRRORED_REPEAT:
        period = 2 * n
        x = np.mod(x, period)
        return np.where(x >= n, period - 1 - x, x)
    return np.mod(x, n)


def sample_bilinear(image: np.ndarray, UV: np.ndarray, wrap=(REPEAT, REPEAT), srgb: bool = True) -> np.ndarray:
    """Sample an (h, w, c) image at UVs (n, 2) (origin bottom-left).

    ``image`` is uint8 (values / 255) or float in [0, 1]. With ``srgb`` the
    first three channels are interpolated in linear light and re-encoded;
    otherwise every channel is interpolated as is (heights, data maps).
    Texel centres sit at ``((i + 0.5) / w, 1 - (j + 0.5) / h)`` as in OpenGL;
    returns (n, c) float64 in [0, 1] (c = 3 with ``srgb``).
    """
    h, w = image.shape[:2]
    if image.dtype == np.uint8:
        # Decode only the texels fetched, through a 256-entry table: no float copy of the whole
        # picture (a 12000^2 RGBA image is 4.6 GB as float64).
        table = np.arange(256) / 255.0
        table = srgb_to_linear(table) if srgb else table
        pixels = image[..., :3] if srgb else image

        def fetch(j, i):
            return table[pixels[j, i]]
    else:
        values = np.asarray(image, dtype=np.float64)
        lin = srgb_to_linear(values[..., :3]) if srgb else values

        def fetch(j, i):
            return lin[j, i]
    x = UV[:, 0] * w - 0.5
    y = (1.0 - UV[:, 1]) * h - 0.5
    x0, y0 = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    xa, xb = _wrap(x0, w, wrap[0]), _wrap(x0 + 1, w, wrap[0])
    ya, yb = _wrap(y0, h, wrap[1]), _wrap(y0 + 1, h, wrap[1])
    top = fetch(ya, xa) * (1 - fx) + fetch(ya, xb) * fx
    bottom = fetch(yb, xa) * (1 - fx) + fetch(yb, xb) * fx
    out = top * (1 - fy) + bottom * fy
    return linear_to_srgb(out) if srgb else out
