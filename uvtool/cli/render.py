"""``uvtool render``: a picture of a textured mesh by uvtool's software renderer."""

from __future__ import annotations

import click

from ..io import atomic_write
from . import options as opt
from .options import emit_json, input_format

VIEW_NAMES = ("iso", "front", "back", "left", "right", "top", "bottom")


def _vector(ctx, param, value):
    if value is None:
        return None
    try:
        xyz = tuple(float(x) for x in value.split(","))
    except ValueError:
        xyz = ()
    if len(xyz) != 3:
        raise click.BadParameter("give three numbers X,Y,Z")
    return xyz


def _size(ctx, param, value):
    try:
        w, h = (int(x) for x in value.lower().split("x"))
    except ValueError:
        raise click.BadParameter("give WxH, e.g. 1024x768") from None
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise click.BadParameter("width and height must be within 16..8192")
    return w, h


def _filter(ctx, param, value):
    from ..errors import MeshDataError
    from ..pictures.sampling import parse_filter

    try:
        return parse_filter(value)
    except MeshDataError as exc:
        raise click.BadParameter(str(exc)) from None


@click.command("render")
@click.argument("mesh", type=click.Path(allow_dash=True))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), help="The picture (.png).")
@click.option("--view", type=click.Choice(VIEW_NAMES), default="iso", show_default=True,
              help="Where the camera stands, framing the whole mesh.")
@click.option("--eye", callback=_vector, metavar="X,Y,Z", help="Camera position instead of a named view.")
@click.option("--target", callback=_vector, metavar="X,Y,Z", help="Point looked at [default: the bounding box's centre].")
@click.option("--fov", type=click.FloatRange(1, 150), default=35.0, show_default=True,
              help="Vertical field of view, degrees.")
@click.option("--size", default="1024x768", show_default=True, callback=_size, metavar="WxH", help="Picture size.")
@click.option("--texture", default="own", show_default=True, metavar="own|checker|uvgrid|none|PATH",
              help="Base colour: the materials' own textures, a checker or UV grid, none, or an image file.")
@click.option("--filter", "filter_", default="trilinear", show_default=True, callback=_filter,
              metavar="nearest|bilinear|trilinear|anisotropic[:N]", help="Texture filtering (anisotropic: N probes, 8).")
@click.option("--affine", is_flag=True, help="Interpolate affinely in screen space (wrong; shows why perspective matters).")
@click.option("--light", callback=_vector, metavar="X,Y,Z",
              help="World direction towards the light [default: above and right of the camera].")
@click.option("--shadows", is_flag=True, help="Cast shadows (a shadow map with percentage-closer filtering).")
@click.option("--env", "env_path", type=click.Path(), metavar="MAP",
              help="Environment map as background and reflection: a 2:1 equirectangular PNG/JPEG, a 4:3 cross, "
                   "a 3:2 sheet, or six faces as a pattern with {face} (px nx py ny pz nz).")
@click.option("--mirror", is_flag=True, help="Render every material as a perfect mirror (shows --env).")
@click.option("--unlit", is_flag=True, help="Base colour only, no lighting.")
@click.option("--turntable", type=click.IntRange(1, 64), metavar="N",
              help="N views around the vertical axis through the target, in one contact sheet.")
@click.option("--supersample", type=click.IntRange(1, 4), default=2, show_default=True,
              help="Samples per pixel along each axis (anti-aliasing).")
@click.option("--report", type=click.Path(allow_dash=True), help="Also write what was drawn as JSON ('-': stdout).")
@click.option("--uv-set", type=click.IntRange(0, 255), default=None,
              help="UV set for checker/uvgrid/PATH textures [default: each material's].")
@input_format
def command(mesh, output, view, eye, target, fov, size, texture, filter_, affine, light, shadows, env_path, mirror,
            unlit, turntable, supersample, report, uv_set, in_format):
    """Render MESH to a PNG with uvtool's own software renderer, which looks
    textures up as a GPU does: perspective-correct interpolation, the pixel
    footprint from exact UV derivatives, the mip level from its longer axis,
    nearest / bilinear / trilinear / anisotropic filtering, the samplers' wrap
    modes and KHR_texture_transform. Materials are shaded with every texture
    slot (base colour, metallic-roughness, normal map in MikkTSpace frames,
    occlusion, emissive) under one directional light and a sky/ground ambient.

    \b
    Examples:
      uvtool render spot_bumps.glb -o spot.png
      uvtool render spot_auto.glb -o grid.png --texture uvgrid --view front
      uvtool render plane.glb -o aniso.png --eye 0,0.2,3 --filter anisotropic:16
      uvtool render Duck.glb -o duck.png --shadows --env studio.png
      uvtool render spot_bumps.glb -o turn.png --turntable 8 --size 320x320
    """
    from ..errors import MeshDataError
    from ..io.images import encode_png, read_image
    from ..pictures.camera import fit_camera
    from ..pictures.render import TextureCache, contact_sheet, render

    if not output.lower().endswith(".png"):
        raise click.UsageError("the picture is a .png")
    m = opt.read_input(mesh, in_format)
    tex = None if texture == "none" else texture
    if texture not in ("own", "checker", "uvgrid", "none"):
        tex = read_image(texture)
    env = read_envmap(env_path) if env_path else None
    if mirror and env is None:
        raise click.UsageError("--mirror reflects an environment: give one with --env")
    width, height = size
    try:
        camera = fit_camera(m.V, view, width, height, fov, eye=eye, target=target)
    except MeshDataError as exc:
        raise click.BadParameter(str(exc)) from None
    cameras = [camera.orbit(360.0 * i / turntable) for i in range(turntable)] if turntable else [camera]
    name, probes = filter_
    pictures = []
    figures = None
    cache = TextureCache()
    for cam in cameras:
        r = render(m, cam, texture=tex, uv_set=uv_set, filter=name, probes=probes, perspective=not affine,
                   light=light, shadows=shadows, env=env, mirror=mirror, unlit=unlit, supersample=supersample, textures=cache)
        pictures.append(r.image)
        figures = figures or r.figures
    atomic_write(output, encode_png(contact_sheet(pictures) if turntable else pictures[0]))
    if report:
        emit_json({"schema_version": "1.0", "input": mesh, "output": output, "views": len(cameras),
                   "camera": {"eye": list(camera.eye), "target": list(camera.target), "fov": camera.fov},
                   **figures}, report)


def read_envmap(path: str):
    """An :class:`uvtool.pictures.envmap.EnvMap` from a picture or a ``{face}`` pattern."""
    from ..io.images import read_image
    from ..pictures.envmap import envmap_from_pixels, face_paths

    if "{face}" in path:
        return envmap_from_pixels([read_image(p).pixels() for p in face_paths(path)])
    return envmap_from_pixels(read_image(path).pixels())
