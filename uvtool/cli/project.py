"""``uvtool project``: texture coordinates by geometric projection."""

from __future__ import annotations

import click

from .. import project as proj
from ..assign import assign_uvs, uv_report
from ..cubemap import LAYOUTS
from ..io import read_mesh, write_mesh
from ..transforms import parse_transform
from .options import apply_sampler_options, emit_json, input_format, output_format, sampler_options

REPORT_SCHEMA_VERSION = "1.0"
DEFAULT_AXIS = {"planar": "auto", "spherical": "y", "cylindrical": "auto"}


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
@click.argument("method", type=click.Choice(proj.METHODS))
@click.argument("mesh", type=click.Path(allow_dash=True))
@click.option("-o", "--output", required=True, type=click.Path(allow_dash=True), help="Output mesh (.glb, .gltf, .obj).")
@click.option("--report", type=click.Path(allow_dash=True), help="Write the JSON report here (default: stdout).")
@click.option("--axis", help="x|y|z (signed: -y), X,Y,Z, or auto. planar/cylindrical: auto, spherical: y.")
@click.option("--up", help="planar/projective: direction that becomes +v (x|y|z or X,Y,Z).")
@click.option("--center", callback=_vec3, metavar="X,Y,Z", help="spherical/cylindrical/cubemap centre (default: bounding-box centre).")
@click.option("--eye", callback=_vec3, metavar="X,Y,Z", help="projective: camera position.")
@click.option("--target", callback=_vec3, metavar="X,Y,Z", help="projective: point the camera looks at.")
@click.option("--fov", type=float, default=60.0, show_default=True, help="projective: vertical field of view, degrees.")
@click.option("--aspect", type=float, default=1.0, show_default=True, help="projective: image width / height.")
@click.option("--layout", type=click.Choice(list(LAYOUTS)), default="3x2", show_default=True, help="cubemap: face layout.")
@click.option("--padding", type=float, default=2.0, show_default=True, help="cubemap: texels kept free inside each cell.")
@click.option("--resolution", type=int, default=1024, show_default=True, help="cubemap: texture size the padding is for.")
@click.option("--no-split", is_flag=True, help="Write the raw per-vertex map (folds across cuts), for comparison.")
@click.option("--fit", is_flag=True, help="Map the UVs into [0,1]^2 keeping the aspect ratio.")
@click.option("--transform", help="'scale=SX,SY offset=OX,OY rotate=DEG' or 9 numbers (3x3 matrix, rows), after --fit.")
@click.option("--as-extension", is_flag=True, help="Store --transform as KHR_texture_transform instead of in the UVs.")
@click.option("--uv-set", type=int, default=0, show_default=True, help="UV set to write (one past the last appends).")
@input_format
@output_format
@sampler_options
def command(method, mesh, output, report, axis, up, center, eye, target, fov, aspect, layout, padding, resolution,
            no_split, fit, transform, as_extension, uv_set, in_format, out_format, wrap, min_filter, mag_filter, texture):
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
    if resolution <= 0 or padding < 0:
        raise click.UsageError("--resolution must be positive and --padding non-negative")
    m = read_mesh(mesh, format=in_format)
    m = apply_sampler_options(m, wrap, min_filter, mag_filter, texture)
    axis = axis or DEFAULT_AXIS.get(method)
    split = not no_split
    V, F = m.V, m.F
    if method == "planar":
        p = proj.planar(V, F, axis=axis, up=up)
    elif method == "projective":
        p = proj.projective(V, F, eye, target, up=up or "y", fov=fov, aspect=aspect)
    elif method == "spherical":
        p = proj.spherical(V, F, center=center, axis=axis, split=split)
    elif method == "cylindrical":
        p = proj.cylindrical(V, F, center=center, axis=axis, split=split)
    elif method == "cubemap":
        p = proj.cubemap(V, F, center=center, layout=layout, inset=padding / resolution, split=split)
    else:
        p = proj.box(V, F, split=split)
    matrix = parse_transform(transform) if transform else None
    out = assign_uvs(m, p.uv, index=uv_set, fit=fit, transform=matrix, as_extension=as_extension)
    written = write_mesh(out, output, format=out_format)
    result = {
        "schema_version": REPORT_SCHEMA_VERSION,
        "input": mesh,
        "output": written[-1],
        "method": method,
        "params": p.params,
        "uv_set": uv_set,
        **uv_report(out, uv_set),
        "behind_camera": p.behind_camera,
        "outside_image": p.outside_image,
        "pole_corners": p.pole_corners,
        "overhang_faces": p.overhang_faces,
        "notes": list(p.notes),
    }
    for note in p.notes:
        click.echo(f"Note: {note}", err=True)
    if report is not None or output != "-":
        emit_json(result, report or "-")
