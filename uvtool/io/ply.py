"""PLY writer (binary little-endian): positions, normals and one UV set per vertex.

Corner UVs (and normals) are split into vertices as the glTF writer does
(:func:`uvtool.seams.split_vertices`), so every seam becomes duplicated
vertices and each vertex carries one ``s, t`` pair: the per-vertex names
Blender writes and trimesh and meshio read. UVs keep uvtool's bottom-left origin.
"""

from __future__ import annotations

import numpy as np

from ..mesh import Mesh
from ..seams import split_vertices

__all__ = ["format_ply"]


def format_ply(mesh: Mesh, uv_set: int = 0) -> bytes:
    """The PLY bytes of ``mesh`` with UV set ``uv_set`` (if it has UVs).

    Returns
    -------
    bytes
        Header, then ``n`` vertex records (x y z [nx ny nz] [s t], float32)
        and ``m`` faces (uchar 3, three int32 indices).
    """
    attrs, names = [], ["x", "y", "z"]
    uv = mesh.uv_sets[uv_set] if mesh.uv_sets else None
    if mesh.N is not None:
        attrs.append(mesh.FN)
    if uv is not None:
        attrs.append(uv.FUV)
    split = split_vertices(mesh.F, *attrs)
    columns = [mesh.V[split.vmap]]
    k = 0
    if mesh.N is not None:
        columns.append(mesh.N[split.amaps[k]])
        names += ["nx", "ny", "nz"]
        k += 1
    if uv is not None:
        columns.append(uv.UV[split.amaps[k]])
        names += ["s", "t"]
    vertices = np.hstack(columns).astype("<f4")
    faces = np.empty(len(split.F2), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    faces["n"] = 3
    faces["i"] = split.F2
    header = ["ply", "format binary_little_endian 1.0", f"comment uvtool {mesh.name or 'mesh'}",
              f"element vertex {len(vertices)}"]
    header += [f"property float {n}" for n in names]
    header += [f"element face {len(faces)}", "property list uchar int vertex_indices", "end_header", ""]
    return "\n".join(header).encode("ascii") + vertices.tobytes() + faces.tobytes()
