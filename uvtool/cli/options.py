"""The options registry: every option that more than one command takes is
defined here once (name, type, range, default, help), the way rasterio's
``rio/options.py`` does, plus small helpers that act on them."""

from __future__ import annotations

import dataclasses
import json
import sys
import warnings

import click

from ..errors import UVToolWarning
from ..io import READ_FORMATS, WRITE_FORMATS, atomic_write, read_mesh, write_mesh
from ..io.images import read_image
from ..mesh import (CLAMP_TO_EDGE, LINEAR, LINEAR_MIPMAP_LINEAR, LINEAR_MIPMAP_NEAREST, MIRRORED_REPEAT, NEAREST,
                    NEAREST_MIPMAP_LINEAR, NEAREST_MIPMAP_NEAREST, REPEAT, Material, Mesh, Sampler)

WRAP = {"repeat": REPEAT, "clamp": CLAMP_TO_EDGE, "mirror": MIRRORED_REPEAT}
MIN_FILTER = {
    "nearest": NEAREST,
    "linear": LINEAR,
    "nearest-mipmap-nearest": NEAREST_MIPMAP_NEAREST,
    "linear-mipmap-nearest": LINEAR_MIPMAP_NEAREST,
    "nearest-mipmap-linear": NEAREST_MIPMAP_LINEAR,
    "linear-mipmap-linear": LINEAR_MIPMAP_LINEAR,
}
MAG_FILTER = {"nearest": NEAREST, "linear": LINEAR}

def _allow_dirs(ctx, param, value):
    ctx.meta["uvtool.allow_dirs"] = tuple(value)


def input_format(f):
    """``--format`` (of the input) and ``--allow-dir`` (where the files it references may lie)."""
    f = click.option("--allow-dir", "allow_dirs", multiple=True, type=click.Path(file_okay=False, exists=True),
                     callback=_allow_dirs, expose_value=False, is_eager=True, metavar="DIR",
                     help="Also let the input reference files (buffers, images, MTL, textures) in DIR "
                          "(repeatable); by default only its own folder.")(f)
    return click.option("--format", "-f", "in_format", type=click.Choice(READ_FORMATS),
                        help="Input format (required when reading stdin '-').")(f)
output_format = click.option(
    "--to", "out_format", type=click.Choice(WRITE_FORMATS), help="Output format (required when writing stdout '-')."
)


def output(required: bool = True, default: str | None = None):
    """``-o/--output``: where the command's main result goes."""
    return click.option("-o", "--output", required=required, default=default, show_default=default is not None,
                        type=click.Path(allow_dash=True),
                        help="Output file; its extension sets the format ('-': standard output).")


report = click.option("--report", type=click.Path(allow_dash=True),
                      help="Write the JSON report here ('-': standard output; default: standard output "
                           "unless the output itself goes there).")
uv_set = click.option("--uv-set", type=click.IntRange(0, 255), default=0, show_default=True,
                      help="UV set (glTF TEXCOORD_n) to read or write; where a command writes UVs, one past the "
                           "last appends a set.")
resolution = click.option("--resolution", type=click.IntRange(4, 16384), default=1024, show_default=True,
                          help="Texture size in texels that the layout is made for, measured at, or baked to.")
padding = click.option("--padding", type=click.IntRange(0, 256), default=2, show_default=True,
                       help="Texels kept free between charts (or cube faces) and at the border.")
quiet = click.option("--quiet", "-q", is_flag=True, help="No notes or progress on stderr (warnings and errors stay).")


def read_input(path: str, in_format: str | None) -> Mesh:
    """``read_mesh`` with the CLI's flag named where a format is missing."""
    if path == "-" and in_format is None:
        raise click.UsageError(f"reading standard input needs --format ({', '.join(READ_FORMATS)})")
    ctx = click.get_current_context(silent=True)
    allow = ctx.meta.get("uvtool.allow_dirs", ()) if ctx is not None else ()
    return read_mesh(path, format=in_format, allow_dirs=allow)


def write_output(mesh: Mesh, path: str, out_format: str | None) -> list[str]:
    """``write_mesh`` with the CLI's flag named where a format is missing; binary data
    never goes to a terminal."""
    if path == "-":
        if out_format is None:
            raise click.UsageError(f"writing standard output needs --to ({', '.join(WRITE_FORMATS)})")
        if out_format != "obj" and sys.stdout.isatty():
            raise click.UsageError(f"refusing to write binary {out_format.upper()} to a terminal: redirect "
                                   "standard output to a file or a pipe")
    return write_mesh(mesh, path, format=out_format)


def warn_stale_textures(before: Mesh, after: Mesh, uv_set: int) -> None:
    """A warning when new UVs replaced a set that textures kept from the input are
    mapped with: those textures were painted for the old layout."""
    if uv_set >= len(before.uv_sets):
        return
    old = [im for m in before.materials for im in m.images()]
    stale = sorted({m.name for m in after.materials if m.texcoord == uv_set
                    and any(im is o for im in m.images() for o in old)})
    if stale:
        warnings.warn(f"UV set {uv_set} was replaced, but the textures of {', '.join(stale)} are mapped with it and "
                      f"no longer fit; write the new UVs as another set (--uv-set {len(before.uv_sets)}) and move the "
                      f"textures onto them with `uvtool bake --source transfer --from-uv {uv_set} --uv-set "
                      f"{len(before.uv_sets)}`", UVToolWarning, stacklevel=2)


def check_streams(output: str | None, report: str | None) -> None:
    """Two streams never share standard output."""
    if output == "-" and report == "-":
        raise click.UsageError("-o - and --report - would both write to standard output: send one to a file")


def say(message: str, quiet: bool = False) -> None:
    """An informational line on stderr, unless ``--quiet``."""
    if not quiet:
        click.echo(message, err=True)


def with_output(report: dict, output: str) -> dict:
    """``report`` with ``output`` inserted after ``input`` (key order is part of the JSON)."""
    out = {}
    for k, v in report.items():
        out[k] = v
        if k == "input":
            out["output"] = output
    return out


def parse_wrap(ctx, param, value):
    if value is None:
        return None
    parts = value.lower().split(",")
    if len(parts) > 2 or any(p not in WRAP for p in parts):
        raise click.BadParameter("use S or S,T with repeat, clamp or mirror (e.g. repeat,clamp)")
    return (WRAP[parts[0]], WRAP[parts[-1]])


def sampler_options(f):
    """--wrap, --min-filter, --mag-filter, --texture."""
    f = click.option("--texture", type=click.Path(dir_okay=False), help="Image to use as the base-colour texture.")(f)
    f = click.option("--mag-filter", type=click.Choice(list(MAG_FILTER)), help="Texture magnification filter.")(f)
    f = click.option("--min-filter", type=click.Choice(list(MIN_FILTER)), help="Texture minification filter.")(f)
    f = click.option(
        "--wrap", callback=parse_wrap, metavar="S[,T]", help="Texture wrap per axis: repeat, clamp or mirror (e.g. clamp,repeat)."
    )(f)
    return f


def apply_sampler_options(mesh: Mesh, wrap, min_filter, mag_filter, texture) -> Mesh:
    """Attach ``--texture`` and override samplers with ``--wrap``/``--*-filter``."""
    materials = list(mesh.materials)
    if texture:
        image = read_image(texture)
        if materials:
            materials = [dataclasses.replace(m, texture=image, base_color=(1.0, 1.0, 1.0, m.base_color[3])) for m in materials]
        else:
            materials = [Material(name=mesh.name or "material", texture=image)]
    if wrap or min_filter or mag_filter:
        out = []
        for m in materials:
            s = m.sampler
            s = Sampler(
                wrap_s=wrap[0] if wrap else s.wrap_s,
                wrap_t=wrap[1] if wrap else s.wrap_t,
                mag_filter=MAG_FILTER[mag_filter] if mag_filter else s.mag_filter,
                min_filter=MIN_FILTER[min_filter] if min_filter else s.min_filter,
            )
            out.append(dataclasses.replace(m, sampler=s))
        materials = out
    return mesh.replace(materials=tuple(materials))


def emit_json(obj: dict, path: str | None = "-") -> None:
    """Strict JSON (no NaN literals) to stdout, or atomically to ``path``."""
    text = json.dumps(obj, indent=2, allow_nan=False) + "\n"
    if path in (None, "-"):
        click.echo(text, nl=False)
    else:
        atomic_write(path, text.encode())
