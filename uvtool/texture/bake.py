"""Baking a texture in UV space: every texel sample inside a face gets the
source's value at its surface point; samples are averaged (antialiasing),
gutters are dilated by ``padding`` texels, and the mip chain is built in
linear light.
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np

from ..errors import MeshDataError
from ..mesh import Image, Mesh
from . import procedural
from .mips import dilate, leaks_per_level, mip_chain, next_pow2
from .raster import rasterize

__all__ = ["SOURCES", "BakeResult", "bake"]

SOURCES = ("checker", "uvgrid", "stripes", "noise", "turbulence", "marble")


@dataclass(frozen=True)
class BakeResult:
    """The baked image (h, w, 3) uint8 sRGB (row 0 at the top), its mip levels
    (uint8, level 0 first), and figures for the report."""

    image: np.ndarray
    mips: list
    info: dict

    def png(self) -> Image:
        from PIL import Image as PILImage

        buf = io.BytesIO()
        PILImage.fromarray(self.image).save(buf, format="PNG")
        return Image(buf.getvalue(), "image/png", "baked")


def _evaluate(source: str, P: np.ndarray, UV: np.ndarray, params: dict) -> np.ndarray:
    seed = int(params.get("seed", 0))
    freq = float(params.get("frequency", 4.0))
    if source == "checker":
        return procedural.checker(P, freq)
    if source == "uvgrid":
        return procedural.uvgrid(UV, int(params.get("cells", 8)))
    if source == "stripes":
        return procedural.stripes(P, params.get("direction", (1.0, 0.0, 0.0)), freq,
                                  float(params.get("width", 0.5)), float(params.get("smooth", 0.1)))
    if source == "noise":
        v = 0.5 + 0.5 * procedural.noise(P * freq, seed)
        return np.repeat(v[:, None], 3, axis=1)
    if source == "turbulence":
        v = np.clip(procedural.turbulence(P * freq, int(params.get("octaves", 4)), seed), 0, 1)
        return np.repeat(v[:, None], 3, axis=1)
    if source == "marble":
        return procedural.marble(P, params.get("direction", (1.0, 0.0, 0.0)), freq,
                                 float(params.get("amount", 2.0)), int(params.get("octaves", 4)), seed)
    raise MeshDataError(f"unknown source {source!r} (one of: {', '.join(SOURCES)})")


def bake(mesh: Mesh, source: str, size: int = 1024, uv_set: int = 0, samples: int = 1, padding: int = 4,
         params: dict | None = None) -> BakeResult:
    """Bake ``source`` onto UV set ``uv_set`` of ``mesh``.

    Parameters
    ----------
    size : int
        Texture size; rounded up to a power of two (mip chains need one).
    samples : int
        Samples per texel (a square number).
    padding : int
        Gutter texels filled by dilation.
    params : dict
        Source parameters: frequency (per unit of the mesh's normalised size:
        positions are divided by the bounding-box diagonal), seed, octaves,
        direction, width, smooth, amount, cells.
    """
    params = dict(params or {})
    uv = mesh.uv(uv_set)
    n = next_pow2(size)
    S = rasterize(uv.UV, uv.FUV, n, n, samples)
    lo, hi = mesh.V.min(axis=0), mesh.V.max(axis=0)
    Vn = (mesh.V - (lo + hi) / 2) / (float(np.linalg.norm(hi - lo)) or 1.0)
    covered = S.face >= 0
    P = S.interpolate(Vn, mesh.F)
    UVs = S.interpolate(uv.UV, uv.FUV)
    colours = np.zeros(S.face.shape + (3,))
    colours[covered] = _evaluate(source, P, UVs, params)
    cov = S.coverage
    sums = colours.sum(axis=2)
    counts = covered.sum(axis=2)
    img = np.divide(sums, np.maximum(counts, 1)[..., None])
    filled = counts > 0
    img, filled = dilate(img, filled, padding)
    levels = mip_chain(img)
    to8 = lambda a: np.round(np.clip(a, 0, 1) * 255).astype(np.uint8)  # noqa: E731
    info = {
        "source": source,
        "size": n,
        "size_requested": int(size),
        "samples": samples,
        "padding": padding,
        "covered_texels": int(np.count_nonzero(cov > 0)),
        "mip_levels": len(levels),
        "background_leaks_per_mip": leaks_per_level(cov, filled),
        "params": params,
    }
    return BakeResult(to8(levels[0]), [to8(x) for x in levels], info)
