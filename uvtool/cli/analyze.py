"""``uvtool analyze``: the distortion and injectivity report of a UV set, with CI gates."""

from __future__ import annotations

import click

from ..errors import GateFailed, MeshWriteError
from ..io import atomic_write
from ..metrics.gates import failed_gates, parse_gate
from ..metrics.per_face import encode_per_face
from ..schemas import load_schema
from . import options as opt
from .options import emit_json, input_format


@click.command("analyze")
@click.argument("mesh", type=click.Path(allow_dash=True))
@opt.uv_set
@opt.output(required=False, default="-")
@click.option("--per-face", type=click.Path(dir_okay=False), help="Write every per-face quantity to FILE.csv or FILE.npz.")
@opt.resolution
@click.option("--fail-if", "fail_if", multiple=True, metavar="EXPR",
              help="Exit 3 if EXPR holds for the report (repeatable: any one fails).")
@input_format
def command(mesh, uv_set, output, per_face, resolution, fail_if, in_format):
    """Measure the UVs of MESH: stretch, angle and area distortion, flips,
    overlaps, charts, seams, bounds and texel use, as one JSON report
    (to --output, standard output by default).

    The report is written before the gates are checked, so a failing CI job
    still leaves it behind. `uvtool schema report` prints its JSON Schema;
    docs/reference.md defines every figure.

    \b
    Examples:
      uvtool analyze spot.obj
      uvtool analyze out.glb -o report.json --per-face faces.csv --resolution 2048
      uvtool analyze out.glb -o r.json \\
          --fail-if "distortion.stretch_l2 > 1.1 or injectivity.flipped_faces > 0"
    """
    gates = [parse_gate(text) for text in fail_if]
    for gate in gates:  # typos fail before any work
        gate.check_keys(load_schema("report"))
    if per_face and not per_face.lower().endswith((".csv", ".npz")):
        raise click.BadParameter("use a .csv or .npz file", param_hint="--per-face")
    from ..metrics import analyze  # numba kernels: loaded when the command runs, not when a batch parses it

    result = analyze(opt.read_input(mesh, in_format), uv_set=uv_set, resolution=resolution, input_name=mesh)
    emit_json(result.report, output)
    if per_face:
        try:
            atomic_write(per_face, encode_per_face(result.per_face, per_face.lower()[-3:]))
        except OSError as exc:
            raise MeshWriteError(f"{per_face}: cannot write ({exc.strerror})") from None
    failed = failed_gates(gates, result.report)
    if failed:
        raise GateFailed("quality gate failed: " + " | ".join(failed))
