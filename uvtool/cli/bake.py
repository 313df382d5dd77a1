"""``uvtool bake``: bake a procedural solid texture into a glTF with a mipmapped texture."""

from __future__ import annotations

import dataclasses
import os

import click

from ..io import atomic_write, read_mesh, write_mesh
from ..io.images import MAX_PIXELS, read_image
from ..mesh import LINEAR, LINEAR_MIPMAP_LINEAR, Material, Sampler
from ..texture.bake import SOURCES, bake
from .options import WRAP, emit_json, input_format


def _wrap(ctx, param, value):
    parts = value.lower().split(",")
    if len(parts) > 2 or any(p not in WRAP for p in parts):
        raise click.BadParameter("use S or S,T with repeat, clamp or mirror")
    return WRAP[parts[0]], WRAP[parts[-1]]


@click.command("bake")
@click.argument("mesh", type=click.Path(allow_dash=True))
@click.option("-o", "--output", required=True, type=click.Path(), help="Output .glb or .gltf (the texture is embedded/beside).")
@click.option("--source", type=click.Choice(SOURCES), required=True, help="What to bake.")
@click.option("--size", type=click.IntRange(4, 16384), default=1024, show_default=True,
              help="Texture size (rounded up to a power of two for the mip chain).")
@click.option("--samples", type=click.Choice(["1", "4", "9", "16"]), default="4", show_default=True,
              help="Samples per texel (antialiasing).")
@click.option("--padding", type=click.IntRange(0, 64), default=4, show_default=True, help="Gutter texels filled by dilation.")
@click.option("--wrap", callback=_wrap, default="clamp", show_default=True, metavar="S[,T]", help="Sampler wrap per axis.")
@click.option("--frequency", type=float, default=4.0, show_default=True,
              help="Pattern frequency per unit of the mesh's bounding-box diagonal.")
@click.option("--seed", type=int, default=0, show_default=True, help="Noise seed.")
@click.option("--octaves", type=click.IntRange(1, 12), default=4, show_default=True, help="Turbulence octaves.")
@click.option("--mip-dir", type=click.Path(file_okay=False), help="Also write every mip level as a PNG here.")
@click.option("--report", type=click.Path(allow_dash=True), help="Write the JSON report here (default: stdout).")
@click.option("--uv-set", type=int, default=0, show_default=True, help="UV set to bake into.")
@click.option("--from", "from_mesh", type=click.Path(dir_okay=False),
              help="transfer: the mesh with the source layout and texture (same faces; default MESH itself).")
@click.option("--from-uv", type=int, default=0, show_default=True, help="transfer: the source UV set.")
@click.option("--image", type=click.Path(dir_okay=False), help="transfer: the source image (default: the source's texture).")
@click.option("--max-image-pixels", type=click.IntRange(1), default=MAX_PIXELS, show_default=True,
              help="Refuse larger source images (decompression bombs).")
@input_format
def command(mesh, output, source, size, samples, padding, wrap, frequency, seed, octaves, mip_dir, report, uv_set,
            from_mesh, from_uv, image, max_image_pixels, in_format):
    """Bake a procedural texture onto MESH's UVs and write a glTF whose sampler
    has minFilter LINEAR_MIPMAP_LINEAR (viewers build the chain).

    Solid textures (checker, stripes, noise, turbulence, marble) are evaluated
    at each texel's surface point, so they are continuous across seams;
    uvgrid is drawn in UV space to show a layout's orientation and scale.

    transfer moves a texture from another layout of the same faces (--from,
    --from-uv, --image), so a re-unwrapped asset keeps its look.

    \b
    Examples:
      uvtool bake spot_auto.glb -o spot_marble.glb --source marble --size 2048
      uvtool bake spot.obj -o grid.glb --source uvgrid --mip-dir mips/
      uvtool bake spot_auto.glb -o spot_new.glb --source transfer --from spot.obj --image spot_texture.png
    """
    if source != "transfer" and (from_mesh or image):
        raise click.UsageError("--from and --image go with --source transfer")
    m = read_mesh(mesh, format=in_format)
    result = bake(m, source, size=size, uv_set=uv_set, samples=int(samples), padding=padding,
                  params={"frequency": frequency, "seed": seed, "octaves": octaves},
                  source_mesh=read_mesh(from_mesh) if from_mesh else None, from_uv=from_uv,
                  image=read_image(image, max_image_pixels) if image else None)
    sampler = Sampler(wrap_s=wrap[0], wrap_t=wrap[1], mag_filter=LINEAR, min_filter=LINEAR_MIPMAP_LINEAR)
    material = Material(name=f"baked_{source}", texture=result.png(), texcoord=uv_set, sampler=sampler)
    out = dataclasses.replace(m, materials=(material,), FM=None)
    written = write_mesh(out, output)
    if mip_dir:
        import io

        from PIL import Image as PILImage

        os.makedirs(mip_dir, exist_ok=True)
        for k, level in enumerate(result.mips):
            buf = io.BytesIO()
            PILImage.fromarray(level).save(buf, format="PNG")
            atomic_write(os.path.join(mip_dir, f"level{k:02d}.png"), buf.getvalue())
    emit_json({"schema_version": "1.0", "input": mesh, "output": written[-1], **result.info}, report or "-")
