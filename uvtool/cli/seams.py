"""``uvtool seams``: seam edges of existing UVs, and the vertex split they imply."""

from __future__ import annotations

import click

from ..io import read_mesh, write_mesh
from ..mesh import UVSet
from ..seams import seam_polylines, seam_stats, split_vertices, uv_charts, weld_vertices
from .options import emit_json, input_format, output_format

SEAMS_SCHEMA_VERSION = "1.0"


@click.command("seams")
@click.argument("mesh", type=click.Path(allow_dash=True))
@click.option("-o", "--output", type=click.Path(allow_dash=True), help="Write the mesh split per vertex-UV (V2 = V[vmap]).")
@click.option("--uv-set", type=int, default=0, show_default=True, help="UV set to examine.")
@click.option("--weld", is_flag=True, help="Merge vertices that share position and UV within --tolerance first.")
@click.option("--tolerance", type=float, default=1e-6, show_default=True,
              help="Weld tolerance: UV units, and for positions a fraction of the bounding-box diagonal.")
@click.option("--seams-out", type=click.Path(), help="Write the seam polylines (3D points) as JSON.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON (default: a table).")
@input_format
@output_format
def command(mesh, output, uv_set, weld, tolerance, seams_out, as_json, in_format, out_format):
    """Find the seams of MESH's UVs: edges whose two faces disagree on their UV
    corners. Reports seam edges, charts, seam length in 3D and in UV, and how
    many vertices a per-vertex-UV mesh needs (the split `V2 = V[vmap]`).

    \b
    Examples:
      uvtool seams Duck.glb --json
      uvtool seams spot.obj -o spot_split.obj --seams-out spot_seams.json
      uvtool seams scan.obj --weld --tolerance 1e-5 -o welded.glb
    """
    if tolerance < 0:
        raise click.UsageError("--tolerance must be non-negative")
    m = read_mesh(mesh, format=in_format)
    uv = m.uv(uv_set)
    split = split_vertices(m.F, uv.FUV)
    V2, UV2, F2 = m.V[split.vmap], uv.UV[split.amaps[0]], split.F2
    summary = {"schema_version": SEAMS_SCHEMA_VERSION, "input": mesh, "uv_set": uv_set,
               "faces": int(len(m.F)), "source_vertices": int(len(m.V)), "split_vertices": int(len(V2))}
    if weld:
        keep, F2 = weld_vertices(V2, UV2, F2, tolerance)
        summary["welded_vertices"] = int(len(V2) - len(keep))
        V2, UV2 = V2[keep], UV2[keep]
    charts = uv_charts(V2, F2, UV2, F2)
    summary.update(seam_stats(V2, F2, UV2, F2, charts))
    if seams_out:
        Vw = V2[charts.weld_first]
        lines = [Vw[line].tolist() for line in seam_polylines(charts.seam_edges)]
        emit_json({"schema_version": SEAMS_SCHEMA_VERSION, "input": mesh, "polylines": lines}, seams_out)
        summary["polylines"] = len(lines)
    if output:
        # Per-vertex attributes after the split: every other corner attribute
        # (normals) follows the same vmap only if it is per vertex too, so it is dropped.
        out = m.replace(V=V2, F=F2, uv_sets=(UVSet(UV2, F2),), N=None, FN=None)
        summary["output"] = write_mesh(out, output, format=out_format)[-1]
    if as_json:
        emit_json(summary)
    else:
        width = max(map(len, summary))
        click.echo("".join(f"{k:<{width}}  {v}\n" for k, v in summary.items() if k != "schema_version"), nl=False)
