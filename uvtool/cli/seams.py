"""``uvtool seams``: seam edges of existing UVs, and the vertex split they imply."""

from __future__ import annotations

import warnings

import click

from ..errors import UVToolWarning
from ..seams import split_seams
from . import options as opt
from .options import emit_json, input_format, output_format


@click.command("seams")
@click.argument("mesh", type=click.Path(allow_dash=True))
@opt.output(required=False)
@opt.uv_set
@click.option("--weld", is_flag=True, help="Merge vertices that share position and UV within --tolerance first.")
@click.option("--tolerance", type=click.FloatRange(0), default=1e-6, show_default=True,
              help="Weld tolerance: UV units, and for positions a fraction of the bounding-box diagonal.")
@click.option("--seams-out", type=click.Path(), help="Write the seam polylines (3D points) as JSON.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON (default: a table).")
@input_format
@output_format
def command(mesh, output, uv_set, weld, tolerance, seams_out, as_json, in_format, out_format):
    """Find the seams of MESH's UVs: edges whose two faces disagree on their UV
    corners. Reports seam edges, charts, seam length in 3D and in UV, and how
    many vertices a per-vertex-UV mesh needs (the split `V2 = V[vmap]`);
    --output writes that split mesh.

    \b
    Examples:
      uvtool seams Duck.glb --json
      uvtool seams spot.obj -o spot_split.obj --seams-out spot_seams.json
      uvtool seams scan.obj --weld --tolerance 1e-5 -o welded.glb
    """
    m = opt.read_input(mesh, in_format)
    result = split_seams(m, uv_set, weld=weld, tolerance=tolerance, input_name=mesh)
    summary = dict(result.report)
    if seams_out:
        lines = result.polylines()
        emit_json({"schema_version": summary["schema_version"], "input": mesh, "polylines": lines}, seams_out)
        summary["polylines"] = len(lines)
    if output:
        if m.N is not None:
            warnings.warn("normals are not written by the seam split (per-vertex UVs only); "
                          "`uvtool convert` keeps them", UVToolWarning, stacklevel=2)
        summary["output"] = opt.write_output(result.mesh, output, out_format)[-1]
    if as_json:
        emit_json(summary)
    else:
        width = max(map(len, summary))
        click.echo("".join(f"{k:<{width}}  {v}\n" for k, v in summary.items() if k != "schema_version"), nl=False)
