"""``bake(mesh, source)``: the bake stage at mesh level: bake a texture onto a UV
set, put it in the material slot it belongs to, and report."""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import MeshDataError, UVToolWarning
from ..io.images import read_image
from ..mesh import CLAMP_TO_EDGE, LINEAR, LINEAR_MIPMAP_LINEAR, MIPMAP_FILTERS, Image, Material, Mesh, Sampler
from ..transforms import as_texture_transform
from .baker import BakeResult, bake_image
from .sources import Source, parse_source

__all__ = ["BAKE_SCHEMA_VERSION", "Baked", "bake"]

BAKE_SCHEMA_VERSION = "1.0"


@dataclass(frozen=True)
class Baked:
    """The result of :func:`bake`.

    Attributes
    ----------
    mesh : Mesh
        The input with one material showing the bake (a colour or data map as
        base colour; a tangent-space normal map as normalTexture beside the
        kept base colour).
    texture : BakeResult
        The image (h, w, 3) uint8, its mip levels, and their kind.
    report : dict
        JSON-ready (schema ``uvtool schema bake``, without ``output``).
    """

    mesh: Mesh
    texture: BakeResult
    report: dict


def bake(mesh: Mesh, source: str | Source, *, uv_set: int = 0, resolution: int = 1024, samples: int = 4,
         gutter: int = 4, wrap: tuple[int, int] | None = None, min_filter: int = LINEAR_MIPMAP_LINEAR,
         mag_filter: int = LINEAR, mipmaps: str = "runtime", transform: np.ndarray | None = None,
         params: dict | None = None, source_mesh: Mesh | None = None, from_uv: int = 0,
         image: Image | str | None = None, max_image_pixels: int | None = None, space: str = "tangent",
         input_name: str | None = None) -> Baked:
    """Bake ``source`` onto UV set ``uv_set`` of ``mesh`` into its material.

    Parameters
    ----------
    mesh : Mesh
    source : str or Source
        checker, uvgrid, stripes, noise, turbulence, marble, transfer,
        image:PATH, normal:BUMP, normal, position (:mod:`uvtool.texture.sources`).
    uv_set : int
        The UV set to bake into.
    resolution : int
        Texture size; rounded up to a power of two with a mipmap ``min_filter``.
    samples : int
        Samples per texel (1, 4, 9 or 16).
    gutter : int
        Texels beyond chart borders filled by dilation.
    wrap : (int, int), optional
        Sampler wrap (glTF enums). Default: clamp, or, for a normal map kept
        beside the input's base-colour texture, that texture's wrap (they
        share one sampler).
    min_filter, mag_filter : int
        Sampler filters (glTF enums).
    mipmaps : {"runtime", "ktx2"}
        runtime: a PNG, the viewer builds the chain; ktx2: our chain stored as
        KTX2 (KHR_texture_basisu) with the PNG as fallback.
    transform : (3, 3) float64, optional
        KHR_texture_transform to show the texture with; the bake is done in
        texture space so the asset looks the same.
    params : dict, optional
        Source parameters (frequency, seed, octaves, bump_height, ...).
    source_mesh, from_uv : Mesh, int
        transfer / image:PATH: the mesh with the source layout and its UV set.
    image : Image or str, optional
        The source image (default: read from ``image:PATH`` in ``source``).
    max_image_pixels : int, optional
        Refuse larger source images.
    space : {"tangent", "object"}
        normal:BUMP: tangent-space (MikkTSpace) or object-space normals.
    input_name : str, optional
        What the report names as ``input``.

    Returns
    -------
    Baked
    """
    src = parse_source(source) if isinstance(source, str) else source
    bad = int(np.count_nonzero(~mesh.uv(uv_set).finite_faces()))
    if bad:
        raise MeshDataError(f"UV set {uv_set} has {bad} face(s) with NaN, infinite or out-of-range UVs: nothing can be baked "
                            "into them; recompute the UVs (`uvtool unwrap`)")
    if mipmaps not in ("runtime", "ktx2"):
        raise ValueError(f"mipmaps is 'runtime' or 'ktx2', not {mipmaps!r}")
    mipmapped = min_filter in MIPMAP_FILTERS
    if mipmaps == "ktx2" and not mipmapped:
        raise ValueError("KTX2 stores a mip chain: use a mipmap minification filter")
    texture_transform = as_texture_transform(transform) if transform is not None else None
    if isinstance(image, str) or (image is None and src.image_path):
        path = image if isinstance(image, str) else src.image_path
        image = read_image(path, max_image_pixels) if max_image_pixels else read_image(path)
    kept = [x for x in mesh.materials if _keeps_base(x, src.kind(space), uv_set, texture_transform)]
    if wrap is None:
        wrap = (kept[0].sampler.wrap_s, kept[0].sampler.wrap_t) if kept else (CLAMP_TO_EDGE, CLAMP_TO_EDGE)
    result = bake_image(mesh, src, size=resolution, uv_set=uv_set, samples=samples, padding=gutter, params=params,
                        source_mesh=source_mesh, from_uv=from_uv, image=image, space=space, transform=transform,
                        wrap=wrap, mipmaps=mipmapped)
    info = dict(result.info)
    png = result.png()
    if mipmaps == "ktx2":
        from ..io.ktx2 import encode_mips

        data, codec = encode_mips(result.mips, result.kind)
        png = dataclasses.replace(png, ktx2=data)
        info["ktx2"] = {"codec": codec, "bytes": len(data), "levels": len(result.mips)}
    out = _with_material(mesh, result, png, uv_set, Sampler(wrap[0], wrap[1], mag_filter, min_filter),
                         texture_transform)
    if result.kind == "normal":
        dropped = [x.name for x in mesh.materials if x.texture is not None and not any(x is k for k in kept)]
        info["base_colour_texture"] = "dropped" if dropped else "kept" if kept else "none"
        if dropped:
            warnings.warn(f"base-colour texture of material(s) {', '.join(dropped)} dropped: a normal map shares "
                          f"their mapping, and they are not mapped with UV set {uv_set} without a transform",
                          UVToolWarning, stacklevel=2)
    if result.kind == "data":
        info["note"] = "glTF has no slot for data maps: stored as the base-colour texture for viewing"
    info["filter"] = {"min": min_filter, "mag": mag_filter}
    info["wrap"] = {"s": wrap[0], "t": wrap[1]}
    report = {"schema_version": BAKE_SCHEMA_VERSION, "input": input_name or mesh.source or mesh.name, **info}
    return Baked(out, result, report)


def _keeps_base(x: Material, kind: str, to_uv: int, transform) -> bool:
    """Whether a normal map can go beside material ``x``'s base-colour texture: it is
    mapped with the bake's UV set and no transform (the two share one mapping)."""
    return (kind == "normal" and x.texture is not None and x.texcoord == to_uv and transform is None
            and x.transform is None)


def _with_material(m: Mesh, result: BakeResult, image: Image, to_uv: int, sampler: Sampler, transform) -> Mesh:
    """The mesh with the bake in every material: a colour or data map as the base
    colour; a tangent-space normal map as normalTexture (beside each base-colour
    texture that shares its mapping, see :func:`_keeps_base`), with the normals
    the bake used. Faces keep their materials; every other field is kept."""
    name = f"baked_{result.info['source'].split(':')[0]}"
    if result.kind != "normal":
        # Every material's base-colour slot gets the bake; all else about it is kept. The
        # texture carries the colour, so the factor goes white (alpha kept), except for a
        # transfer, whose texture is the old one re-laid and keeps the old tint.
        keep_tint = result.info["source"].split(":")[0] == "transfer"
        materials = tuple(
            dataclasses.replace(x, texture=image, texcoord=to_uv, sampler=sampler, transform=transform,
                                base_color=x.base_color if keep_tint else (1.0, 1.0, 1.0, x.base_color[3]))
            for x in (m.materials or (Material(name=name),)))
        return dataclasses.replace(m, materials=materials)
    materials = tuple(
        dataclasses.replace(x, texture=x.texture if _keeps_base(x, "normal", to_uv, transform) else None,
                            texcoord=to_uv, sampler=sampler, transform=transform, normal_texture=image, normal_scale=1.0)
        for x in (m.materials or (Material(name=name),)))
    out = dataclasses.replace(m, materials=materials)
    if result.normals is not None:
        out = dataclasses.replace(out, N=np.asarray(result.normals[0]), FN=np.asarray(result.normals[1]))
    return out
