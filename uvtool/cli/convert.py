"""``uvtool convert``: rewrite a mesh in another format, keeping every corner's UV."""

from __future__ import annotations

import click

from . import options as opt
from .options import apply_sampler_options, input_format, output_format, sampler_options


@click.command("convert")
@click.argument("source", type=click.Path(allow_dash=True))
@click.argument("target", type=click.Path(allow_dash=True))
@input_format
@output_format
@sampler_options
@opt.quiet
def command(source, target, in_format, out_format, wrap, min_filter, mag_filter, texture, quiet):
    """Convert SOURCE to TARGET (format from the extension: .glb, .gltf, .obj, .ply).

    Every corner's UV is kept. glTF output splits vertices along UV seams
    (one vertex per distinct position/UV/normal corner) and flips v to glTF's
    top-left origin; glTF in, glTF out keeps the whole document (nodes,
    animations, skins, every material slot). A .gltf gets its .bin and images
    beside it, an .obj its .mtl and textures; PLY gets per-vertex s,t. Files
    are written atomically and never over an input.

    \b
    Examples:
      uvtool convert spot.obj spot.glb --texture spot_texture.png
      uvtool convert Duck.glb duck.obj
      uvtool convert spot.obj spot.ply
      uvtool convert fuze.obj fuze.gltf --wrap clamp --min-filter linear
      cat bunny.ply | uvtool convert - - --format ply --to glb > bunny.glb
    """
    mesh = opt.read_input(source, in_format)
    mesh = apply_sampler_options(mesh, wrap, min_filter, mag_filter, texture)
    written = opt.write_output(mesh, target, out_format)
    if target != "-":
        for path in written:
            opt.say(f"wrote {path}", quiet)
