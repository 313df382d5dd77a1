"""``uvtool envmap``: convert environment maps between equirectangular and cube layouts."""

from __future__ import annotations

import click

from ..io import atomic_write
from .options import emit_json

LAYOUT_NAMES = ("equirect", "cross", "3x2", "faces")


@click.command("envmap")
@click.argument("source", metavar="IN")
@click.argument("target", metavar="OUT")
@click.option("--layout", type=click.Choice(LAYOUT_NAMES),
              help="Layout of OUT [default: faces when OUT has {face}; else a cube map (cross) from an "
                   "equirectangular IN, equirectangular from a cube map].")
@click.option("--size", type=click.IntRange(4, 16384),
              help="Cube face size, or the equirectangular width [default: keeps the texel density: "
                   "face = width / 4, width = 4 x face].")
@click.option("--report", type=click.Path(allow_dash=True), help="Also write what was converted as JSON ('-': stdout).")
def command(source, target, layout, size, report):
    """Convert the environment map IN to OUT: equirectangular (2:1, three.js's
    orientation, +Y up) to a cube map and back. Cube maps use the OpenGL face
    order and orientation (+X -X +Y -Y +Z -Z, the table of `project cubemap`),
    as one horizontal cross (4:3), a 3x2 sheet, or six files from a pattern
    with {face} (px nx py ny pz nz). Lookups are filtered: bilinear on a mip
    chain at the level each output texel's footprint needs.

    \b
    Examples:
      uvtool envmap studio.png studio_cross.png
      uvtool envmap studio.png 'studio_{face}.png'
      uvtool envmap 'studio_{face}.png' back.png --layout equirect --size 2048
    """
    from ..io.images import encode_png
    from ..pictures.envmap import (
        FACE_FILES,
        cube_sheet,
        face_paths,
        to_cube,
        to_equirect,
    )
    from ..texture.mips import linear_to_srgb
    from .render import read_envmap

    env = read_envmap(source)
    if layout is None:
        layout = "faces" if "{face}" in target else ("cross" if env.kind == "equirect" else "equirect")
    if (layout == "faces") != ("{face}" in target):
        raise click.UsageError("six face files need OUT with {face} and --layout faces (or no --layout)")
    for path in [target] if layout != "faces" else face_paths(target):
        if not path.lower().endswith(".png"):
            raise click.UsageError("the environment map is written as PNG")

    def encode(x):
        import numpy as np

        return encode_png(np.round(linear_to_srgb(x) * 255).astype(np.uint8))

    w0 = int(env.textures[0].widths[0])
    if layout == "equirect":
        width = size or (4 * w0 if env.kind == "cube" else w0)
        picture = to_equirect(env, width)
        atomic_write(target, encode(picture))
        written, shape = [target], list(picture.shape[1::-1])
    else:
        face = size or (w0 // 4 if env.kind == "equirect" else w0)
        faces = to_cube(env, max(face, 1))
        if layout == "faces":
            written = face_paths(target)
            for path, f in zip(written, faces):
                atomic_write(path, encode(f))
        else:
            atomic_write(target, encode(cube_sheet(faces, layout)))
            written = [target]
        shape = [face, face]
    if report:
        emit_json({"schema_version": "1.0", "input": source, "input_layout": env.kind, "output": written,
                   "layout": layout, "size": shape, "faces": list(FACE_FILES) if layout != "equirect" else None},
                  report)
