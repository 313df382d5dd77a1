"""A glTF scene with every feature the lossless writer must keep, and a structural
view of a written file for comparing before and after.

:func:`rich_scene` builds, in code, a GLB with: a node hierarchy with names,
TRS and matrix transforms and extras; a skinned, morphed, two-material strip
(JOINTS_0/WEIGHTS_0, COLOR_0, a POSITION/NORMAL morph target, mesh weights);
a cube mesh instanced by two nodes; an animation with rotation, translation
(STEP) and morph-weight channels; a camera; a KHR_lights_punctual light;
materials with base-colour, metallic-roughness, occlusion and emissive
textures (PNG and JPEG, one image stored twice), KHR_texture_transform and
KHR_materials_emissive_strength.

:func:`structure` reads a file into plain data: the JSON of every object that
is not renumbered, accessor data instead of accessor indices, per-corner
attribute values of every primitive (so a vertex split compares equal), and
images by content hash (without colour-space chunks, which glTF says viewers
must ignore and the writer drops).
"""

from __future__ import annotations

import hashlib
import io
import os

import numpy as np
from PIL import Image as PILImage

from uvtool.io.gltf_read import _Reader, _split_container, _triangles
from uvtool.io.gltf_write import pack_glb
from uvtool.io.images import sniff_mime, strip_colour_profile
from uvtool.mesh import Image as UImage

__all__ = ["rich_scene", "structure", "corner_values"]


class _Bin:
    def __init__(self):
        self.data = bytearray()
        self.views, self.accessors = [], []

    def view(self, raw: bytes, target=None) -> int:
        self.data += b"\x00" * ((-len(self.data)) % 4)
        v = {"buffer": 0, "byteOffset": len(self.data), "byteLength": len(raw)}
        if target:
            v["target"] = target
        self.data += raw
        self.views.append(v)
        return len(self.views) - 1

    def acc(self, a: np.ndarray, ctype: int, type_: str, target=None, minmax=False, normalized=False) -> int:
        a = np.ascontiguousarray(a)
        acc = {"bufferView": self.view(a.tobytes(), target), "componentType": ctype, "count": len(a), "type": type_}
        if normalized:
            acc["normalized"] = True
        if minmax:
            flat = a.reshape(len(a), -1)
            cast = float if a.dtype.kind == "f" else int
            acc["min"] = [cast(x) for x in flat.min(0)]
            acc["max"] = [cast(x) for x in flat.max(0)]
        self.accessors.append(acc)
        return len(self.accessors) - 1


def _png(colour, size=8) -> bytes:
    im = PILImage.new("RGB", (size, size), colour)
    im.putpixel((0, 0), (255, 255, 255))
    buf = io.BytesIO()
    im.save(buf, format="PNG")
    return buf.getvalue()


def _jpeg(colour, size=8) -> bytes:
    buf = io.BytesIO()
    PILImage.new("RGB", (size, size), colour).save(buf, format="JPEG", quality=90)
    return buf.getvalue()


def rich_scene(rows: int = 8, unknown_extension: bool = False) -> bytes:
    """The GLB bytes of the feature scene; ``rows`` quads tall strip.
    ``unknown_extension`` adds a material extension no reader knows."""
    b = _Bin()
    F32, U16, U8 = 5126, 5123, 5121
    ARRAY, ELEMENT = 34962, 34963
    # The strip: a tube of (rows + 1) x (cols + 1) vertices around +y covering 320 degrees
    # (a cylindrical projection about y must cut it), two primitives (lower and upper half).
    cols = 8
    r_, c_ = np.divmod(np.arange((rows + 1) * (cols + 1)), cols + 1)
    theta = np.radians(20.0 + 320.0 * c_ / cols)
    t = (r_ / rows).astype(np.float32)
    P = np.column_stack([0.5 * np.cos(theta), 2.0 * t, 0.5 * np.sin(theta)]).astype(np.float32)
    N = np.column_stack([np.cos(theta), np.zeros_like(theta), np.sin(theta)]).astype(np.float32)
    UV = np.column_stack([c_ / cols, 1.0 - t]).astype(np.float32)
    col = np.column_stack([c_ / cols, t, 1.0 - c_ / cols, np.ones_like(t)]).astype(np.float32)
    joints = np.tile(np.array([0, 1, 0, 0], np.uint8), (len(P), 1))
    joints[t == 0, 1] = 0  # no joint named where its weight is zero
    weights = np.column_stack([1.0 - t, t, np.zeros_like(t), np.zeros_like(t)]).astype(np.float32)
    dP = (N * (0.2 * t * t)[:, None]).astype(np.float32)
    dN = np.column_stack([np.zeros_like(t), -0.1 * t, np.zeros_like(t)]).astype(np.float32)
    at = lambda r, c: r * (cols + 1) + c  # noqa: E731
    quads = [(at(r, c), at(r, c + 1), at(r + 1, c + 1), at(r + 1, c)) for r in range(rows) for c in range(cols)]
    tris = np.array([[a, c, b_] for a, b_, c, d in quads] + [[a, d, c] for a, b_, c, d in quads], np.uint16)
    low = np.concatenate([np.arange(len(quads)), np.arange(len(quads))]) < rows // 2 * cols
    lower, upper = tris[low], tris[~low]
    attrs = {"POSITION": b.acc(P, F32, "VEC3", ARRAY, minmax=True), "NORMAL": b.acc(N, F32, "VEC3", ARRAY),
             "TEXCOORD_0": b.acc(UV, F32, "VEC2", ARRAY), "COLOR_0": b.acc(col, F32, "VEC4", ARRAY),
             "JOINTS_0": b.acc(joints, U8, "VEC4", ARRAY), "WEIGHTS_0": b.acc(weights, F32, "VEC4", ARRAY)}
    target = {"POSITION": b.acc(dP, F32, "VEC3", ARRAY, minmax=True), "NORMAL": b.acc(dN, F32, "VEC3", ARRAY)}
    prims = [{"attributes": dict(attrs), "indices": b.acc(idx.reshape(-1), U16, "SCALAR", ELEMENT, minmax=True),
              "material": m, "targets": [dict(target)], "extras": {"half": m}} for m, idx in ((0, lower), (1, upper))]
    # The cube: 24 vertices (per-face UVs), instanced twice.
    cube_p, cube_uv, cube_f = [], [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            u_ax, v_ax = [(axis + 1) % 3, (axis + 2) % 3]
            base = len(cube_p)
            for du, dv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                p = [0.0, 0.0, 0.0]
                p[axis], p[u_ax], p[v_ax] = sign * 0.25, du * 0.25 * sign, dv * 0.25
                cube_p.append(p)
                cube_uv.append([(du + 1) / 2, (1 - dv) / 2])
            cube_f += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    cube = {"attributes": {"POSITION": b.acc(np.array(cube_p, np.float32), F32, "VEC3", ARRAY, minmax=True),
                           "TEXCOORD_0": b.acc(np.array(cube_uv, np.float32), F32, "VEC2", ARRAY)},
            "indices": b.acc(np.array(cube_f, np.uint16).reshape(-1), U16, "SCALAR", ELEMENT, minmax=True),
            "material": 2}
    # Skin: joints 2 (root joint) and 3 (child at the tube's middle).
    ibm = np.array([np.eye(4), np.linalg.inv(_translation(0.0, 1.0, 0.0))], np.float32)
    ibm_acc = b.acc(ibm.transpose(0, 2, 1).reshape(2, 16), F32, "MAT4")
    # Animation.
    times = np.array([0.0, 1.0, 2.0], np.float32)
    angle = np.array([0.0, 0.6, 0.0])
    rot = np.column_stack([np.zeros(3), np.zeros(3), np.sin(angle / 2), np.cos(angle / 2)]).astype(np.float32)
    trans = np.array([[1.5, 0, 0], [1.5, 0.5, 0], [1.5, 0, 0]], np.float32)
    mw = np.array([0.0, 1.0, 0.0], np.float32)
    t_in = b.acc(times, F32, "SCALAR", minmax=True)
    images_bytes = [_png((200, 40, 40)), _png((40, 200, 40)), _jpeg((90, 90, 220)), _png((200, 40, 40))]
    image_views = [b.view(data) for data in images_bytes]
    doc = {
        "asset": {"version": "2.0", "generator": "uvtool tests (rich_scene)", "extras": {"author": "tests"}},
        "extensionsUsed": ["KHR_lights_punctual", "KHR_texture_transform", "KHR_materials_emissive_strength"],
        "scene": 0,
        "scenes": [{"name": "Scene", "nodes": [0, 1], "extras": {"s": 1}}],
        "nodes": [
            {"name": "Root", "children": [2, 4, 5, 6, 7], "extras": {"tag": "root"}},
            {"name": "Strip", "mesh": 0, "skin": 0},
            {"name": "J0", "children": [3]},
            {"name": "J1", "translation": [0.0, 1.0, 0.0]},
            {"name": "BoxA", "mesh": 1, "translation": [1.5, 0.0, 0.0]},
            {"name": "BoxB", "mesh": 1, "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -1.5, 0.5, 0, 1]},
            {"name": "Camera", "camera": 0, "translation": [0.0, 1.0, 6.0]},
            {"name": "Light", "translation": [2.0, 3.0, 2.0],
             "extensions": {"KHR_lights_punctual": {"light": 0}}},
        ],
        "meshes": [{"name": "Strip", "primitives": prims, "weights": [0.5]},
                   {"name": "Box", "primitives": [cube]}],
        "skins": [{"name": "Bones", "joints": [2, 3], "inverseBindMatrices": ibm_acc, "skeleton": 2}],
        "animations": [{"name": "Bend", "samplers": [
            {"input": t_in, "output": b.acc(rot, F32, "VEC4"), "interpolation": "LINEAR"},
            {"input": t_in, "output": b.acc(trans, F32, "VEC3"), "interpolation": "STEP"},
            {"input": t_in, "output": b.acc(mw, F32, "SCALAR")},
        ], "channels": [
            {"sampler": 0, "target": {"node": 3, "path": "rotation"}},
            {"sampler": 1, "target": {"node": 4, "path": "translation"}},
            {"sampler": 2, "target": {"node": 1, "path": "weights"}},
        ]}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.7, "znear": 0.05, "zfar": 100.0,
                                                             "aspectRatio": 1.5}, "name": "Cam"}],
        "extensions": {"KHR_lights_punctual": {"lights": [{"type": "point", "color": [1.0, 0.9, 0.8],
                                                           "intensity": 20.0, "name": "Bulb"}]}},
        "materials": [
            {"name": "Lower", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0.2,
                                                       "roughnessFactor": 0.7,
                                                       "metallicRoughnessTexture": {"index": 1}},
             "occlusionTexture": {"index": 1, "strength": 0.8},
             "emissiveTexture": {"index": 2, "extensions": {"KHR_texture_transform": {"scale": [2.0, 2.0]}}},
             "emissiveFactor": [0.3, 0.3, 0.3],
             "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 2.0}},
             "extras": {"shader": "lower"}},
            {"name": "Upper", "pbrMetallicRoughness": {"baseColorTexture": {"index": 3}, "metallicFactor": 0.0},
             "doubleSided": True},
            {"name": "BoxMat", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.2, 1.0],
                                                        "metallicFactor": 0.0}},
        ],
        "textures": [{"source": 0, "sampler": 0}, {"source": 1, "sampler": 0}, {"source": 2, "sampler": 1},
                     {"source": 3, "sampler": 0}],
        "samplers": [{"magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497},
                     {"wrapS": 33071, "wrapT": 33071}],
        "images": [{"bufferView": v, "mimeType": "image/jpeg" if i == 2 else "image/png", "name": f"img{i}"}
                   for i, v in enumerate(image_views)],
    }
    if unknown_extension:
        doc["materials"][2]["extensions"] = {"EXT_uvtool_unknown": {"someIndex": 0, "note": "kept as is"}}
        doc["extensionsUsed"].append("EXT_uvtool_unknown")
    doc["accessors"], doc["bufferViews"] = b.accessors, b.views
    data = bytes(b.data) + b"\x00" * ((-len(b.data)) % 4)
    doc["buffers"] = [{"byteLength": len(data)}]
    return pack_glb(doc, data)


def _translation(x, y, z) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def _load(path: str):
    with open(path, "rb") as fh:
        data = fh.read()
    doc, glb = _split_container(data, path)
    return doc, _Reader(doc, glb, path, os.path.dirname(os.path.abspath(path)))


def corner_values(reader: _Reader, prim: dict, name: str, target: int | None = None) -> np.ndarray:
    """(t, 3, width) raw values of attribute ``name`` at every triangle corner."""
    attrs = prim["attributes"] if target is None else prim["targets"][target]
    values = reader.raw(attrs[name])
    n = len(reader.raw(prim["attributes"]["POSITION"]))
    idx = reader.raw(prim["indices"])[:, 0].astype(np.int64) if "indices" in prim else np.arange(n)
    return values[_triangles(idx, prim.get("mode", 4))]


def structure(path: str) -> dict:
    """Plain data describing a glTF file, independent of accessor, view, image,
    texture and sampler numbering and of vertex splits."""
    doc, r = _load(path)

    def data(i):
        a = r.raw(i)
        return (str(a.dtype), a.shape, hashlib.sha256(a.tobytes()).hexdigest())

    def image(i):
        im = doc["images"][i]
        if "bufferView" in im:
            d, o, _ = r.view_bytes(im["bufferView"])
            raw = d[o : o + doc["bufferViews"][im["bufferView"]]["byteLength"]]
        else:
            raw = r._uri_bytes(im["uri"], "image")
        raw = strip_colour_profile(UImage(bytes(raw), sniff_mime(raw) or "")).data
        return {"sha": hashlib.sha256(raw).hexdigest(), "mime": im.get("mimeType") or raw[:4].hex()}

    def resolve(obj):
        if isinstance(obj, dict):
            out = {}
            for k, v in obj.items():
                if k.endswith("Texture") and isinstance(v, dict) and "index" in v:
                    tex = doc["textures"][v["index"]]
                    v = {**{kk: resolve(vv) for kk, vv in v.items() if kk != "index"},
                         "image": image(tex["source"]),
                         "sampler": doc.get("samplers", [{}] * 99)[tex["sampler"]] if "sampler" in tex else None}
                    out[k] = v
                else:
                    out[k] = resolve(v)
            return out
        if isinstance(obj, list):
            return [resolve(x) for x in obj]
        return obj

    meshes = []
    for m in doc.get("meshes", []):
        prims = []
        for p in m["primitives"]:
            corners = {name: corner_values(r, p, name) for name in p["attributes"]}
            targets = [{name: corner_values(r, p, name, t) for name in tt} for t, tt in enumerate(p.get("targets", []))]
            prims.append({"material": p.get("material"), "extras": p.get("extras"), "corners": corners,
                          "targets": targets})
        meshes.append({k: v for k, v in m.items() if k != "primitives"} | {"primitives": prims})
    anims = [{"name": a.get("name"), "channels": a["channels"],
              "samplers": [{"interpolation": s.get("interpolation", "LINEAR"), "input": data(s["input"]),
                            "output": data(s["output"])} for s in a["samplers"]]} for a in doc.get("animations", [])]
    skins = [{k: v for k, v in s.items() if k != "inverseBindMatrices"} | {"ibm": data(s["inverseBindMatrices"])}
             for s in doc.get("skins", [])]
    return {
        "asset_extras": doc["asset"].get("extras"), "scene": doc.get("scene"), "scenes": doc.get("scenes"),
        "nodes": doc.get("nodes"), "cameras": doc.get("cameras"), "extensions": doc.get("extensions"),
        "skins": skins, "animations": anims, "materials": [resolve(m) for m in doc.get("materials", [])],
        "meshes": meshes, "images_stored": [image(i)["sha"] for i in range(len(doc.get("images", [])))],
        "extensionsUsed": sorted(doc.get("extensionsUsed", [])),
    }

