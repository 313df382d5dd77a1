"""``uvtool displace``: subdivide a mesh and move it along its normals by a height map."""

from __future__ import annotations

import click

from ..geometry import bbox_diagonal
from ..io.images import MAX_PIXELS, read_image
from ..mesh import REPEAT
from ..texture.sources import SOLID
from . import options as opt
from .options import emit_json, input_format, parse_wrap

MAP_SPEC = ", ".join(SOLID) + " or image:PATH"


def _map(ctx, param, value: str) -> str:
    if value.startswith("image:") and len(value) > 6 or value in SOLID:
        return value
    raise click.BadParameter(f"a height map is {MAP_SPEC}")


@click.command("displace")
@click.argument("mesh", type=click.Path(allow_dash=True))
@opt.output()
@click.option("--map", "height_map", required=True, callback=_map, metavar="SPEC",
              help=f"Height map: {MAP_SPEC} (an image is sampled at the mesh's UVs; its RGB mean is the height).")
@click.option("--height", type=float, required=True, help="Displacement of height 1, in mesh units.")
@click.option("--midlevel", type=float, default=0.0, show_default=True, help="The height that does not move.")
@click.option("--subdivide", "subdivisions", type=click.IntRange(0, 12), help="Levels of midpoint subdivision (x4 faces).")
@click.option("--max-edge", type=click.FloatRange(0, None, min_open=True),
              help="Subdivide until no edge is longer than this (mesh units).")
@click.option("--wrap", callback=parse_wrap, metavar="S[,T]", help="Image wrap per axis: repeat, clamp or mirror "
                                                                    "[default: repeat].")
@click.option("--frequency", type=click.FloatRange(0, 1e9, min_open=True), default=4.0, show_default=True,
              help="Solid maps: pattern frequency per unit of the bounding-box diagonal.")
@click.option("--seed", type=int, default=0, show_default=True, help="Solid maps: noise seed.")
@click.option("--octaves", type=click.IntRange(1, 12), default=4, show_default=True, help="turbulence/marble octaves.")
@click.option("--bake-normal", type=click.Path(dir_okay=False),
              help="Also write the undisplaced mesh with a tangent-space normal map of the detail (GLB/glTF).")
@click.option("--resolution", type=click.IntRange(1, 16384), default=1024, show_default=True,
              help="--bake-normal: the normal map's size.")
@click.option("--allow-shared-texels", is_flag=True,
              help="--bake-normal: bake even where several surface points claim one texel (overlapping or tiled "
                   "layouts).")
@opt.report
@opt.uv_set
@input_format
@opt.output_format
def command(mesh, output, height_map, height, midlevel, subdivisions, max_edge, wrap, frequency, seed, octaves,
            bake_normal, resolution, allow_shared_texels, report, uv_set, in_format, out_format):
    """Subdivide MESH and move every vertex along its normal by HEIGHT x (map - MIDLEVEL).

    Midpoint subdivision (--subdivide N, or --max-edge L) keeps UV seams and the
    surface connected; vertices on a seam move once, by the mean of their
    corners' heights, so seams never open. Normals are recomputed from the
    displaced surface. --bake-normal writes the classic pair's other half:
    the original mesh with the normal map of the same detail; both are
    computed before either is written, so a bake that fails writes nothing.

    \b
    Examples:
      uvtool displace plane.obj -o terrain.glb --map image:height.png --height 0.2 --subdivide 6
      uvtool displace spot.obj -o bumpy.glb --map noise --frequency 16 --height 0.01 --max-edge 0.01
      uvtool displace rock.glb -o rock_hi.glb --map turbulence --height 0.05 --subdivide 3 --bake-normal rock_lo.glb
    """
    from ..texture import bake
    from ..texture.displace import displace

    opt.check_streams(output, report)
    source = opt.read_input(mesh, in_format)
    image = None
    name = height_map
    if height_map.startswith("image:"):
        image = read_image(height_map[6:], MAX_PIXELS).pixels()
        name = "image"
    params = {"frequency": frequency, "seed": seed, "octaves": octaves}
    result = displace(source, name, height, subdivisions=subdivisions, max_edge=max_edge, uv_set=uv_set,
                      midlevel=midlevel, image=image, wrap=wrap or (REPEAT, REPEAT), params=params, input_name=mesh)
    baked = None
    if bake_normal:
        diag = bbox_diagonal(source.V) or 1.0
        baked = bake(source, f"normal:{height_map}", uv_set=uv_set, resolution=resolution, from_uv=uv_set,
                     params={**params, "bump_height": height / diag}, allow_shared_texels=allow_shared_texels,
                     input_name=mesh)
    written = opt.write_output(result.mesh, output, out_format)
    out = {"schema_version": "1.0", **result.report, "output": written[-1]}
    if baked is not None:
        out["normal_map"] = opt.write_output(baked.mesh, bake_normal, None)[-1]
    if report is not None or output != "-":
        emit_json(out, report or "-")
