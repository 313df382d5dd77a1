"""What a bake evaluates at each texel sample.

A source is named by a spec string:

* solid textures ``checker``, ``stripes``, ``noise``, ``turbulence``,
  ``marble``: evaluated at the sample's 3D surface point (positions
  normalised: centred on the bounding box, divided by its diagonal), so they
  are continuous across seams;
* ``uvgrid``: drawn in UV space (shows a layout's orientation and scale);
* ``transfer`` and ``image:PATH``: an image sampled at the sample's point in a
  source layout of the same faces (``transfer`` takes the source mesh's own
  texture);
* ``normal:BUMP``: the normals of the surface displaced by the height field
  BUMP (a solid texture name, its RGB mean as height, or ``image:PATH``, a
  height image in the source layout), in tangent or object space;
* ``normal`` and ``position``: object-space normals and positions (data maps);
* ``ao`` or ``ao:RAYS``: ambient occlusion, the unoccluded fraction of a
  cosine-weighted hemisphere of RAYS rays per texel (default 64), traced
  against the mesh (:mod:`uvtool.texture.occlusion`).

``kind`` says how the values are stored: ``colour`` (sRGB), ``normal``
(tangent-space normal map, renormalised in mips), ``data`` (linear).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import MeshDataError
from ..geometry import cross_normals, unit
from ..mesh import REPEAT
from . import normalmap
from .transfer import sample_bilinear

__all__ = ["SOLID", "NAMES", "Source", "Context", "parse_source", "solid", "evaluate"]

SOLID = ("checker", "stripes", "noise", "turbulence", "marble")
NAMES = SOLID + ("uvgrid", "transfer", "image:PATH", "normal:BUMP", "normal", "position", "ao[:RAYS]")
AO_RAYS = 64


@dataclass(frozen=True)
class Source:
    """A parsed ``--source``.

    Attributes
    ----------
    name : str
        One of SOLID, ``uvgrid``, ``transfer``, ``image``, ``normal``, ``position``.
    path : str or None
        The image of ``image:PATH`` (or of ``normal:image:PATH``).
    bump : Source or None
        The height field of ``normal:BUMP``.
    rays : int
        Rays per texel of ``ao``.
    """

    name: str
    path: str | None = None
    bump: Source | None = None
    rays: int = AO_RAYS

    @property
    def spec(self) -> str:
        if self.bump is not None:
            return f"normal:{self.bump.spec}"
        if self.name == "ao":
            return f"ao:{self.rays}"
        return f"image:{self.path}" if self.name == "image" else self.name

    def kind(self, space: str = "tangent") -> str:
        if self.name == "normal" and self.bump is not None and space == "tangent":
            return "normal"
        return "data" if self.name in ("normal", "position", "ao") else "colour"

    @property
    def image_path(self) -> str | None:
        """The image file the source reads, if any."""
        return self.bump.image_path if self.bump is not None else self.path


def parse_source(spec: str) -> Source:
    """Parse a source spec (see the module docstring).

    Raises
    ------
    MeshDataError
        If the spec names no source.
    """
    if spec.startswith("image:"):
        if not spec[6:]:
            raise MeshDataError("image: needs a path, e.g. image:albedo.png")
        return Source("image", path=spec[6:])
    if spec.startswith("normal:"):
        bump = parse_source(spec[7:])
        if bump.name not in SOLID + ("image",):
            raise MeshDataError(f"normal:BUMP needs a height field: a solid texture ({', '.join(SOLID)}) or image:PATH")
        return Source("normal", bump=bump)
    if spec == "ao" or spec.startswith("ao:"):
        rays = spec[3:] or str(AO_RAYS)
        if not rays.isdigit() or not 1 <= int(rays) <= 4096:
            raise MeshDataError(f"ao:RAYS takes a ray count from 1 to 4096, not {spec[3:]!r}")
        return Source("ao", rays=int(rays))
    if spec in SOLID + ("uvgrid", "transfer", "normal", "position"):
        return Source(spec)
    raise MeshDataError(f"unknown source {spec!r}: one of {', '.join(NAMES)}")


def _pattern(params: dict) -> tuple[float, int, int]:
    """The procedural patterns' frequency, seed and octaves (defaults 4, 0 and 4)."""
    return float(params.get("frequency", 4.0)), int(params.get("seed", 0)), int(params.get("octaves", 4))


def solid(name: str, P: np.ndarray, params: dict) -> np.ndarray:
    """(n, 3) colours of a solid texture at normalised points ``P`` (n, 3)."""
    from . import procedural  # numba-compiled: imported where evaluated, not where a spec is parsed

    freq, seed, octaves = _pattern(params)
    if name == "checker":
        return procedural.checker(P, freq)
    if name == "stripes":
        return procedural.stripes(P, params.get("direction", (1.0, 0.0, 0.0)), freq,
                                  float(params.get("width", 0.5)), float(params.get("smooth", 0.1)))
    if name == "noise":
        return np.repeat((0.5 + 0.5 * procedural.noise(P * freq, seed))[:, None], 3, axis=1)
    if name == "turbulence":
        v = np.clip(procedural.turbulence(P * freq, octaves, seed), 0, 1)
        return np.repeat(v[:, None], 3, axis=1)
    return procedural.marble(P, params.get("direction", (1.0, 0.0, 0.0)), freq,
                             float(params.get("amount", 2.0)), octaves, seed)


@dataclass(frozen=True)
class Context:
    """What sources read besides the samples.

    Vn : (n, 3) normalised positions (centred, divided by the bbox diagonal);
    V, F : the mesh; uv : the target UV set; src_uv : the source layout
    (transfer, image); image : (h, w, c) uint8 source image; wrap : its wrap modes;
    N, FN : vertex normals (unit) and their corner indices; T, FT : MikkTSpace
    tangents (t, 4) and their corner indices; params : source parameters.
    """

    Vn: np.ndarray
    V: np.ndarray
    F: np.ndarray
    uv: object
    params: dict
    src_uv: object = None
    image: np.ndarray | None = None
    wrap: tuple = (REPEAT, REPEAT)
    N: np.ndarray | None = None
    FN: np.ndarray | None = None
    T: np.ndarray | None = None
    FT: np.ndarray | None = None
    occluder: object = None


def evaluate(source: Source, S, ctx: Context, space: str = "tangent") -> np.ndarray:
    """(k, 3) values in [0, 1] at the covered samples ``S`` (in the order of
    ``S.face >= 0``); each source interpolates only what it needs."""
    name = source.name
    if name == "uvgrid":
        from . import procedural

        return procedural.uvgrid(S.interpolate(ctx.uv.UV, ctx.uv.FUV), int(ctx.params.get("cells", 8)))
    if name in ("transfer", "image"):
        return sample_bilinear(ctx.image, S.interpolate(ctx.src_uv.UV, ctx.src_uv.FUV), ctx.wrap)
    if name == "position":
        lo, hi = ctx.V.min(axis=0), ctx.V.max(axis=0)
        return (S.interpolate(ctx.V, ctx.F) - lo) / (float((hi - lo).max()) or 1.0)
    if name in SOLID:
        return solid(name, S.interpolate(ctx.Vn, ctx.F), ctx.params)
    if name == "ao":
        return np.repeat(_occlusion(source, S, ctx)[:, None], 3, axis=1)
    height = float(ctx.params.get("bump_height", 0.01))
    if source.bump is not None and space != "object" and source.bump.name in ("noise", "turbulence"):
        freq, seed, octaves = _pattern(ctx.params)
        return normalmap.noise_bump_colours(S, ctx.Vn, ctx.F, freq, None if source.bump.name == "noise" else octaves,
                                            seed, ctx.N, ctx.FN, ctx.T, ctx.FT, height)
    if source.bump is not None and space != "object":
        return normalmap.tangent_colours(S, ctx.N, ctx.FN, ctx.T, ctx.FT, _height_gradient(source.bump, S, ctx), height)
    Ni = S.interpolate(ctx.N, ctx.FN)
    if source.bump is None:
        return normalmap.encode(Ni)
    return normalmap.encode(normalmap.bumped_normals(Ni, _height_gradient(source.bump, S, ctx), height))


def _occlusion(source: Source, S, ctx: Context) -> np.ndarray:
    """(k,) ambient occlusion at the samples; each of the texel's samples traces its
    share of the texel's rays."""
    per_sample = max(1, -(-source.rays // S.face.shape[-1]))
    G = unit(cross_normals(ctx.V, ctx.F))[S.covered_faces]
    from . import occlusion

    return occlusion.ambient_occlusion(ctx.occluder, ctx.V, S.interpolate(ctx.V, ctx.F), S.interpolate(ctx.N, ctx.FN),
                                       G, per_sample,
                                       ctx.params.get("ao_distance"),
                                       int(ctx.params.get("seed", 0)) * 1_000_003 + int(ctx.params.get("_offset", 0)))


def _height_gradient(bump: Source, S, ctx: Context) -> np.ndarray:
    """(k, 3) 3D gradient of the height field (per unit of normalised position)."""
    if bump.name in ("noise", "turbulence"):  # exact gradients, one evaluation per octave
        from . import procedural

        P = S.interpolate(ctx.Vn, ctx.F)
        freq, seed, octaves = _pattern(ctx.params)
        if bump.name == "noise":  # height 0.5 + 0.5 noise(f p)
            return 0.5 * freq * procedural.noise_gradient(P * freq, seed)[1]
        t, g = procedural.turbulence_gradient(P * freq, octaves, seed)
        return np.where(((t > 0) & (t < 1))[:, None], freq * g, 0.0)  # height clip(t, 0, 1): flat where clipped
    if bump.name in SOLID:
        def height(P):
            return solid(bump.name, P, ctx.params).mean(axis=1)

        return normalmap.solid_gradient(height, S.interpolate(ctx.Vn, ctx.F))
    # A height image in the source layout: h_u grad u + h_v grad v.
    uv = S.interpolate(ctx.src_uv.UV, ctx.src_uv.FUV)
    h, w = ctx.image.shape[:2]
    heights = ctx.image[..., :3].astype(np.float64).mean(axis=2, keepdims=True) / 255.0
    du, dv = np.array([1.0 / w, 0.0]), np.array([0.0, 1.0 / h])
    h_u = (sample_bilinear(heights, uv + du, ctx.wrap, srgb=False) - sample_bilinear(heights, uv - du, ctx.wrap, srgb=False))[:, 0] * (w / 2)
    h_v = (sample_bilinear(heights, uv + dv, ctx.wrap, srgb=False) - sample_bilinear(heights, uv - dv, ctx.wrap, srgb=False))[:, 0] * (h / 2)
    G = normalmap.uv_gradients(ctx.Vn, ctx.F, ctx.src_uv.UV, ctx.src_uv.FUV)[S.covered_faces]
    return h_u[:, None] * G[:, 0] + h_v[:, None] * G[:, 1]
