"""Baking a texture in UV space: every texel sample inside a face gets the
source's value at its surface point; samples are averaged (antialiasing),
gutters are dilated by ``padding`` texels, and the mip chain is built in
linear light (colour), as renormalised vectors (normal maps) or plainly
(data maps).

With a texture ``transform`` (KHR_texture_transform) the bake is done in
texture space: texel ``t = M uv`` gets the value of the surface point a
viewer will show there, so the asset looks the same with the transform
applied; with REPEAT or MIRRORED_REPEAT wrap, faces in other periods are
folded into the texture (:func:`uvtool.texture.raster.tile_copies`).
"""

from __future__ import annotations

from concurrent.futures import Future
from dataclasses import dataclass, field

import numba
import numpy as np

from ..errors import MeshDataError
from ..mesh import CLAMP_TO_EDGE, REPEAT, Image, Mesh
from ..geometry import bbox_diagonal, bounds, unit
from ..threads import over_rows, side_thread
from ..io.images import encode_png
from .tangents import mikktspace, vertex_normals
from ..transforms import apply_matrix
from .mips import dilate, leaks_per_level, mip_chain, next_pow2
from .normalmap import FLAT, renormalise
from .occlusion import Occluder
from .raster import Samples, barycentric_at, rasterize, tile_copies
from .sources import Context, Source, evaluate, parse_source

__all__ = ["BakeResult", "bake_image", "contested_texels", "BAND_SAMPLES"]

SOURCE_OVERSAMPLE = 4  # source pixels kept per baked texel, per axis, at most
BAND_SAMPLES = 1 << 21  # texel samples rasterised and evaluated at once (about 130 MB of working arrays)


@dataclass(frozen=True)
class BakeResult:
    """The baked image (h, w, 3) uint8 (row 0 at the top; sRGB for ``colour``,
    linear for ``normal`` and ``data``), its mip levels (uint8, level 0 first),
    the normals the bake used (tangent-space maps need the writer to use
    them too) and figures for the report."""

    image: np.ndarray
    mips: list
    kind: str
    info: dict
    normals: tuple | None = None  # (N, FN) when the mesh had none and the bake computed them
    encoding: tuple[np.ndarray, Future] | None = field(default=None, repr=False, compare=False)
    # (image, its PNG bytes being encoded): bake_image(png=True) starts it beside the mip chain

    def png(self) -> Image:
        """``image`` as a PNG (the encoding bake_image started, when it was of this image)."""
        started = self.encoding is not None and self.encoding[0] is self.image
        data = self.encoding[1].result() if started else encode_png(self.image)
        return Image(data, "image/png", f"baked_{self.info['source']}")


def _source_layout(mesh: Mesh, source: Source, source_mesh: Mesh | None, from_uv: int, image: Image | None,
                   size: int):
    """The source UV set, image pixels and wrap for transfer / image / image bumps; a
    source over :data:`SOURCE_OVERSAMPLE` times the bake's ``size`` is box-averaged
    down to that (so a huge image costs its decode, not its pixels, and does not alias)."""
    src = source_mesh or mesh
    diag = bbox_diagonal(mesh.V) or 1.0
    # Same faces: equal corner positions face by face (vertex numbering may differ, e.g. after a GLB
    # round trip; positions within float32 storage precision).
    same = src.F.shape == mesh.F.shape and np.allclose(src.V[src.F], mesh.V[mesh.F], rtol=0, atol=1e-5 * diag)
    if not same:
        raise MeshDataError(
            f"the source mesh ({len(src.F)} faces) and the target ({len(mesh.F)}) do not have the same faces in the "
            "same order: the source layout must be the output of `uvtool project`/`unwrap` on the same file"
        )
    wrap = (REPEAT, REPEAT)
    if image is None:
        textured = [m for m in src.materials if m.texture is not None]
        if not textured:
            raise MeshDataError("the source mesh has no base-colour texture; name an image with image:PATH")
        image, wrap = textured[0].texture, (textured[0].sampler.wrap_s, textured[0].sampler.wrap_t)
    return src.uv(from_uv), image.pixels(max_size=SOURCE_OVERSAMPLE * size), wrap


def bake_image(mesh: Mesh, source: str | Source, size: int = 1024, uv_set: int = 0, samples: int = 1, padding: int = 4,
         params: dict | None = None, source_mesh: Mesh | None = None, from_uv: int = 0,
         image: Image | None = None, space: str = "tangent", transform: np.ndarray | None = None,
         wrap=(CLAMP_TO_EDGE, CLAMP_TO_EDGE), mipmaps: bool = True, allow_shared_texels: bool = False,
         kind: str | None = None, png: bool = False) -> BakeResult:
    """Bake ``source`` onto UV set ``uv_set`` of ``mesh``.

    Parameters
    ----------
    source : str or Source
        A spec (see :mod:`uvtool.texture.sources`).
    size : int
        Texture size; rounded up to a power of two when ``mipmaps``.
    samples : int
        Samples per texel (a square number).
    padding : int
        Gutter texels filled by dilation.
    params : dict
        Source parameters: frequency (per unit of the mesh's normalised size:
        positions are divided by the bounding-box diagonal), seed, octaves,
        direction, width, smooth, amount, cells, bump_height (normal maps:
        displacement of a height of 1, as a fraction of the diagonal).
    source_mesh, from_uv, image : for ``transfer``, ``image:PATH`` and image bumps
        The mesh holding the source layout (default ``mesh``; it must have the
        same faces), its UV set, and the image (``transfer``: default the
        source's first textured material's base colour).
    space : ``tangent`` or ``object``
        Normal maps from a bump: tangent space (MikkTSpace) or object space.
    transform : (3, 3) float64 or None
        Texture transform (uvtool UV space) the texture will be shown with.
    wrap : (int, int)
        Sampler wrap modes the texture will be shown with.
    mipmaps : bool
        Build the mip chain (and round the size up to a power of two).
    allow_shared_texels : bool
        Bake even when texels are contested (:func:`contested_texels`);
        by default that is a MeshDataError naming the count.
    kind : {"colour", "data"}, optional
        How the values are stored and filtered (sRGB, averaged in linear light;
        or linear, averaged as they are); default the source's kind.
    png : bool
        Start encoding level 0 as PNG on a side thread while the mip chain is
        built (zlib runs without the GIL); :meth:`BakeResult.png` then waits for it.
    """
    src = parse_source(source) if isinstance(source, str) else source
    params = dict(params or {})
    kind = kind or src.kind(space)
    uv = mesh.uv(uv_set)
    n = next_pow2(size) if mipmaps else int(size)

    lo, hi = bounds(mesh.V)
    ctx = {"Vn": (mesh.V - (lo + hi) / 2) / (bbox_diagonal(mesh.V) or 1.0), "V": mesh.V, "F": mesh.F,
           "uv": uv, "params": params}
    if src.name in ("transfer", "image") or (src.bump is not None and src.bump.name == "image"):
        ctx["src_uv"], ctx["image"], ctx["wrap"] = _source_layout(mesh, src, source_mesh, from_uv, image, n)
    computed_normals, frames = None, None
    if src.name in ("normal", "ao"):
        N, FN = (mesh.N, mesh.FN) if mesh.N is not None else (vertex_normals(mesh.V, mesh.F), mesh.F)
        if mesh.N is None and src.name == "normal":
            computed_normals = (N, FN)
        N = unit(N)
        ctx["N"], ctx["FN"] = N, FN
        if kind == "normal":  # on a side thread while the layout is tiled and the first band drawn
            side = side_thread()
            frames = side.submit(mikktspace, mesh.V, mesh.F, N, FN, uv.UV, uv.FUV)
            side.shutdown(wait=False)  # its one job runs to the end
    if src.name == "ao":
        ctx["occluder"] = Occluder(mesh.V, mesh.F)  # every face occludes, instances too

    T = apply_matrix(uv.UV, transform) if transform is not None else uv.UV
    # A glTF mesh drawn by several nodes holds one texture: bake its first instance only.
    baked = np.flatnonzero(~mesh.document.repeated_faces(len(mesh.F))) if mesh.document is not None else None
    if baked is not None and len(baked) == len(mesh.F):
        baked = None  # no instances: every face is its own (no remapping of 16M samples)
    UVc, FUVc, face_of = tile_copies(T, uv.FUV if baked is None else uv.FUV[baked], wrap)
    tiled = len(face_of) != (len(uv.FUV) if baked is None else len(baked))
    if baked is not None:
        face_of = baked[face_of]
    remapped = tiled or baked is not None  # else face_of is the identity
    # Band by band (rows of texels), so memory is bounded by BAND_SAMPLES, not by the resolution squared.
    corners = UVc.reshape(-1, 3, 2)  # UVc[FUVc]: tile_copies' corners are consecutive
    img = np.zeros((n, n, 3))
    cov = np.zeros((n, n))
    contested = 0
    rows = max(1, BAND_SAMPLES // (n * samples))
    drawn = None
    for r0 in range(0, n, rows):
        r1 = min(n, r0 + rows)
        drawn = rasterize(UVc, FUVc, n, n, samples, rows=(r0, r1), corners=corners, reuse=drawn)
        face = drawn.face.reshape(-1)
        S = Samples(drawn.face, drawn.bary)
        sample = S.covered  # in evaluate's order (remapping below keeps them covered)
        if not len(sample):
            continue
        if remapped:
            face[sample] = face_of[face[sample]]  # copies -> the faces they come from
        if frames is not None:
            ctx["T"], ctx["FT"] = frames.result()
            frames = None
        context = Context(**{**ctx, "params": {**params, "_offset": r0}})
        vals = evaluate(src, S, context, space)
        contested += contested_texels(src, drawn, face_of, UVc, FUVc, sample, vals, context, space)
        counts = _covered(drawn.face.reshape(-1, samples))
        first, block = np.cumsum(counts) - counts, img[r0:r1].reshape(-1, 3)
        over_rows(len(counts), lambda lo, hi: _average(counts, first, vals, block, lo, hi))
        cov[r0:r1] = (counts / samples).reshape(r1 - r0, n)
    if frames is not None:  # no band had a sample: still wait for (and re-raise from) the side thread
        frames.result()
    if contested and not allow_shared_texels:
        raise MeshDataError(
            f"{contested} texels are claimed by several surface points whose values differ (faces overlap in the "
            f"layout{', or the transform and wrap tile them onto the same texels' if tiled else ''}"
            "): the texture would be a scatter of fragments. Unwrap into a layout without overlaps or tiling, or "
            "pass --allow-shared-texels to bake it anyway")
    filled = cov > 0
    img, filled = dilate(img, filled, padding)
    if kind == "normal":
        img = renormalise(img)
        img[~filled] = FLAT
    top = _to8(img)
    encoding = None
    if png:
        side = side_thread()
        encoding = (top, side.submit(encode_png, top))
        side.shutdown(wait=False)  # its one job runs to the end
    levels = mip_chain(img, kind) if mipmaps else [img]  # level 0 is img itself
    info = {
        "source": src.spec,
        "kind": kind,
        "resolution": n,
        "resolution_requested": int(size),
        "samples": samples,
        "gutter": padding,
        "covered_texels": int(np.count_nonzero(cov > 0)),
        "contested_texels": contested,
        "mip_levels": len(levels),
        "background_leaks_per_mip": leaks_per_level(cov, filled, len(levels)),
        "params": {k: v for k, v in params.items() if not k.startswith("_")},
    }
    if src.name == "normal":
        info["space"] = space if src.bump is not None else "object"
        info["normals"] = "computed (angle-weighted)" if computed_normals is not None else "mesh"
    if src.name == "ao":
        info["ao"] = {"rays_per_texel": max(1, -(-src.rays // samples)) * samples,
                      "distance": float(params.get("ao_distance") or bbox_diagonal(mesh.V))}
    if "image" in ctx:
        info["source_pixels"] = [int(ctx["image"].shape[1]), int(ctx["image"].shape[0])]
    if src.name == "position":
        info["position_bbox"] = {"min": lo.tolist(), "extent": float((hi - lo).max())}
    if tiled:
        info["face_copies"] = int(len(face_of))
    if baked is not None and len(baked) != len(mesh.F):
        info["instanced_faces_skipped"] = int(len(mesh.F) - len(baked))
    levels = [top] + [_to8(x) for x in levels[1:]]
    return BakeResult(top, levels, kind, info, computed_normals, encoding)


@numba.njit(cache=True, nogil=True)
def _covered(face):  # pragma: no cover - numba
    """(t,) int64 covered samples (``face >= 0``) of each texel's row of ``face`` (t, s)."""
    out = np.zeros(face.shape[0], np.int64)
    for t in range(face.shape[0]):
        for k in range(face.shape[1]):
            out[t] += face[t, k] >= 0
    return out


@numba.njit(cache=True, nogil=True)
def _average(counts, first, vals, out, lo, hi):  # pragma: no cover - numba
    """Texel ``t`` (``lo <= t < hi``) of ``out`` (T, 3) is the mean of ``vals[first[t]:first[t] +
    counts[t]]`` (its covered samples), summed in order as ``np.bincount`` sums (the same bits);
    texels without samples are left as they are (zero)."""
    for t in range(lo, hi):
        c = counts[t]
        if c == 0:
            continue
        s0, s1, s2 = 0.0, 0.0, 0.0
        for i in range(first[t], first[t] + c):
            s0 += vals[i, 0]
            s1 += vals[i, 1]
            s2 += vals[i, 2]
        out[t, 0], out[t, 1], out[t, 2] = s0 / c, s1 / c, s2 / c


def _to8(a: np.ndarray) -> np.ndarray:
    """Values in [0, 1] to uint8, halves rounding up with a margin for float noise (the flat
    normal 0.5 is 128 in every texel): ``floor(clip(a, 0, 1) * 255 + (0.5 + 1e-6))``, NaN 0, in
    one pass over the rows (numpy's clip, two updates, floor and cast: 0.12 s for a 2048^2 level)."""
    flat = np.ascontiguousarray(a, dtype=np.float64).reshape(-1)
    out = np.empty(len(flat), np.uint8)
    over_rows(len(flat), lambda lo, hi: _quantise(flat, out, lo, hi), least=1 << 18)
    return out.reshape(np.shape(a))


@numba.njit(cache=True, nogil=True)
def _quantise(a, out, lo, hi):  # pragma: no cover - numba
    for i in range(lo, hi):
        v = a[i]
        if v > 0.0:
            out[i] = np.uint8(np.floor(min(v, 1.0) * 255.0 + (0.5 + 1e-6)))
        else:  # below 0 or NaN
            out[i] = 0


CONTESTED = 2.0 / 255.0  # values further apart than this (any channel, 0..1) differ visibly


def contested_texels(src, drawn: Samples, face_of: np.ndarray, UVc: np.ndarray, FUVc: np.ndarray,
                     sample: np.ndarray, values: np.ndarray, ctx, space: str) -> int:
    """Texels with a sample that two surface points claim with values more than
    :data:`CONTESTED` apart: faces overlapping in the layout, or folded onto the
    same texels by a tiling transform. The drawn (last) claim's value is
    ``values[i]`` for flat sample index ``sample[i]``; the other claim
    (``drawn.other``, rows counted from the band's first) is evaluated here."""
    where = np.argwhere(drawn.other >= 0)
    if not len(where):
        return 0
    copies = drawn.other[tuple(where.T)]
    _, w, s = drawn.face.shape  # the band's rows of a square w x w texture
    bary = barycentric_at(UVc, FUVc, copies, where, w, w, s, row0=int(ctx.params.get("_offset", 0)))
    theirs = evaluate(src, Samples(face_of[copies][:, None, None], bary[:, None, None, :]), ctx, space)
    flat = (where[:, 0] * w + where[:, 1]) * s + where[:, 2]
    ours = values[np.searchsorted(sample, flat)]
    differ = np.abs(ours - theirs).max(axis=1) > CONTESTED
    texels = where[differ, 0] * w + where[differ, 1]
    return int(len(np.unique(texels)))
