"""``uvtool info``: what a mesh holds, its topology, defects and UV sets."""

from __future__ import annotations

import click

from ..metrics.info import mesh_info
from . import options as opt
from .options import emit_json, input_format


@click.command("info")
@click.argument("mesh", type=click.Path(allow_dash=True))
@input_format
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object (schema: `uvtool schema info`).")
def command(mesh: str, in_format: str | None, as_json: bool):
    """Describe MESH: counts, topology, defects, bounding box and UV sets.

    \b
    Topology is computed on welded positions (exactly equal positions are one
    vertex), so a glTF that splits vertices at UV seams reports the same
    surface as the OBJ it came from.

    \b
    Examples:
      uvtool info spot.obj
      uvtool info Duck.glb --json
      cat bunny.ply | uvtool info - --format ply --json
    """
    m = opt.read_input(mesh, in_format)
    report = mesh_info(m, input_name=mesh)
    if as_json:
        emit_json(report)
    else:
        click.echo(format_table(report), nl=False)


def format_table(info: dict) -> str:
    """The readable (non-JSON) form of :func:`uvtool.info.mesh_info`."""
    m = info["mesh"]
    genus = "n/a (not a manifold, consistently oriented surface)" if m["genus"] is None else str(m["genus"])
    rows = [
        ("input", info["input"]),
        ("stored vertices", m["stored_vertices"]),
        ("vertices (welded)", m["vertices"]),
        ("edges", m["edges"]),
        ("faces", m["faces"]),
        ("components", m["components"]),
        ("Euler characteristic", m["euler_characteristic"]),
        ("genus", genus),
        ("boundary loops", f"{m['boundary_loops']} ({m['boundary_edges']} edges)"),
        ("non-manifold edges", m["non_manifold_edges"]),
        ("non-manifold vertices", m["non_manifold_vertices"]),
        ("orientation conflicts", m["orientation_conflicts"]),
        ("degenerate faces", m["degenerate_faces"]),
        ("duplicate faces", m["duplicate_faces"]),
        ("unreferenced vertices", m["unreferenced_vertices"]),
        ("bounding box", f"{_vec(m['bounding_box']['min'])} .. {_vec(m['bounding_box']['max'])}"),
        ("normals", "yes" if info["normals"] else "no"),
    ]
    for mat in info["materials"]:
        tex = mat["texture"]
        desc = f"{tex['width']}x{tex['height']} {tex['mime_type']}" if tex else "no texture"
        others = [slot for slot in mat["slots"] if slot != "baseColorTexture"]
        rows.append((f"material {mat['name']}", f"{mat['faces']} faces, {desc}" + (
            f" (+ {', '.join(others)})" if others else "")))
    if "gltf" in info:
        g = info["gltf"]
        parts = [f"{g['nodes']} nodes", f"{g['meshes']} meshes ({g['primitives_drawn']} primitives drawn)"]
        parts += [f"{k.replace('_', ' ')} {g[k]}" for k in ("animations", "skins", "morph_targets", "cameras", "lights",
                                                          "images") if g[k]]
        if g["instanced_faces"]:
            parts.append(f"{g['instanced_faces']} instanced faces")
        if g["extensions"]:
            parts.append("extensions " + ", ".join(g["extensions"]))
        rows.append(("glTF document", "; ".join(parts)))
    if not info["uv_sets"]:
        rows.append(("UV sets", "none"))
    for uv in info["uv_sets"]:
        box = uv["bounding_box"]
        inside = "inside [0,1]^2" if uv["inside_unit_square"] else "leaves [0,1]^2"
        rows.append(
            (
                f"UV set {uv['index']}",
                f"{uv['charts']} charts, {uv['seam_edges']} seam edges, "
                f"{_vec(box['min'])} .. {_vec(box['max'])} ({inside})",
            )
        )
    width = max(len(k) for k, _ in rows)
    return "".join(f"{k:<{width}}  {v}\n" for k, v in rows)


def _vec(v) -> str:
    return "(" + ", ".join(f"{x:.6g}" for x in v) + ")"
