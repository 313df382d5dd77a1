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
from .transfer import sample_bilinear

__all__ = ["SOURCES", "BakeResult", "bake"]

SOURCES = ("checker", "uvgrid", "stripes", "noise", "turbulence", "marble", "transfer")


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


def _transfer_inputs(mesh: Mesh, source: Mesh, from_uv: int, image: Image | None) -> dict:
    diag = float(np.linalg.norm(mesh.V.max(axis=0) - mesh.V.min(axis=0))) or 1.0
    # Same faces: equal corner positions face by face (vertex numbering may differ, e.g. after a GLB
    # round trip; positions within float32 storage precision).
    same = source.F.shape == mesh.F.shape and np.allclose(source.V[source.F], mesh.V[mesh.F], rtol=0, atol=1e-5 * diag)
    if not same:
        raise MeshDataError(
            f"the source mesh ({len(source.F)} faces) and the target ({len(mesh.F)}) do not have the same faces in the "
            "same order: transfer needs the output of `uvtool project`/`unwrap` on the same file"
        )
    src_uv = source.uv(from_uv)
    wrap = (10497, 10497)
    if image is None:
        textured = [m for m in source.materials if m.texture is not None]
        if not textured:
            raise MeshDataError("the source mesh has no base-colour texture; give one with --image")
        image, wrap = textured[0].texture, (textured[0].sampler.wrap_s, textured[0].sampler.wrap_t)
    return {"_from_uv": src_uv, "_image": image.pixels(), "_wrap": wrap}


def _evaluate(source: str, S, Vn: np.ndarray, F: np.ndarray, uv, params: dict) -> np.ndarray:
    """(n, 3) colours at the covered samples ``S``; each source interpolates only what it needs:
    surface points (solid textures), the target UVs (uvgrid) or the source UVs (transfer)."""
    seed = int(params.get("seed", 0))
    freq = float(params.get("frequency", 4.0))
    if source == "uvgrid":
        return procedural.uvgrid(S.interpolate(uv.UV, uv.FUV), int(params.get("cells", 8)))
    if source == "transfer":
        src_uv, image, wrap = params["_from_uv"], params["_image"], params["_wrap"]
        return sample_bilinear(image, S.interpolate(src_uv.UV, src_uv.FUV), wrap)
    if source not in SOURCES:
        raise MeshDataError(f"unknown source {source!r} (one of: {', '.join(SOURCES)})")
    P = S.interpolate(Vn, F)
    if source == "checker":
        return procedural.checker(P, freq)
    if source == "stripes":
        return procedural.stripes(P, params.get("direction", (1.0, 0.0, 0.0)), freq,
                                  float(params.get("width", 0.5)), float(params.get("smooth", 0.1)))
    if source == "noise":
        return np.repeat((0.5 + 0.5 * procedural.noise(P * freq, seed))[:, None], 3, axis=1)
    if source == "turbulence":
        v = np.clip(procedural.turbulence(P * freq, int(params.get("octaves", 4)), seed), 0, 1)
        return np.repeat(v[:, None], 3, axis=1)
    return procedural.marble(P, params.get("direction", (1.0, 0.0, 0.0)), freq,
                             float(params.get("amount", 2.0)), int(params.get("octaves", 4)), seed)


def bake(mesh: Mesh, source: str, size: int = 1024, uv_set: int = 0, samples: int = 1, padding: int = 4,
         params: dict | None = None, source_mesh: Mesh | None = None, from_uv: int = 0,
         image: Image | None = None) -> BakeResult:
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
    source_mesh, from_uv, image : for ``transfer``
        The mesh holding the source layout (default ``mesh``; it must have the
        same faces), its UV set, and the image (default: its first textured
        material's base colour).
    """
    params = dict(params or {})
    if source == "transfer":
        params.update(_transfer_inputs(mesh, source_mesh or mesh, from_uv, image))
    uv = mesh.uv(uv_set)
    n = next_pow2(size)
    S = rasterize(uv.UV, uv.FUV, n, n, samples)
    lo, hi = mesh.V.min(axis=0), mesh.V.max(axis=0)
    Vn = (mesh.V - (lo + hi) / 2) / (float(np.linalg.norm(hi - lo)) or 1.0)
    covered = S.face >= 0
    colours = np.zeros(S.face.shape + (3,))
    colours[covered] = _evaluate(source, S, Vn, mesh.F, uv, params)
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
        "params": {k: v for k, v in params.items() if not k.startswith("_")},
    }
    return BakeResult(to8(levels[0]), [to8(x) for x in levels], info)
