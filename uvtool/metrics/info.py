"""A description of a mesh and its UV sets, as a JSON-ready dict (``uvtool info``).

The fields are documented in README.md ("uvtool info") and in the shipped
JSON Schema ``uvtool/schemas/info.schema.json``.
"""

from __future__ import annotations

import dataclasses
import io

import numpy as np

from ..geometry import bounds, used_uv_bounds
from ..mesh import TEXTURE_SLOTS, Image, Mesh
from ..seams import uv_charts
from ..connectivity import Topology, topology

__all__ = ["INFO_SCHEMA_VERSION", "mesh_info"]

INFO_SCHEMA_VERSION = "1.0"


def mesh_info(mesh: Mesh, input_name: str | None = None, topo: Topology | None = None) -> dict:
    """Describe ``mesh``: counts, topology, defects, bounding box, materials, UV sets.

    Parameters
    ----------
    mesh : Mesh
    input_name : str, optional
        What to report as ``input`` (default: the mesh's source path).
    topo : Topology, optional
        The mesh's topology, if already built.

    Returns
    -------
    dict
        Strict-JSON-serialisable (no NaN), with ``schema_version``.
    """
    topo = topo or topology(mesh)
    counts = dataclasses.asdict(topo.counts)
    lo, hi = bounds(mesh.V)
    out = {
        "schema_version": INFO_SCHEMA_VERSION,
        "input": input_name or mesh.source or mesh.name,
        "mesh": {
            "stored_vertices": int(len(mesh.V)),
            **counts,
            "bounding_box": {"min": lo.tolist(), "max": hi.tolist(), "size": (hi - lo).tolist()},
        },
        "normals": mesh.N is not None,
        "materials": [
            {
                "name": m.name,
                "faces": int(np.count_nonzero(mesh.face_materials == i)),
                "base_color": [float(c) for c in m.base_color],
                "texture": _image_info(m.texture),
                "texcoord": int(m.texcoord),
                "slots": [slot.key for slot in TEXTURE_SLOTS if getattr(m, slot.field) is not None],
            }
            for i, m in enumerate(mesh.materials)
        ],
        "uv_sets": [],
    }
    if mesh.document is not None:
        out["gltf"] = _document_info(mesh)
    for k, uvs in enumerate(mesh.uv_sets):
        charts = uv_charts(topo, uvs)
        ulo, uhi, inside = used_uv_bounds(uvs.UV, uvs.FUV)
        out["uv_sets"].append(
            {
                "index": k,
                "coordinates": int(len(uvs.UV)),
                "charts": charts.count,
                "seam_edges": int(len(charts.seam_edges)),
                "nonfinite_faces": int(np.count_nonzero(~uvs.finite_faces())),
                "bounding_box": {"min": ulo.tolist(), "max": uhi.tolist()},
                "inside_unit_square": inside,
            }
        )
    return out


def _image_info(image: Image | None) -> dict | None:
    if image is None:
        return None
    from PIL import Image as PILImage

    with PILImage.open(io.BytesIO(image.data)) as im:
        w, h = im.size
    return {"name": image.name, "mime_type": image.mime_type, "width": w, "height": h, "source": image.source}


def _document_info(mesh: Mesh) -> dict:
    """What the glTF holds besides the flattened mesh (all of it is kept when writing glTF)."""
    from ..io.gltf_refs import extensions_in

    src = mesh.document
    doc = src.doc
    lights = doc.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])
    return {
        "nodes": len(doc.get("nodes", [])),
        "meshes": len(doc.get("meshes", [])),
        "primitives_drawn": len(src.primitives),
        "instanced_faces": int(src.repeated_faces(len(mesh.F)).sum()),
        "animations": len(doc.get("animations", [])),
        "skins": len(doc.get("skins", [])),
        "morph_targets": sum(len(p.get("targets", [])) for m in doc.get("meshes", []) for p in m.get("primitives", [])),
        "cameras": len(doc.get("cameras", [])),
        "lights": len(lights) if isinstance(lights, list) else 0,
        "images": len(doc.get("images", [])),
        "extensions": sorted(extensions_in(doc)),
    }
