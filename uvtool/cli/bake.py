"""``uvtool bake``: bake a texture (procedural, transferred, or a normal/data map) into a glTF."""

from __future__ import annotations

import dataclasses
import os

import click
import numpy as np

from ..errors import UVToolError
from ..io import atomic_write, read_mesh, write_mesh
from ..io.images import MAX_PIXELS, read_image
from ..mesh import CLAMP_TO_EDGE, Image, Material, Sampler
from ..texture.bake import encode_png, bake
from ..texture.sources import NAMES, parse_source
from ..transforms import as_texture_transform, parse_transform
from .options import MAG_FILTER, MIN_FILTER, _wrap, emit_json, input_format

MIPMAP_FILTERS = {v for name, v in MIN_FILTER.items() if "mipmap" in name}


def _source(ctx, param, value):
    try:
        return parse_source(value)
    except UVToolError as e:
        raise click.BadParameter(str(e)) from None


def _filter(ctx, param, value):
    parts = value.lower().split(",")
    if len(parts) > 2 or parts[0] not in MIN_FILTER or (len(parts) == 2 and parts[1] not in MAG_FILTER):
        raise click.BadParameter(f"use MIN[,MAG]: MIN one of {', '.join(MIN_FILTER)}; MAG nearest or linear")
    mag = parts[1] if len(parts) == 2 else ("nearest" if parts[0].startswith("nearest") else "linear")
    return MIN_FILTER[parts[0]], MAG_FILTER[mag]


@click.command("bake")
@click.argument("mesh", type=click.Path(allow_dash=True))
@click.option("-o", "--output", required=True, type=click.Path(),
              help="Output .glb or .gltf (texture embedded/beside), or .png for the image alone.")
@click.option("--source", "src", required=True, callback=_source, metavar="SPEC",
              help=f"What to bake: {', '.join(NAMES)}.")
@click.option("--space", type=click.Choice(["tangent", "object"]), default="tangent", show_default=True,
              help="normal:BUMP: tangent-space (MikkTSpace, glTF normalTexture) or object-space normals.")
@click.option("--bump-height", type=float, default=0.01, show_default=True,
              help="normal:BUMP: displacement of height 1, as a fraction of the bounding-box diagonal.")
@click.option("--size", type=click.IntRange(4, 16384), default=1024, show_default=True,
              help="Texture size (rounded up to a power of two with a mipmap filter).")
@click.option("--samples", type=click.Choice(["1", "4", "9", "16"]), default="4", show_default=True,
              help="Samples per texel (antialiasing).")
@click.option("--padding", type=click.IntRange(0, 64), default=4, show_default=True, help="Gutter texels filled by dilation.")
@click.option("--wrap", callback=_wrap, metavar="S[,T]",
              help="Sampler wrap per axis: repeat, clamp or mirror [default: clamp; a normal map kept beside the "
                   "input's base-colour texture takes that texture's wrap, as they share one sampler].")
@click.option("--filter", "filters", callback=_filter, default="linear-mipmap-linear", show_default=True,
              metavar="MIN[,MAG]", help=f"Sampler filters; MIN one of {', '.join(MIN_FILTER)}.")
@click.option("--mipmaps", type=click.Choice(["runtime", "ktx2"]), default="runtime", show_default=True,
              help="runtime: PNG, the viewer builds the chain; ktx2: our chain stored as KTX2 (KHR_texture_basisu) "
                   "with the PNG as fallback (needs uvtool[ktx2]).")
@click.option("--transform", help="KHR_texture_transform to show the texture with: 'scale=SX,SY offset=OX,OY rotate=DEG'; "
                                  "the bake is done in texture space so the asset looks the same.")
@click.option("--frequency", type=float, default=4.0, show_default=True,
              help="Pattern frequency per unit of the mesh's bounding-box diagonal.")
@click.option("--seed", type=int, default=0, show_default=True, help="Noise seed.")
@click.option("--octaves", type=click.IntRange(1, 12), default=4, show_default=True, help="Turbulence octaves.")
@click.option("--mip-dir", type=click.Path(file_okay=False), help="Also write every mip level as a PNG here.")
@click.option("--report", type=click.Path(allow_dash=True), help="Write the JSON report here (default: stdout).")
@click.option("--to-uv", "--uv-set", "to_uv", type=int, default=0, show_default=True, help="UV set to bake into.")
@click.option("--from", "from_mesh", type=click.Path(dir_okay=False),
              help="transfer / image:PATH: the mesh with the source layout (same faces; default MESH itself).")
@click.option("--from-uv", type=int, default=0, show_default=True, help="transfer / image:PATH: the source UV set.")
@click.option("--max-image-pixels", type=click.IntRange(1), default=MAX_PIXELS, show_default=True,
              help="Refuse larger source images (decompression bombs).")
@input_format
def command(mesh, output, src, space, bump_height, size, samples, padding, wrap, filters, mipmaps, transform, frequency,
            seed, octaves, mip_dir, report, to_uv, from_mesh, from_uv, max_image_pixels, in_format):
    """Bake a texture onto MESH's UVs and write a glTF with it.

    \b
    Sources (--source):
      checker, stripes, noise, turbulence, marble  solid textures at each texel's
                        surface point: continuous across seams
      uvgrid            a UV-space grid showing a layout's orientation and scale
      transfer          the texture of --from (another layout of the same faces)
      image:PATH        an image in the layout of --from/--from-uv
      normal:BUMP       normal map of a height field BUMP (a solid name or
                        image:PATH); tangent space writes normalTexture and
                        MikkTSpace TANGENTs, --space object a data map
      normal, position  object-space normal / position maps (data)

    Mipmap filters (the default) round --size up to a power of two; the
    report counts, per mip level, chart texels that fetch background.

    \b
    Examples:
      uvtool bake spot_auto.glb -o spot_marble.glb --source marble --size 2048
      uvtool bake spot.obj -o grid.glb --source uvgrid --mip-dir mips/
      uvtool bake spot_auto.glb -o spot_new.glb --source image:spot_texture.png --from spot.obj
      uvtool bake spot_auto.glb -o bumpy.glb --source normal:noise --frequency 16 --bump-height 0.005
      uvtool bake tiles.obj -o tiles.glb --source checker --wrap repeat --transform scale=4 --mipmaps ktx2
    """
    if src.image_path is None and src.name != "transfer" and from_mesh:
        raise click.UsageError("--from goes with --source transfer, image:PATH or normal:image:PATH")
    min_filter, mag_filter = filters
    mipmapped = min_filter in MIPMAP_FILTERS
    if mipmaps == "ktx2" and not mipmapped:
        raise click.UsageError("--mipmaps ktx2 stores a mip chain: use a mipmap --filter")
    matrix = parse_transform(transform) if transform else None
    texture_transform = as_texture_transform(matrix) if matrix is not None else None
    to_png = output.lower().endswith(".png")
    m = read_mesh(mesh, format=in_format)
    base = _kept_base(m, src.kind(space), to_uv, texture_transform)
    if wrap is None:
        wrap = (base.sampler.wrap_s, base.sampler.wrap_t) if base is not None else (CLAMP_TO_EDGE, CLAMP_TO_EDGE)
    result = bake(m, src, size=size, uv_set=to_uv, samples=int(samples), padding=padding,
                  params={"frequency": frequency, "seed": seed, "octaves": octaves, "bump_height": bump_height},
                  source_mesh=read_mesh(from_mesh) if from_mesh else None, from_uv=from_uv,
                  image=read_image(src.image_path, max_image_pixels) if src.image_path else None, space=space,
                  transform=matrix, wrap=wrap, mipmaps=mipmapped)
    info = dict(result.info)
    if to_png:
        atomic_write(output, encode_png(result.image))
        written = output
    else:
        image = result.png()
        if mipmaps == "ktx2":
            from ..io.ktx2 import encode_mips

            data, codec = encode_mips(result.mips, result.kind)
            image = dataclasses.replace(image, ktx2=data)
            info["ktx2"] = {"codec": codec, "bytes": len(data), "levels": len(result.mips)}
        out = _with_material(m, result, image, base, to_uv, Sampler(wrap[0], wrap[1], mag_filter, min_filter),
                             texture_transform)
        if result.kind == "normal":
            info["base_colour_texture"] = "kept" if base is not None else (
                "dropped" if m.materials and m.materials[0].texture is not None else "none")
        written = write_mesh(out, output)[-1]
        if result.kind == "data":
            info["note"] = "glTF has no slot for data maps: stored as the base-colour texture for viewing"
    if mip_dir:
        os.makedirs(mip_dir, exist_ok=True)
        for k, level in enumerate(result.mips):
            atomic_write(os.path.join(mip_dir, f"level{k:02d}.png"), encode_png(level))
    info["filter"] = {"min": min_filter, "mag": mag_filter}
    info["wrap"] = {"s": wrap[0], "t": wrap[1]}
    emit_json({"schema_version": "1.0", "input": mesh, "output": written, **info}, report or "-")


def _kept_base(m, kind: str, to_uv: int, transform) -> Material | None:
    """The input material whose base-colour texture a normal map goes beside: the
    first one, when its texture is mapped with the bake's UV set and no transform."""
    if kind != "normal" or not m.materials:
        return None
    base = m.materials[0]
    ok = base.texture is not None and base.texcoord == to_uv and transform is None and base.transform is None
    return base if ok else None


def _with_material(m, result, image: Image, base: Material | None, to_uv: int, sampler: Sampler, transform):
    """The mesh with one material showing the bake: a colour or data map as base
    colour; a tangent-space normal map as normalTexture (beside ``base``'s
    base colour and texture, or the input's first material's colour factor),
    with the normals the bake used."""
    name = f"baked_{result.info['source'].split(':')[0]}"
    if result.kind != "normal":
        material = Material(name=name, texture=image, texcoord=to_uv, sampler=sampler, transform=transform)
        return dataclasses.replace(m, materials=(material,), FM=None)
    first = base or (m.materials[0] if m.materials else Material(name=name))
    material = dataclasses.replace(first, texture=base.texture if base is not None else None, texcoord=to_uv,
                                   sampler=sampler, transform=transform, normal_texture=image)
    out = dataclasses.replace(m, materials=(material,), FM=None)
    if result.normals is not None:
        out = dataclasses.replace(out, N=np.asarray(result.normals[0]), FN=np.asarray(result.normals[1]))
    return out
