"""``uvtool project``: texture coordinates by geometric projection."""

from __future__ import annotations

import click

from ..projection import METHODS, project
from ..projection.cubemap import LAYOUTS
from ..transforms import parse_transform
from . import options as opt
from .options import apply_sampler_options, emit_json, input_format, output_format, sampler_options


def _vec3(ctx, param, value):
    if value is None:
        return None
    try:
        v = [float(t) for t in value.split(",")]
    except ValueError:
        v = []
    if len(v) != 3:
        raise click.BadParameter("give three comma-separated numbers, e.g. 0,1.5,-2")
    return v


@click.command("project")
@click.argument("method", type=click.Choice(METHODS))
@click.argument("mesh", type=click.Path(allow_dash=True))
@opt.output()
@opt.report
@click.option("--axis", help="x|y|z (signed: -y), X,Y,Z, or auto. planar/cylindrical: auto, spherical: y.")
@click.option("--up", help="planar/projective: direction that becomes +v (x|y|z or X,Y,Z).")
@click.option("--center", callback=_vec3, metavar="X,Y,Z", help="spherical/cylindrical/cubemap centre (default: bounding-box centre).")
@click.option("--eye", callback=_vec3, metavar="X,Y,Z", help="projective: camera position.")
@click.option("--target", callback=_vec3, metavar="X,Y,Z", help="projective: point the camera looks at.")
@click.option("--fov", type=float, default=60.0, show_default=True, help="projective: vertical field of view, degrees.")
@click.option("--aspect", type=float, default=1.0, show_default=True, help="projective: image width / height.")
@click.option("--layout", type=click.Choice(list(LAYOUTS)), default="3x2", show_default=True, help="cubemap: face layout.")
@opt.padding
@opt.resolution
@click.option("--no-split", is_flag=True, help="Write the raw per-vertex map (folds across cuts), for comparison.")
@click.option("--fit", is_flag=True, help="Map the UVs into [0,1]^2 keeping the aspect ratio.")
@click.option("--transform", help="'scale=SX,SY offset=OX,OY rotate=DEG' or 9 numbers (3x3 matrix, rows), after --fit.")
@click.option("--as-extension", is_flag=True, help="Store --transform as KHR_texture_transform instead of in the UVs.")
@opt.uv_set
@opt.quiet
@input_format
@output_format
@sampler_options
def command(method, mesh, output, report, axis, up, center, eye, target, fov, aspect, layout, padding, resolution,
            no_split, fit, transform, as_extension, uv_set, quiet, in_format, out_format, wrap, min_filter, mag_filter, texture):
    """Compute UVs of MESH by METHOD and write them to --output.

    \b
    planar       orthographic along --axis (auto: best-fit plane), world units
    projective   perspective from --eye towards --target, image coords in [0,1]
    spherical    longitude/latitude about --center and --axis, in [0,1]^2
    cylindrical  angle (u in [0,1]) and height (v, in units of 2 pi R: conformal)
    cubemap      OpenGL cube faces, packed in a 3x2 or cross layout
    box          each triangle along the dominant axis of its normal, world units

    Spherical, cylindrical, cubemap and box maps split vertices along their
    cuts so no triangle spans one; --no-split shows the raw map. The JSON
    report counts seam edges, duplicated vertices and folded faces.

    \b
    Examples:
      uvtool project spherical spot.obj -o spot.glb --texture earth.png
      uvtool project cylindrical can.obj -o can.glb --axis y --report can.json
      uvtool project planar terrain.obj -o t.glb --axis y --fit --transform "scale=8"
      uvtool project cubemap bunny.off -o b.glb --layout cross --padding 4
      uvtool project projective face.obj -o f.glb --eye 0,0,3 --target 0,0,0 --fov 40
    """
    if method == "projective" and (eye is None or target is None):
        raise click.UsageError("projective needs --eye and --target")
    if as_extension and not transform:
        raise click.UsageError("--as-extension needs --transform")
    params = {
        "planar": {"axis": axis, "up": up},
        "projective": {"eye": eye, "target": target, "up": up, "fov": fov, "aspect": aspect},
        "spherical": {"center": center, "axis": axis},
        "cylindrical": {"center": center, "axis": axis},
        "cubemap": {"center": center, "layout": layout, "inset": padding / resolution},
        "box": {},
    }[method]
    opt.check_streams(output, report)
    source = opt.read_input(mesh, in_format)
    m = apply_sampler_options(source, wrap, min_filter, mag_filter, texture)
    result = project(m, method, uv_set=uv_set, fit=fit, transform=parse_transform(transform) if transform else None,
                     as_extension=as_extension, split=not no_split, input_name=mesh, **params)
    opt.warn_stale_textures(source, result.mesh, uv_set)
    written = opt.write_output(result.mesh, output, out_format)
    for note in result.projection.notes:
        opt.say(f"Note: {note}", quiet)
    if report is not None or output != "-":
        emit_json(opt.with_output(result.report, written[-1]), report or "-")
