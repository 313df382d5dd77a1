"""Options shared by several subcommands, and helpers to act on them."""

from __future__ import annotations

import dataclasses
import json

import click

from ..io import READ_FORMATS, WRITE_FORMATS, atomic_write
from ..io.images import read_image
from ..mesh import CLAMP_TO_EDGE, LINEAR, LINEAR_MIPMAP_LINEAR, MIRRORED_REPEAT, NEAREST, REPEAT, Material, Mesh, Sampler

WRAP = {"repeat": REPEAT, "clamp": CLAMP_TO_EDGE, "mirror": MIRRORED_REPEAT}
MIN_FILTER = {
    "nearest": NEAREST,
    "linear": LINEAR,
    "nearest-mipmap-nearest": 9984,
    "linear-mipmap-nearest": 9985,
    "nearest-mipmap-linear": 9986,
    "linear-mipmap-linear": LINEAR_MIPMAP_LINEAR,
}
MAG_FILTER = {"nearest": NEAREST, "linear": LINEAR}

input_format = click.option(
    "--format", "-f", "in_format", type=click.Choice(READ_FORMATS), help="Input format (required when reading stdin '-')."
)
output_format = click.option(
    "--to", "out_format", type=click.Choice(WRITE_FORMATS), help="Output format (required when writing stdout '-')."
)


def _wrap(ctx, param, value):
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
        "--wrap", callback=_wrap, metavar="S[,T]", help="Texture wrap per axis: repeat, clamp or mirror (e.g. clamp,repeat)."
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
