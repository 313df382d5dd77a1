"""``bake(mesh, source)``: the bake stage at mesh level: bake a texture onto a UV
set, put it in the material slot it belongs to, and report."""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import MeshDataError, UVToolWarning
from ..io.images import read_image
from ..mesh import (CLAMP_TO_EDGE, LINEAR, LINEAR_MIPMAP_LINEAR, MIPMAP_FILTERS, TEXTURE_SLOTS, Image, Material, Mesh,
                    Sampler)
from ..transforms import as_texture_transform
from .sources import Source, parse_source

if TYPE_CHECKING:
    from .baker import BakeResult

__all__ = ["BAKE_SCHEMA_VERSION", "ORM_TARGETS", "Baked", "bake", "resolve_target"]

BAKE_SCHEMA_VERSION = "1.0"


@dataclass(frozen=True)
class Baked:
    """The result of :func:`bake`.

    Attributes
    ----------
    mesh : Mesh
        The input with the bake in the target slot of every material.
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
         allow_shared_texels: bool = False, target: str | None = None, orm: bool = False,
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
    allow_shared_texels : bool
        Bake even when surface points with different values compete for texels
        (overlapping or tiled layouts); by default a MeshDataError.
    target : str, optional
        The material slot (:data:`TARGETS`): base-color, metallic-roughness
        (the source's G and B), roughness or metallic (the source's RGB mean
        into G or B), occlusion (into R), emissive, normal. Default: normal
        for a tangent-space normal map, else base-color. A roughness or
        metallic bake keeps the other channel of the material's existing
        metallic-roughness texture.
    orm : bool
        Occlusion, roughness and metallic in one image (R, G, B) referenced by
        both slots; the channels not baked now come from the material's own
        occlusion and metallic-roughness textures (white without).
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
    target = _target(target, src.kind(space), src.name)
    if orm and target not in ORM_TARGETS:
        raise MeshDataError(f"ORM packing holds occlusion, roughness and metallic; --target {target} is none of them")
    slot = TARGETS[target]
    keeps = [x for x in mesh.materials if _keeps_others(x, uv_set, texture_transform)]
    if wrap is None:
        wrap = (keeps[0].sampler.wrap_s, keeps[0].sampler.wrap_t) if keeps and any(
            x.images() for x in keeps) else (CLAMP_TO_EDGE, CLAMP_TO_EDGE)
    from .baker import bake_image  # numba kernels: imported when a bake runs, not when a step is parsed

    result = bake_image(mesh, src, size=resolution, uv_set=uv_set, samples=samples, padding=gutter, params=params,
                        source_mesh=source_mesh, from_uv=from_uv, image=image, space=space, transform=transform,
                        wrap=wrap, mipmaps=mipmapped, allow_shared_texels=allow_shared_texels,
                        kind=None if slot.colour or target == "normal" else "data", png=target not in ORM_TARGETS)
    result = _channels(result, target)
    info = dict(result.info)
    info["target"] = target
    png = None  # occlusion/roughness/metallic images are composed per material (_packed), with their KTX2
    if target not in ORM_TARGETS:
        png = result.png()
        if mipmaps == "ktx2":
            from ..io.ktx2 import encode_mips

            data, codec = encode_mips(result.mips, result.kind)
            png = dataclasses.replace(png, ktx2=data)
            info["ktx2"] = {"codec": codec, "bytes": len(data), "levels": len(result.mips)}
    out = _with_material(mesh, result, png, target, uv_set, Sampler(wrap[0], wrap[1], mag_filter, min_filter),
                         texture_transform, orm=orm, ktx2=mipmaps == "ktx2")
    if png is None and mipmaps == "ktx2":
        stored = getattr(out.materials[0], slot.field)
        info["ktx2"] = {"codec": "uastc", "bytes": len(stored.ktx2), "levels": len(result.mips)}
    if orm:
        info["packing"] = "orm"
    dropped = sorted({f"{x.name}: {s.key}" for x in mesh.materials if not any(x is k for k in keeps)
                      for s in TEXTURE_SLOTS if s.field != slot.field and getattr(x, s.field) is not None})
    if dropped:
        info["dropped_textures"] = dropped
        warnings.warn(f"texture(s) dropped ({'; '.join(dropped)}): the new {slot.key} shares one mapping with every "
                      f"slot of its material, and they are not mapped with UV set {uv_set} without a transform",
                      UVToolWarning, stacklevel=2)
    if result.kind == "normal":
        had = [x for x in mesh.materials if x.texture is not None]
        info["base_colour_texture"] = "dropped" if any(not any(x is k for k in keeps) for x in had) else (
            "kept" if had else "none")
    if result.kind == "data" and target == "base-color":
        info["note"] = "glTF has no slot for data maps: stored as the base-colour texture for viewing"
    info["filter"] = {"min": min_filter, "mag": mag_filter}
    info["wrap"] = {"s": wrap[0], "t": wrap[1]}
    report = {"schema_version": BAKE_SCHEMA_VERSION, "input": input_name or mesh.source or mesh.name, **info}
    return Baked(out, result, report)


# --target: the material slot a bake fills.
TARGETS = {
    "base-color": TEXTURE_SLOTS[0],
    "metallic-roughness": TEXTURE_SLOTS[1],
    "roughness": TEXTURE_SLOTS[1],
    "metallic": TEXTURE_SLOTS[1],
    "normal": TEXTURE_SLOTS[2],
    "occlusion": TEXTURE_SLOTS[3],
    "emissive": TEXTURE_SLOTS[4],
}


def resolve_target(target: str | None, source: Source, space: str = "tangent") -> str:
    """The slot a bake of ``source`` fills: ``target``, checked, or the default."""
    return _target(target, source.kind(space), source.name)


def _target(target: str | None, kind: str, name: str) -> str:
    """The slot name, defaulting by the source (normal for a tangent-space normal map,
    which goes nowhere else; occlusion for ``ao``; else base-color)."""
    if target is None:
        return "normal" if kind == "normal" else "occlusion" if name == "ao" else "base-color"
    if target not in TARGETS:
        raise ValueError(f"target is one of {', '.join(TARGETS)}, not {target!r}")
    if target == "normal" and kind != "normal":
        raise MeshDataError("--target normal takes a tangent-space normal map: --source normal:BUMP")
    if kind == "normal" and target != "normal":
        raise MeshDataError(f"a tangent-space normal map goes to --target normal, not {target} (--space object bakes "
                            "object-space normals as data)")
    return target


def _channels(result: BakeResult, target: str) -> BakeResult:
    """The baked RGB laid out as the slot reads it: glTF takes roughness from G and
    metallic from B of metallicRoughnessTexture (the other channel white, so its
    factor alone applies) and occlusion from R; a scalar is the RGB mean."""
    if target not in ("roughness", "metallic", "occlusion"):
        return result

    def lay(a: np.ndarray) -> np.ndarray:
        s = np.round(a[..., :3].astype(np.float64).mean(axis=2)).astype(np.uint8)
        white = np.full_like(s, 255)
        return np.stack({"roughness": (white, s, white), "metallic": (white, white, s),
                         "occlusion": (s, s, s)}[target], axis=2)

    return dataclasses.replace(result, image=lay(result.image), mips=[lay(m) for m in result.mips])


def _keeps_others(x: Material, to_uv: int, transform) -> bool:
    """Whether material ``x``'s other textures stay beside the new one: they are mapped
    with the bake's UV set and no transform (uvtool's material has one mapping)."""
    return not x.images() or (x.texcoord == to_uv and transform is None and x.transform is None)


def _with_material(m: Mesh, result: BakeResult, image: Image | None, target: str, to_uv: int, sampler: Sampler,
                   transform, orm: bool = False, ktx2: bool = False) -> Mesh:
    """The mesh with the bake in the ``target`` slot of every material, beside the
    other textures that share its mapping (:func:`_keeps_others`; the rest are
    dropped), with the normals a tangent-space bake used. The factor of the slot
    becomes neutral where the texture now carries the value (white base colour
    with alpha kept, except for a transfer, which keeps the old tint; roughness,
    metallic, occlusion strength 1; emissive 1). Faces keep their materials;
    every other field is kept. ``image`` is the encoded bake, None for the
    :data:`ORM_TARGETS`, whose images are composed per material here.

    Roughness and metallic share one image: baking one keeps the other's channel
    of a metallic-roughness texture the material already has (:func:`_packed`),
    so two runs (or two targets of one run) build it up. With ``orm`` the
    occlusion and metallic-roughness slots get one image: occlusion in R,
    roughness in G, metallic in B."""
    name = f"baked_{result.info['source'].split(':')[0]}"
    image_name = f"baked_{result.info['source']}"  # as BakeResult.png() names the image
    field = TARGETS[target].field
    keep_tint = result.info["source"].split(":")[0] == "transfer"
    factors = {
        "base-color": lambda x: {"base_color": x.base_color if keep_tint else (1.0, 1.0, 1.0, x.base_color[3])},
        "metallic-roughness": lambda x: {"metallic": 1.0, "roughness": 1.0},
        "roughness": lambda x: {"roughness": 1.0},
        "metallic": lambda x: {"metallic": 1.0},
        "normal": lambda x: {"normal_scale": 1.0},
        "occlusion": lambda x: {"occlusion_strength": 1.0},
        "emissive": lambda x: {"emissive": (1.0, 1.0, 1.0)},
    }[target]

    def baked(x: Material) -> Material:
        keep = _keeps_others(x, to_uv, transform)
        slots = {} if keep else {s.field: None for s in TEXTURE_SLOTS}  # the bake's slot is set next
        slots.update(_packed(x if keep else Material(), result.image, target, orm, ktx2, image_name)
                     if target in ORM_TARGETS else {field: image})
        return dataclasses.replace(x, **slots, texcoord=to_uv, sampler=sampler, transform=transform, **factors(x))

    out = dataclasses.replace(m, materials=tuple(baked(x) for x in (m.materials or (Material(name=name),))))
    if result.normals is not None:
        out = dataclasses.replace(out, N=np.asarray(result.normals[0]), FN=np.asarray(result.normals[1]))
    return out


ORM_TARGETS = ("metallic-roughness", "roughness", "metallic", "occlusion")


def _channel(image: Image | None, channel: int, shape: tuple[int, int]) -> np.ndarray | None:
    """Channel ``channel`` of ``image`` as (h, w) uint8 at ``shape`` (resampled
    bilinearly if its size differs), or None without an image."""
    if image is None:
        return None
    from PIL import Image as PILImage

    px = image.pixels()
    c = px[..., min(channel, px.shape[2] - 1)]
    if c.shape != shape:
        c = np.asarray(PILImage.fromarray(c).resize((shape[1], shape[0]), PILImage.BILINEAR))
    return c


def _packed(x: Material, new: np.ndarray, target: str, orm: bool, ktx2: bool, name: str) -> dict:
    """The occlusion / metallic-roughness slots of ``x`` after baking ``new``
    ((h, w, 3) uint8, laid out by :func:`_channels`) into ``target``: the channels
    the bake did not write come from ``x``'s own textures (white where it has
    none); ``orm`` puts occlusion (R), roughness (G) and metallic (B) in one image
    for both slots."""
    shape = new.shape[:2]
    white = np.full(shape, 255, np.uint8)
    mr, occ = x.metallic_roughness_texture, x.occlusion_texture

    def old(image, channel):
        c = _channel(image, channel, shape)
        return white if c is None else c

    if target == "occlusion":
        r, g, b = new[..., 0], old(mr, 1), old(mr, 2)
    elif target == "roughness":
        r, g, b = old(occ, 0), new[..., 1], old(mr, 2)
    elif target == "metallic":
        r, g, b = old(occ, 0), old(mr, 1), new[..., 2]
    else:
        r, g, b = old(occ, 0), new[..., 1], new[..., 2]
    slots = {}
    if orm:
        packed = _data_image(np.stack([r, g, b], axis=2), "baked_orm", ktx2)
        return {"occlusion_texture": packed, "metallic_roughness_texture": packed}
    if target == "occlusion":
        slots["occlusion_texture"] = _data_image(np.stack([r, r, r], axis=2), name, ktx2)
    else:
        slots["metallic_roughness_texture"] = _data_image(np.stack([white, g, b], axis=2), name, ktx2)
    return slots


def _data_image(pixels: np.ndarray, name: str, ktx2: bool) -> Image:
    """A linear data image (PNG; with its mip chain as KTX2 when asked)."""
    from ..io.images import encode_png
    from .mips import mip_chain

    image = Image(encode_png(pixels), "image/png", name)
    if ktx2:
        from ..io.ktx2 import encode_mips

        levels = [np.round(level * 255).astype(np.uint8) for level in mip_chain(pixels / 255.0, "data")]
        image = dataclasses.replace(image, ktx2=encode_mips(levels, "data")[0])
    return image
