"""``uvtool bake``: bake a texture (procedural, transferred, or a normal/data map) into a glTF."""

from __future__ import annotations

import os

import click

from ..errors import UVToolError
from ..io import atomic_write
from ..io.images import MAX_PIXELS, encode_png
from ..mesh import MIPMAP_FILTERS
from ..texture import bake
from ..texture.stage import ORM_TARGETS, resolve_target
from ..texture.sources import NAMES, parse_source
from ..transforms import parse_transform
from . import options as opt
from .options import MAG_FILTER, MIN_FILTER, emit_json, input_format, parse_wrap


def _sources(ctx, param, value):
    try:
        return tuple(parse_source(v) for v in value)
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
@opt.output()
@click.option("--source", "src", required=True, multiple=True, callback=_sources, metavar="SPEC",
              help=f"What to bake: {', '.join(NAMES)}. Repeat it, with one --target each, to fill several "
                   "slots in one run.")
@click.option("--space", type=click.Choice(["tangent", "object"]), default="tangent", show_default=True,
              help="normal:BUMP: tangent-space (MikkTSpace, glTF normalTexture) or object-space normals.")
@click.option("--bump-height", type=float, default=0.01, show_default=True,
              help="normal:BUMP: displacement of height 1, as a fraction of the bounding-box diagonal.")
@opt.resolution
@click.option("--samples", type=click.Choice(["1", "4", "9", "16"]), default="4", show_default=True,
              help="Samples per texel (antialiasing).")
@click.option("--gutter", type=click.IntRange(0, 256), default=4, show_default=True,
              help="Texels beyond chart borders filled from the nearest chart (dilation).")
@click.option("--wrap", callback=parse_wrap, metavar="S[,T]",
              help="Sampler wrap per axis: repeat, clamp or mirror [default: clamp; a normal map kept beside the "
                   "input's base-colour texture takes that texture's wrap, as they share one sampler].")
@click.option("--filter", "filters", callback=_filter, default="linear-mipmap-linear", show_default=True,
              metavar="MIN[,MAG]", help=f"Sampler filters; MIN one of {', '.join(MIN_FILTER)}.")
@click.option("--mipmaps", type=click.Choice(["runtime", "ktx2"]), default="runtime", show_default=True,
              help="runtime: PNG, the viewer builds the chain; ktx2: our chain stored as KTX2 (KHR_texture_basisu) "
                   "with the PNG as fallback (needs uvtool[ktx2]).")
@click.option("--transform", help="KHR_texture_transform to show the texture with: 'scale=SX,SY offset=OX,OY rotate=DEG'; "
                                  "the bake is done in texture space so the asset looks the same.")
@click.option("--ao-distance", type=click.FloatRange(0, None, min_open=True),
              help="ao: hits further than this (mesh units) do not occlude [default: the bounding-box diagonal].")
@click.option("--frequency", type=click.FloatRange(0, 1e9, min_open=True), default=4.0, show_default=True,
              help="Pattern frequency per unit of the mesh's bounding-box diagonal.")
@click.option("--seed", type=int, default=0, show_default=True, help="Noise seed.")
@click.option("--octaves", type=click.IntRange(1, 12), default=4, show_default=True, help="Turbulence octaves.")
@click.option("--mip-dir", type=click.Path(file_okay=False), help="Also write every mip level as a PNG here.")
@opt.report
@opt.uv_set
@click.option("--from", "from_mesh", type=click.Path(dir_okay=False),
              help="transfer / image:PATH: the mesh with the source layout (same faces; default MESH itself).")
@click.option("--from-uv", type=int, default=0, show_default=True, help="transfer / image:PATH: the source UV set.")
@click.option("--max-image-pixels", type=click.IntRange(1), default=MAX_PIXELS, show_default=True,
              help="Refuse larger source images (decompression bombs).")
@click.option("--target", multiple=True,
              type=click.Choice(["base-color", "metallic-roughness", "roughness", "metallic", "occlusion", "emissive",
                                 "normal"]),
              help="Material slot to fill [default: normal for normal:BUMP in tangent space, occlusion for ao, else "
                   "base-color]; roughness/metallic/occlusion take the source's brightness. With several --source, "
                   "one --target each, in the same order.")
@click.option("--orm", is_flag=True,
              help="Pack occlusion (R), roughness (G) and metallic (B) into one image both slots use; the channels "
                   "not baked come from the material's own textures.")
@click.option("--allow-shared-texels", is_flag=True,
              help="Bake even where several surface points with different values claim one texel (overlapping or "
                   "tiled layouts; the report's contested_texels counts them).")
@input_format
@opt.output_format
def command(mesh, output, src, space, bump_height, resolution, samples, gutter, wrap, filters, mipmaps, transform, ao_distance,
            frequency,
            seed, octaves, mip_dir, report, uv_set, from_mesh, from_uv, max_image_pixels, target, orm, allow_shared_texels,
            in_format, out_format):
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
      ao[:RAYS]         ambient occlusion, RAYS cosine-weighted rays per texel
                        (default 64) against the mesh, into the occlusion slot

    The output is a .glb/.gltf (the texture in the material slot it belongs
    to) or a .png (the image alone). Mipmap filters (the default) round
    --resolution up to a power of two; the report counts, per mip level,
    chart texels that fetch background.

    \b
    Examples:
      uvtool bake spot_auto.glb -o spot_marble.glb --source marble --resolution 2048
      uvtool bake spot.obj -o grid.glb --source uvgrid --mip-dir mips/
      uvtool bake spot_auto.glb -o spot_new.glb --source image:spot_texture.png --from spot.obj
      uvtool bake spot_auto.glb -o bumpy.glb --source normal:noise --frequency 16 --bump-height 0.005
      uvtool bake tiles.obj -o tiles.glb --source checker --transform "rotate=90" --mipmaps ktx2
      uvtool bake spot_auto.glb -o rough.glb --source turbulence --target roughness
      uvtool bake room_lightmap.glb -o room_ao.glb --source ao:128 --ao-distance 0.5 --resolution 2048
    """
    several = len(src) > 1
    if several and len(target) != len(src):
        raise click.UsageError(f"{len(src)} --source need as many --target, one each in the same order "
                               f"(got {len(target)})")
    if len(target) > len(src):
        raise click.UsageError("one --target per --source")
    if several and (output.lower().endswith(".png") or mip_dir):
        raise click.UsageError("several bakes write a glTF: -o x.png and --mip-dir take one --source")
    if from_mesh and all(s.image_path is None and s.name != "transfer" for s in src):
        raise click.UsageError("--from goes with --source transfer, image:PATH or normal:image:PATH")
    opt.check_streams(output, report)
    min_filter, mag_filter = filters
    if mipmaps == "ktx2" and min_filter not in MIPMAP_FILTERS:
        raise click.UsageError("--mipmaps ktx2 stores a mip chain: use a mipmap --filter")
    try:
        slot = [resolve_target(target[k] if target else None, spec, space) for k, spec in enumerate(src)]
    except UVToolError as exc:
        raise click.UsageError(str(exc)) from None
    if orm and not any(t in ORM_TARGETS for t in slot):
        raise click.UsageError("--orm packs occlusion, roughness and metallic: bake one of them")
    if len(set(slot)) < len(slot):
        raise click.UsageError(f"each slot once: --target {', '.join(slot)}")
    current = opt.read_input(mesh, in_format)
    source_mesh = opt.read_input(from_mesh, None) if from_mesh else None
    results = []
    for k, spec in enumerate(src):
        result = bake(current, spec, uv_set=uv_set, resolution=resolution, samples=int(samples),
                      gutter=gutter, wrap=wrap, min_filter=min_filter, mag_filter=mag_filter, mipmaps=mipmaps,
                      transform=parse_transform(transform) if transform else None,
                      params={"frequency": frequency, "seed": seed, "octaves": octaves, "bump_height": bump_height,
                              **({"ao_distance": ao_distance} if ao_distance else {})},
                      source_mesh=source_mesh, from_uv=from_uv, max_image_pixels=max_image_pixels, space=space,
                      allow_shared_texels=allow_shared_texels, target=slot[k],
                      orm=orm and slot[k] in ORM_TARGETS, input_name=mesh)
        results.append(result)
        current = result.mesh
    if output.lower().endswith(".png"):
        atomic_write(output, result.texture.png().data)  # encoded once, by the bake when it could
        written = output
    else:
        written = opt.write_output(current, output, out_format)[-1]
    if mip_dir:
        os.makedirs(mip_dir, exist_ok=True)
        for k, level in enumerate(result.texture.mips):
            atomic_write(os.path.join(mip_dir, f"level{k:02d}.png"), encode_png(level))
    if report is not None or output != "-":
        if several:
            out = {"schema_version": "1.0", "input": mesh, "output": written,
                   "bakes": [opt.with_output(r.report, written) for r in results]}
        else:
            out = opt.with_output(result.report, written)
        emit_json(out, report or "-")
