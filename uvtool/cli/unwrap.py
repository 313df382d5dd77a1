"""``uvtool unwrap`` and ``uvtool pack``: UVs by unwrapping, and repacking existing UVs."""

from __future__ import annotations

import dataclasses

import click

from ..unwrapping import METHODS, ChartOptions, PackOptions, UnwrapOptions, repack, unwrap
from . import options as opt
from .progress import StageProgress
from .options import apply_sampler_options, emit_json, input_format, output_format, sampler_options

# Our own flags cover these PackOptions fields.
_SHARED_PACK = {"padding", "resolution", "rotate_charts"}


def _flag(name: str) -> str:
    snake = "".join("_" + c.lower() if c.isupper() else c for c in name)
    return "--" + snake.replace("_", "-")


def xatlas_options(f):
    """One flag per xatlas ChartOptions / PackOptions field, named after it."""
    for cls, group in ((PackOptions, "PackOptions"), (ChartOptions, "ChartOptions")):
        for fld in reversed(dataclasses.fields(cls)):
            if cls is PackOptions and fld.name in _SHARED_PACK:
                continue
            help_ = f"xatlas {group}.{fld.name} (default {fld.default})."
            if fld.type in (bool, "bool"):
                opt = click.option(f"{_flag(fld.name)}/--no-{_flag(fld.name)[2:]}", f"xa_{fld.name}",
                                   default=fld.default, help=help_)
            else:
                kind = int if fld.type in (int, "int") else float
                opt = click.option(_flag(fld.name), f"xa_{fld.name}", type=kind, default=fld.default, help=help_,
                                   show_default=False)
            f = opt(f)
    return f


def packing_options(f):
    f = click.option("--mip-safe", type=click.IntRange(0, 8), help="Keep mip level K free of texels shared by charts.")(f)
    f = click.option("--rotate/--no-rotate", default=True, show_default=True, help="Rotate charts to pack tighter.")(f)
    f = opt.padding(f)
    f = opt.resolution(f)
    return f


@click.command("unwrap")
@click.argument("method", type=click.Choice(METHODS))
@click.argument("mesh", type=click.Path(allow_dash=True))
@opt.output()
@opt.report
@click.option("--angle-limit", type=click.FloatRange(1, 89), default=45.0, show_default=True,
              help="Charts: largest angle between a face normal and its chart's normal while charts grow "
                   "(degrees; redrawn borders and merged small charts may reach 20 more, at most 80).")
@click.option("--respect-seams", is_flag=True, help="Keep existing UV seams and sharp edges as chart borders.")
@click.option("--merge-effort", type=click.FloatRange(0, 100), default=0.5, show_default=True,
              help="Charts: merge neighbours whose union still flattens within L2 1.005, parametrising "
                   "unions of at most this many times the mesh's faces in all (0: none; higher: shorter "
                   "seams for more time).")
@packing_options
@click.option("--timeout", type=float, default=120.0, show_default=True, help="Seconds xatlas may run.")
@opt.uv_set
@opt.quiet
@xatlas_options
@input_format
@output_format
@sampler_options
def command(method, mesh, output, report, angle_limit, respect_seams, merge_effort, resolution, padding, rotate, mip_safe, timeout,
            uv_set, quiet, in_format, out_format, wrap, min_filter, mag_filter, texture, **xa):
    """Unwrap MESH by METHOD and write it with the new UVs to --output.

    \b
    lscm, harmonic, arap, slim
              libigl per chart: our charts grow by normal deviation
              (--angle-limit), every chart is parametrised, checked for flips
              and overlaps, and split again until it passes; then packed.
    xatlas    xatlas in an isolated worker (crashes and hangs become errors);
              every ChartOptions/PackOptions field is a flag below.
    auto      our charts, each by SLIM from an LSCM start (else LSCM, else
              its in-cone projection, else split), falling back to xatlas,
              then to planar charts, until the layout is flip-free,
              overlap-free and inside [0,1]^2; the report says what was
              chosen and why.

    The report is the `uvtool analyze` report of the result plus an `unwrap`
    section (method, choice, timings, charts).

    \b
    Examples:
      uvtool unwrap auto bunny.off -o bunny.glb
      uvtool unwrap lscm face.obj -o face.glb --resolution 2048 --padding 4 --mip-safe 3
      uvtool unwrap xatlas spot.obj -o spot.glb --max-chart-area 0.1 --brute-force --timeout 60
    """
    opt.check_streams(output, report)
    source = opt.read_input(mesh, in_format)
    m = apply_sampler_options(source, wrap, min_filter, mag_filter, texture)
    chart = ChartOptions(**{k: xa[f"xa_{k}"] for k in (f.name for f in dataclasses.fields(ChartOptions))})
    pack = PackOptions(**{k: xa[f"xa_{k}"] for k in (f.name for f in dataclasses.fields(PackOptions))
                          if k not in _SHARED_PACK})
    options = UnwrapOptions(angle_limit=angle_limit, respect_seams=respect_seams, merge_effort=merge_effort,
                            resolution=resolution,
                            padding=padding, rotate=rotate, mip_safe=mip_safe, xatlas_chart=chart, xatlas_pack=pack,
                            timeout=timeout)
    with StageProgress("unwrap", quiet) as progress:
        result = unwrap(m, method, options, uv_set=uv_set, progress=progress)
    opt.warn_stale_textures(source, result.mesh, uv_set)
    out, doc = result.mesh, result.report
    del result  # its analysis (per-face figures, topology) is not needed to write: 300 MB at 5M faces
    written = opt.write_output(out, output, out_format)
    if report is not None or output != "-":
        emit_json({**doc, "input": written[-1]}, report or "-")


@click.command("pack")
@click.argument("mesh", type=click.Path(allow_dash=True))
@opt.output()
@opt.report
@opt.uv_set
@packing_options
@input_format
@output_format
def pack_command(mesh, output, report, uv_set, resolution, padding, rotate, mip_safe, in_format, out_format):
    """Repack the charts of MESH's existing UVs into [0,1]^2: one texel
    density, optional rotation, --padding texels between charts and at the
    border, --mip-safe K for mip level K. Each chart keeps its shape.

    \b
    Examples:
      uvtool pack pizza.obj -o pizza_packed.glb --resolution 2048 --padding 4
      uvtool pack scan.glb -o scan.glb --mip-safe 4
    """
    opt.check_streams(output, report)
    source = opt.read_input(mesh, in_format)
    result = repack(source, uv_set, UnwrapOptions(resolution=resolution, padding=padding, rotate=rotate,
                                                  mip_safe=mip_safe))
    opt.warn_stale_textures(source, result.mesh, uv_set)
    out, doc = result.mesh, result.report
    del result  # its analysis (per-face figures, topology) is not needed to write: 300 MB at 5M faces
    written = opt.write_output(out, output, out_format)
    if report is not None or output != "-":
        emit_json({**doc, "input": written[-1]}, report or "-")
