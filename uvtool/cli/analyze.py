"""``uvtool analyze``: the distortion and injectivity report of a UV set, with CI gates."""

from __future__ import annotations

import io

import click
import numpy as np

from ..errors import GateFailed, MeshWriteError
from ..gates import parse_gate
from ..io import atomic_write, read_mesh
from ..metrics import analyze
from ..schemas import load_schema
from .options import emit_json, input_format


@click.command("analyze")
@click.argument("mesh", type=click.Path(allow_dash=True))
@click.option("--uv-set", type=int, default=0, show_default=True, help="UV set to measure.")
@click.option("-o", "--output", default="-", type=click.Path(allow_dash=True), show_default=True,
              help="Report file ('-': stdout).")
@click.option("--per-face", type=click.Path(dir_okay=False), help="Write every per-face quantity to FILE.csv or FILE.npz.")
@click.option("--resolution", type=click.IntRange(1, 16384), default=1024, show_default=True,
              help="Texture size for texel utilization, clashes and density.")
@click.option("--fail-if", "fail_if", multiple=True, metavar="EXPR",
              help="Exit 3 if EXPR holds for the report (repeatable: any one fails).")
@input_format
def command(mesh, uv_set, output, per_face, resolution, fail_if, in_format):
    """Measure the UVs of MESH: stretch, angle and area distortion, flips,
    overlaps, charts, seams, bounds and texel use, as one JSON report.

    The report is written before the gates are checked, so a failing CI job
    still leaves it behind. `uvtool schema report` prints its JSON Schema;
    README.md defines every figure.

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
    m = read_mesh(mesh, format=in_format)
    result = analyze(m, uv_set=uv_set, resolution=resolution, input_name=mesh)
    emit_json(result.report, output)
    if per_face:
        _write_per_face(per_face, result.per_face)
    failed = []
    for gate in gates:
        violated, reasons = gate.evaluate(result.report)
        if violated:
            failed.append(f"{gate.text!r}: " + "; ".join(reasons))
    if failed:
        raise GateFailed("quality gate failed: " + " | ".join(failed))


def _write_per_face(path: str, columns: dict) -> None:
    if path.lower().endswith(".npz"):
        buf = io.BytesIO()
        np.savez_compressed(buf, **columns)
        data = buf.getvalue()
    else:
        names = list(columns)
        table = np.column_stack([np.asarray(columns[n], dtype=np.float64) for n in names])
        buf = io.StringIO()
        buf.write("face," + ",".join(names) + "\n")
        ints = {n for n in names if np.asarray(columns[n]).dtype.kind in "biu"}
        fmt = ["%d"] + ["%d" if n in ints else "%.17g" for n in names]
        np.savetxt(buf, np.column_stack([np.arange(len(table)), table]), fmt=fmt, delimiter=",")
        data = buf.getvalue().encode()
    try:
        atomic_write(path, data)
    except OSError as exc:
        raise MeshWriteError(f"{path}: cannot write ({exc.strerror})") from None
