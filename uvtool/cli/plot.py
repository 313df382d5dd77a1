"""``uvtool plot``: a picture of a UV layout, coloured by chart or by a distortion measure."""

from __future__ import annotations

import click

from ..io import atomic_write
from ..io.images import read_image
from . import options as opt
from .options import emit_json, input_format

COLOURS = ("charts", "stretch", "conformal", "area", "density", "flips", "overlaps", "mip-clash:L")


def _colour(ctx, param, value):
    from ..errors import MeshDataError
    from ..pictures.layout import parse_colour

    try:
        parse_colour(value)
    except MeshDataError as exc:
        raise click.BadParameter(str(exc)) from None
    return value


@click.command("plot")
@click.argument("mesh", type=click.Path(allow_dash=True))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="The picture: .png, or .svg (meshes up to 50,000 faces).")
@click.option("--color", "colour", default="charts", show_default=True, callback=_colour,
              metavar="|".join(COLOURS), help="What the faces show.")
@click.option("--resolution", type=click.IntRange(4, 16384), default=1024, show_default=True,
              help="Texture size the figures (utilization, mip-clash blocks) are measured at.")
@click.option("--texture", is_flag=False, flag_value="own", default=None, metavar="[PATH]",
              help="Draw a texture under the faces: the mesh's own base colour (no value) or PATH.")
@click.option("--size", type=click.IntRange(64, 16384), default=1024, show_default=True,
              help="Pixels along the layout's longer side.")
@click.option("--report", type=click.Path(allow_dash=True), help="Also write the figures shown as JSON ('-': stdout).")
@opt.uv_set
@input_format
def command(mesh, output, colour, resolution, texture, size, report, uv_set, in_format):
    """Draw the UV layout of MESH: triangles in texture space over the [0,1]
    square (and every tile the layout reaches), chart outlines, flipped faces
    outlined red and overlapping ones magenta, a title line with the key
    figures and a colour bar (heat maps) or a legend (charts, flips, overlaps).

    \b
    Colourings:
      charts     one colour per chart
      stretch    L2 stretch sqrt((s1^2 + s2^2)/2) per face, 0.5 to 2 on a log scale (1 ideal)
      conformal  s1/s2 (angle distortion), 1 to 2
      area       log2 of the face's share of UV area over its share of 3D area, -2 to 2
      density    texels per mesh unit at 1024^2 (1st-99th percentile)
      flips      faces flipped against their chart
      overlaps   faces overlapping another face
      mip-clash:L  the texel blocks mip level L averages (2^L x 2^L texels at
                 --resolution) that mix two or more charts: where a
                 distant view bleeds one chart's colours into another's

    \b
    Examples:
      uvtool plot spot_auto.glb -o layout.png --color stretch
      uvtool plot Duck.glb -o duck.png --texture
      uvtool plot pizza.obj -o pizza.svg --color area
      uvtool plot spot_auto.glb -o clash.png --color mip-clash:4 --resolution 1024
    """
    from ..pictures import plot_layout

    m = opt.read_input(mesh, in_format)
    image = None
    if texture == "own":
        textured = [x.texture for x in m.materials if x.texture is not None]
        if not textured:
            raise click.UsageError("--texture without a path draws the mesh's own texture, and it has none")
        image = textured[0]
    elif texture:
        image = read_image(texture)
    svg = output.lower().endswith(".svg")
    if not svg and not output.lower().endswith(".png"):
        raise click.UsageError("the picture is a .png or an .svg")
    layout = plot_layout(m, colour, uv_set=uv_set, size=size, texture=image, svg=svg, resolution=resolution)
    if svg:
        atomic_write(output, layout.svg.encode())
    else:
        from ..io.images import encode_png

        atomic_write(output, encode_png(layout.image))
    if report:
        emit_json({"schema_version": "1.1", "input": mesh, "output": output, "color": colour,
                   "frame": list(layout.frame), **layout.figures}, report)
