"""Texture lookups as a GPU does them: mip chains, footprints, filters and wraps.

A lookup gets a texture coordinate ``(u, v)`` (uvtool's space, origin
bottom-left) and its screen derivatives ``J = [[∂u/∂x, ∂u/∂y], [∂v/∂x, ∂v/∂y]]``.
In texels of level 0 (``w x h``) the pixel's footprint has the axes
``a_x = (w ∂u/∂x, h ∂v/∂x)`` and ``a_y = (w ∂u/∂y, h ∂v/∂y)``.

* ``nearest``: the texel holding ``(u, v)`` on level 0.
* ``bilinear``: the four nearest texel centres on level 0, weighted.
* ``trilinear``: level ``λ = log2 ρ`` with ``ρ = max(|a_x|, |a_y|)``, the
  longer footprint axis (OpenGL 4.6, eq. 8.7); bilinear on ``⌊λ⌋`` and
  ``⌊λ⌋ + 1`` blended by the fraction; ``λ <= 0`` is magnification (level 0
  bilinear).
* ``anisotropic:N`` (EXT_texture_filter_anisotropic): with ``P_max``,
  ``P_min`` the longer and shorter axis lengths, ``n = min(⌈P_max / P_min⌉, N)``
  trilinear probes at level ``log2(P_max / n)``, evenly spaced along the longer
  axis across the footprint, averaged.

Texel centres sit at ``((i + 0.5) / w, 1 - (j + 0.5) / h)``, row 0 the top
of the picture. Wrap modes are glTF's (repeat, clamp to edge, mirrored
repeat) per axis, applied on every level. Level ``k + 1`` box-averages
``2 x 2`` texels of level ``k`` (sizes halve, rounded down, to 1 x 1); colour
textures are decoded from sRGB first, so filtering happens in linear light,
and normal maps are decoded to vectors (renormalised after the lookup).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from ..errors import MeshDataError
from ..mesh import CLAMP_TO_EDGE, MIRRORED_REPEAT, REPEAT
from ..threads import over_rows

__all__ = ["FILTERS", "MipTexture", "lookup", "parse_filter"]

FILTERS = ("nearest", "bilinear", "trilinear", "anisotropic")
_MODE = {name: k for k, name in enumerate(FILTERS)}
_WRAP_CODE = {REPEAT: 0, CLAMP_TO_EDGE: 1, MIRRORED_REPEAT: 2}


def parse_filter(text: str) -> tuple[str, int]:
    """``"anisotropic:8"`` -> ``("anisotropic", 8)``; other names get 1 probe.

    Raises
    ------
    MeshDataError
        For an unknown name or a probe count outside 1..64.
    """
    name, _, n = text.partition(":")
    if name not in FILTERS:
        raise MeshDataError(f"unknown filter {text!r} (one of: nearest, bilinear, trilinear, anisotropic[:N])")
    if n and name != "anisotropic":
        raise MeshDataError(f"only anisotropic filtering takes a probe count, got {text!r}")
    try:
        probes = int(n) if n else (8 if name == "anisotropic" else 1)
    except ValueError:
        raise MeshDataError(f"the anisotropic probe count must be an integer, got {n!r}") from None
    if not 1 <= probes <= 64:
        raise MeshDataError(f"the anisotropic probe count must be within 1..64, got {probes}")
    return name, probes


def _halve(level: np.ndarray) -> np.ndarray:
    """The next mip level: 2 x 2 box average (an odd last row/column dropped, as the
    sizes round down), as four strided slices (5x faster than a reshaped mean)."""
    h, w = level.shape[:2]
    if h > 1:
        level = (level[0:h - 1:2] + level[1:h:2]) * np.float32(0.5)
    if w > 1:
        level = (level[:, 0:w - 1:2] + level[:, 1:w:2]) * np.float32(0.5)
    return level


@dataclass(frozen=True)
class MipTexture:
    """A texture's mip chain, every level in one flat buffer.

    Attributes
    ----------
    texels : (t, c) float32
        Linear values of all levels, level after level, rows top to bottom.
    offsets, widths, heights : (L,) int64
        Where level ``k`` starts in ``texels`` and its size.
    wrap : (2,) int
        glTF wrap modes along u and v.
    kind : str
        ``colour`` (linear light; sRGB on output), ``data`` or ``normal``.
    """

    texels: np.ndarray
    offsets: np.ndarray
    widths: np.ndarray
    heights: np.ndarray
    wrap: tuple[int, int] = (REPEAT, REPEAT)
    kind: str = "colour"

    @property
    def channels(self) -> int:
        return self.texels.shape[1]

    @classmethod
    def from_levels(cls, levels: list[np.ndarray], wrap=(REPEAT, REPEAT), kind: str = "colour") -> MipTexture:
        """From decoded levels (each (h, w, c) float, already linear/decoded)."""
        for mode in wrap:
            if mode not in _WRAP_CODE:
                raise MeshDataError(f"unknown wrap mode {mode}")
        sizes = [lv.shape[0] * lv.shape[1] for lv in levels]
        offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        texels = np.concatenate([lv.reshape(-1, lv.shape[2]) for lv in levels]).astype(np.float32)
        return cls(texels, offsets, np.array([lv.shape[1] for lv in levels], np.int64),
                   np.array([lv.shape[0] for lv in levels], np.int64), tuple(wrap), kind)

    @classmethod
    def from_pixels(cls, pixels: np.ndarray, wrap=(REPEAT, REPEAT), kind: str = "colour",
                    levels: list[np.ndarray] | None = None) -> MipTexture:
        """From an (h, w, c) uint8 picture (row 0 on top): decoded per ``kind`` and
        its chain built by box filtering, unless ``levels`` (the file's own mips,
        uint8, level 1 onwards) are given."""
        from ..texture.mips import srgb_to_linear

        def decode(p):
            p = np.asarray(p)
            x = p.astype(np.float32) / 255.0 if p.dtype == np.uint8 else p.astype(np.float32)
            if x.ndim == 2:
                x = x[:, :, None]
            if kind == "colour":
                table = srgb_to_linear(np.arange(256) / 255.0).astype(np.float32)
                x[..., :3] = table[p[..., :3]] if p.dtype == np.uint8 else srgb_to_linear(x[..., :3])
            elif kind == "normal":
                x = x[..., :3] * 2 - 1
            return x

        if levels:
            return cls.from_levels([decode(pixels)] + [decode(lv) for lv in levels], wrap, kind)
        first = decode(pixels)
        sizes = [first.shape[:2]]
        while sizes[-1] != (1, 1):
            h, w = sizes[-1]
            sizes.append((max(h // 2, 1), max(w // 2, 1)))
        counts = [h * w for h, w in sizes]
        offsets = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        texels = np.empty((sum(counts), first.shape[2]), dtype=np.float32)
        level = first
        for (h, w), o in zip(sizes, offsets):
            texels[o:o + h * w] = level.reshape(-1, level.shape[2])
            level = _halve(level)
        return cls(texels, offsets, np.array([w for _, w in sizes], np.int64),
                   np.array([h for h, _ in sizes], np.int64), tuple(wrap), kind)


@numba.njit(cache=True, inline="always")
def _wrap(x, n, mode):
    if mode == 1:
        return min(max(x, 0), n - 1)
    if mode == 2:
        p = 2 * n
        x = x % p
        return p - 1 - x if x >= n else x
    return x % n


@numba.njit(cache=True)
def _bilinear(tex, offs, ws, hs, lev, u, v, ws_mode, wt_mode, acc, weight):
    w, h = ws[lev], hs[lev]
    x = u * w - 0.5
    y = (1.0 - v) * h - 0.5
    x = min(max(x, -1e9), 1e9)  # no integer overflow far outside the texture
    y = min(max(y, -1e9), 1e9)
    x0, y0 = math.floor(x), math.floor(y)
    fx, fy = x - x0, y - y0
    xa, xb = _wrap(int(x0), w, ws_mode), _wrap(int(x0) + 1, w, ws_mode)
    ya, yb = _wrap(int(y0), h, wt_mode), _wrap(int(y0) + 1, h, wt_mode)
    o = offs[lev]
    for c in range(tex.shape[1]):
        t = tex[o + ya * w + xa, c] * (1 - fx) + tex[o + ya * w + xb, c] * fx
        b = tex[o + yb * w + xa, c] * (1 - fx) + tex[o + yb * w + xb, c] * fx
        acc[c] += weight * (t * (1 - fy) + b * fy)


@numba.njit(cache=True)
def _trilinear(tex, offs, ws, hs, lam, u, v, ws_mode, wt_mode, acc, weight):
    last = len(ws) - 1
    if lam <= 0.0 or last == 0:
        _bilinear(tex, offs, ws, hs, 0, u, v, ws_mode, wt_mode, acc, weight)
        return
    if lam >= last:
        _bilinear(tex, offs, ws, hs, last, u, v, ws_mode, wt_mode, acc, weight)
        return
    k = int(math.floor(lam))
    t = lam - k
    _bilinear(tex, offs, ws, hs, k, u, v, ws_mode, wt_mode, acc, weight * (1 - t))
    _bilinear(tex, offs, ws, hs, k + 1, u, v, ws_mode, wt_mode, acc, weight * t)


@numba.njit(cache=True, nogil=True)
def _lookup(tex, offs, ws, hs, ws_mode, wt_mode, uv, J, mode, probes, bias, out, lod_out, lo, hi):
    w0, h0 = ws[0], hs[0]
    for n in range(lo, hi):
        acc = np.zeros(tex.shape[1], dtype=np.float64)
        u, v = uv[n, 0], uv[n, 1]
        if not (np.isfinite(u) and np.isfinite(v)):
            for c in range(tex.shape[1]):
                out[n, c] = np.nan
            lod_out[n] = np.nan
            continue
        ax, ay = J[n, 0] * w0, J[n, 1] * h0  # footprint axis along screen x, texels
        bx, by = J[n, 2] * w0, J[n, 3] * h0  # along screen y
        lx = math.sqrt(ax * ax + ay * ay)
        ly = math.sqrt(bx * bx + by * by)
        if mode == 0:
            x = min(max((u * w0), -1e9), 1e9)
            y = min(max((1.0 - v) * h0, -1e9), 1e9)
            i = _wrap(int(math.floor(x)), w0, ws_mode)
            j = _wrap(int(math.floor(y)), h0, wt_mode)
            for c in range(tex.shape[1]):
                acc[c] = tex[j * w0 + i, c]
            lod_out[n] = 0.0
        elif mode == 1:
            _bilinear(tex, offs, ws, hs, 0, u, v, ws_mode, wt_mode, acc, 1.0)
            lod_out[n] = 0.0
        elif mode == 2:
            rho = max(lx, ly)
            lam = (math.log2(rho) if rho > 0 else -100.0) + bias
            _trilinear(tex, offs, ws, hs, lam, u, v, ws_mode, wt_mode, acc, 1.0)
            lod_out[n] = lam
        else:
            pmax, pmin = max(lx, ly), min(lx, ly)
            if pmin > 0:
                k = min(int(math.ceil(pmax / pmin - 1e-9)), probes)
            else:
                k = probes if pmax > 0 else 1
            k = max(k, 1)
            lam = (math.log2(pmax / k) if pmax > 0 else -100.0) + bias
            # Probe along the longer axis, in texture coordinates.
            if lx >= ly:
                du, dv = J[n, 0], J[n, 1]
            else:
                du, dv = J[n, 2], J[n, 3]
            for p in range(k):
                s = (p + 0.5) / k - 0.5
                _trilinear(tex, offs, ws, hs, lam, u + s * du, v + s * dv, ws_mode, wt_mode, acc, 1.0 / k)
            lod_out[n] = lam
        for c in range(tex.shape[1]):
            out[n, c] = acc[c]


def lookup(texture: MipTexture, uv: np.ndarray, J: np.ndarray, filter: str = "trilinear", probes: int = 8,
           bias: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Sample ``texture`` at ``uv`` with footprints ``J``.

    Parameters
    ----------
    texture : MipTexture
    uv : (n, 2) float64
        Texture coordinates (a KHR_texture_transform already applied).
    J : (n, 4) float64
        ``∂u/∂x, ∂v/∂x, ∂u/∂y, ∂v/∂y`` per pixel.
    filter : str
        One of :data:`FILTERS`.
    probes : int
        Most probes of ``anisotropic`` filtering.
    bias : float
        Added to the level of detail (GL's ``TEXTURE_LOD_BIAS``).

    Returns
    -------
    values : (n, c) float64
        Linear values (decoded vectors for normal maps, not renormalised).
    lod : (n,) float64
        The level of detail ``λ`` used (0 for nearest and bilinear).
    """
    uv = np.ascontiguousarray(uv, dtype=np.float64)
    J = np.ascontiguousarray(J, dtype=np.float64)
    out = np.empty((len(uv), texture.channels))
    lod = np.empty(len(uv))
    if len(uv):
        args = (texture.texels, texture.offsets, texture.widths, texture.heights, _WRAP_CODE[texture.wrap[0]],
                _WRAP_CODE[texture.wrap[1]], uv, J, _MODE[filter], int(probes), float(bias), out, lod)
        over_rows(len(uv), lambda lo, hi: _lookup(*args, lo, hi))
    return out, lod
