"""Lossless glTF writing: the document a mesh was read from, edited instead of rebuilt.

What a command changed is written into the primitives and materials it came
from: UV sets (``TEXCOORD_n``), normals, and the texture slots a bake filled
(any slot; TANGENT for a new normal map: see :mod:`.gltf_materials`). Everything
else is copied: nodes and their transforms, animations, skins, morph targets,
cameras, lights, extras, other materials and texture slots, extensions.

A primitive whose new corner attributes fit its vertices keeps every accessor
and gains or swaps only the ones that changed. One that needs a vertex split
(a UV seam through a shared vertex) is rewritten as a triangle list whose
every vertex attribute, including JOINTS/WEIGHTS, COLOR and morph target
deltas, is gathered through the split: output vertex ``j`` is source vertex
``vmap[j]``. Faces keep their order and corners.

A mesh drawn by several nodes stays one mesh (instancing is kept) with the UVs
of its first instance; a warning says so when the other instances' UVs differ.
"""

from __future__ import annotations

import copy
import warnings

import numpy as np

from ..errors import UVToolWarning
from ..geometry import bounds, unit
from ..mesh import Image, Mesh
from ..seams import split_vertices
from .gltf_source import GltfSource, Primitive
from .gltf_materials import MaterialEdits
from .gltf_refs import compact, extensions_in, pack, unknown_extensions

__all__ = ["edit_gltf", "same_geometry", "flattening_losses"]

_PRIMITIVE_SAFE = frozenset({"KHR_materials_variants"})  # primitive extensions that name no vertex data
_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963
_CODES = {np.dtype(np.int8): 5120, np.dtype(np.uint8): 5121, np.dtype(np.int16): 5122, np.dtype(np.uint16): 5123,
          np.dtype(np.uint32): 5125, np.dtype(np.float32): 5126}
_TYPES = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4", 9: "MAT3", 16: "MAT4"}


def same_geometry(mesh: Mesh, src: GltfSource) -> bool:
    """Whether ``mesh`` has the vertices and faces ``src`` was read as (so its
    faces and vertices still map onto the document's primitives)."""
    read = src.mesh
    return (mesh.V.shape == read.V.shape and mesh.F.shape == read.F.shape and np.array_equal(mesh.F, read.F)
            and np.array_equal(mesh.V, read.V))


def flattening_losses(src: GltfSource) -> list[str]:
    """What writing ``src``'s mesh as one flattened mesh leaves out, for a warning."""
    doc = src.doc
    lost = []
    if len(doc.get("nodes", [])) > 1:
        lost.append(f"{len(doc['nodes'])} nodes (the hierarchy and instancing)")
    for key, what in (("animations", "animation"), ("skins", "skin"), ("cameras", "camera")):
        if doc.get(key):
            lost.append(f"{len(doc[key])} {what}(s)")
    if any(p.get("targets") for m in doc.get("meshes", []) for p in m.get("primitives", [])):
        lost.append("morph targets")
    slots = ("metallicRoughnessTexture", "occlusionTexture", "emissiveTexture")
    found = sorted({s for m in doc.get("materials", []) for s in slots if s in m or s in m.get("pbrMetallicRoughness", {})})
    if found:
        lost.append("texture slots " + ", ".join(found))
    exts = sorted(extensions_in(doc) - {"KHR_texture_transform", "KHR_texture_basisu"})
    if exts:
        lost.append("extensions " + ", ".join(exts))
    return lost


def edit_gltf(mesh: Mesh, image_uri=None) -> tuple[dict, bytes, list[tuple[str, Image]]]:
    """The document ``mesh.document`` with ``mesh``'s changes written in.

    Parameters
    ----------
    mesh : Mesh
        Read from glTF, with the vertices and faces it was read with
        (:func:`same_geometry`).
    image_uri : callable or None
        ``image_uri(index, Image) -> str`` names each image written beside a
        ``.gltf``; None stores images in the binary buffer (GLB).

    Returns
    -------
    doc, binary, images
        As :func:`uvtool.io.gltf_write.build_gltf`.
    """
    return _Editor(mesh).run(image_uri)


class _Editor(MaterialEdits):
    def __init__(self, mesh: Mesh):
        self.mesh, self.src = mesh, mesh.document
        self.read: Mesh = self.src.mesh
        self.doc = copy.deepcopy(self.src.doc)
        self.reader = self.src.reader
        self.payloads = [self._view_bytes(i) for i in range(len(self.doc.get("bufferViews", [])))]
        self.new_images: dict[int, bytes] = {}
        self.new_normal_maps: set[int] = set()
        self.extensions: set[str] = set()

    def _view_bytes(self, i: int) -> memoryview:
        data, off, _ = self.reader.view_bytes(i)
        return memoryview(data)[off : off + self.doc["bufferViews"][i]["byteLength"]]  # not copied (94 MB at 5M)

    # -- buffers ----------------------------------------------------------------
    def view(self, data: bytes | memoryview, target: int | None = None, stride: int | None = None) -> int:
        view: dict = {"buffer": 0, "byteLength": len(data)}
        if stride:
            view["byteStride"] = stride
        if target is not None:
            view["target"] = target
        self.doc.setdefault("bufferViews", []).append(view)
        self.payloads.append(data)
        return len(self.payloads) - 1

    def accessor(self, values: np.ndarray, like: dict | None = None, target: int = _ARRAY_BUFFER,
                 minmax: bool = False) -> int:
        """A new accessor holding ``values`` (count, width) in their own dtype; ``like``
        (a source accessor) lends normalized, name and extras, and min/max if it had them."""
        values = np.ascontiguousarray(values)
        width = values.shape[1]
        stride, stored = None, values
        if target == _ARRAY_BUFFER and values.dtype.itemsize * width % 4:
            stride = -(-values.dtype.itemsize * width // 4) * 4  # vertex attributes are 4-byte aligned
            stored = np.zeros((len(values), stride), np.uint8)
            stored[:, : values.dtype.itemsize * width] = values.view(np.uint8).reshape(len(values), -1)
        data = memoryview(stored).cast("B") if stored.size else b""  # the array's own bytes, not a copy of them
        acc = {"bufferView": self.view(data, target, stride), "componentType": _CODES[values.dtype],
               "count": int(len(values)), "type": _TYPES[width]}
        for key in ("normalized", "name", "extras"):
            if like and key in like:
                acc[key] = like[key]
        if (minmax or (like and "min" in like)) and len(values):
            lo, hi = bounds(values)
            cast = float if values.dtype.kind == "f" else int
            acc["min"], acc["max"] = [cast(x) for x in lo], [cast(x) for x in hi]
        self.doc.setdefault("accessors", []).append(acc)
        return len(self.doc["accessors"]) - 1

    def gathered(self, index: int, vmap: np.ndarray) -> int:
        """A copy of source accessor ``index`` with element ``j`` = element ``vmap[j]``."""
        like = self.src.doc["accessors"][index]
        if like.get("extensions"):
            warnings.warn(f"accessor {index}: {', '.join(sorted(like['extensions']))} dropped (its elements were "
                          "re-ordered by a vertex split)", UVToolWarning, stacklevel=6)
        return self.accessor(self.reader.raw(index)[vmap], like=like)

    # -- the run ----------------------------------------------------------------
    def run(self, image_uri):
        mats = self.plan_materials()
        groups: dict[tuple[int, int], list[Primitive]] = {}
        for rec in self.src.primitives:
            groups.setdefault((rec.mesh, rec.primitive), []).append(rec)
        changed = self.changed_uv_sets()
        normals = not _same_normals(self.mesh, self.read)
        for (m, p), recs in groups.items():
            prim = self.doc["meshes"][m]["primitives"][p]
            if mats.get((m, p)) is not None:
                prim["material"] = mats[(m, p)]
            self.primitive(prim, recs, changed, normals)
        for k in range(len(self.mesh.uv_sets), len(self.read.uv_sets)):
            for prim in (self.doc["meshes"][r.mesh]["primitives"][r.primitive] for r in self.src.primitives):
                prim["attributes"].pop(f"TEXCOORD_{k}", None)
        external = self.place_images(image_uri)
        renumber = not unknown_extensions(self.doc)
        payloads = compact(self.doc, self.payloads, renumber)
        buffers = self.src.doc.get("buffers") or [{}]
        binary = pack(self.doc, payloads, buffers[0])
        self.finish_extensions()
        return self.doc, binary, external

    def changed_uv_sets(self) -> list[int]:
        out = []
        for k, uvs in enumerate(self.mesh.uv_sets):
            if k >= len(self.read.uv_sets):
                out.append(k)
                continue
            old = self.read.uv_sets[k]
            if uvs is not old and not (np.array_equal(uvs.FUV, old.FUV) and np.array_equal(uvs.UV, old.UV)):
                out.append(k)
        return out

    # -- primitives -------------------------------------------------------------
    def primitive(self, prim: dict, recs: list[Primitive], changed: list[int], normals: bool) -> None:
        rec, mesh = recs[0], self.mesh
        attrs = prim["attributes"]
        write = set(changed)
        if write:
            write |= {k for k in range(max(write)) if f"TEXCOORD_{k}" not in attrs}
        material = self.doc["materials"][prim["material"]] if "material" in prim else {}
        nt = material.get("normalTexture")
        normal_set = nt.get("texCoord", 0) if isinstance(nt, dict) else None
        new_normal_map = prim.get("material") in self.new_normal_maps
        tangents = normal_set is not None and normal_set < len(mesh.uv_sets) and (
            new_normal_map or ("TANGENT" in attrs and (normal_set in write or normals)))
        write_normals = mesh.N is not None and (normals or (tangents and "NORMAL" not in attrs))
        if not write and not tangents and not write_normals:
            return
        sl = slice(rec.face0, rec.face1)

        def corners(a: np.ndarray) -> np.ndarray:
            a = a[sl]
            return a[:, ::-1] if rec.flipped else a

        Fl = corners(mesh.F)
        if rec.vertex0:
            Fl = Fl - rec.vertex0  # else the mesh's own faces, not a copy (126 MB at 5M)
        keys, names = [], []
        for k in sorted(write):
            keys.append(corners(mesh.uv_sets[k].FUV))
            names.append(("uv", k))
        lin = rec.world[:3, :3]
        N_local = FN = None
        if write_normals or tangents:
            from ..texture.tangents import mikktspace, vertex_normals  # numba: imported only when needed
            if mesh.N is not None and (write_normals or "NORMAL" not in attrs):
                N_local, FN = unit(mesh.N @ lin), corners(mesh.FN)
            elif "NORMAL" in attrs:
                N_local, FN = unit(self.reader.accessor(attrs["NORMAL"])[:, :3]), Fl
            else:
                P = self.reader.accessor(attrs["POSITION"])[:, :3]
                N_local, FN = vertex_normals(P, Fl), Fl
            if write_normals or "NORMAL" not in attrs:
                keys.append(FN)
                names.append(("normal", None))
        if tangents:
            P = self.reader.accessor(attrs["POSITION"])[:, :3]
            uvs = mesh.uv_sets[normal_set]
            T, FT = mikktspace(P, Fl, N_local, FN, uvs.UV, corners(uvs.FUV))
            keys.append(FT)
            names.append(("tangent", None))
        split = split_vertices(Fl, *keys)
        n = rec.vertices
        in_place = bool(np.all(np.diff(split.vmap) > 0))  # vmap is sorted: no vertex was split
        vmap = split.vmap
        new: dict[str, np.ndarray] = {}
        for (kind, k), amap in zip(names, split.amaps):
            if kind == "uv":
                uv = mesh.uv_sets[k].UV[amap]
                new[f"TEXCOORD_{k}"] = np.column_stack([uv[:, 0], 1.0 - uv[:, 1]]).astype(np.float32)
            elif kind == "normal":
                new["NORMAL"] = _unit32(N_local[amap])
            else:
                t = T[amap].astype(np.float32)
                t[:, :3] /= np.maximum(np.linalg.norm(t[:, :3], axis=1, keepdims=True), 1e-30)
                new["TANGENT"] = t
        if in_place:  # one value per source vertex: keep every accessor, add or swap the new ones
            for name, values in new.items():
                full = np.zeros((n, values.shape[1]), np.float32)
                if name == "NORMAL":
                    full[:] = (0.0, 0.0, 1.0)
                elif name == "TANGENT":
                    full[:] = (1.0, 0.0, 0.0, 1.0)
                full[vmap] = values
                attrs[name] = self.accessor(full)
        else:
            for name in list(attrs):
                if name not in new:
                    attrs[name] = self.gathered(attrs[name], vmap)
            for name, values in new.items():
                attrs[name] = self.accessor(values)
            for target in prim.get("targets", []):
                for name in list(target):
                    target[name] = self.gathered(target[name], vmap)
            faces = split.F2.astype(np.uint16 if len(vmap) < 65535 else np.uint32)
            prim["indices"] = self.accessor(faces.reshape(-1, 1), target=_ELEMENT_ARRAY_BUFFER, minmax=True)
            prim["mode"] = 4
            ext = prim.get("extensions", {})
            dropped = sorted(e for e in ext if e not in _PRIMITIVE_SAFE)  # they may describe the old vertices
            for name in dropped:
                del ext[name]
            if dropped:
                warnings.warn(f"primitive {rec.primitive} of mesh {rec.mesh}: {', '.join(dropped)} dropped (its "
                              "vertices were split, and the extension may describe the old ones)", UVToolWarning,
                              stacklevel=5)
            if not ext:
                prim.pop("extensions", None)
        if len(recs) > 1 and changed:
            self._check_instances(recs, changed)

    def _check_instances(self, recs: list[Primitive], changed: list[int]) -> None:
        first = recs[0]
        mesh = self.mesh

        def corner_uvs(rec: Primitive, k: int) -> np.ndarray:
            a = mesh.uv_sets[k].FUV[rec.face0 : rec.face1]
            return mesh.uv_sets[k].UV[a[:, ::-1] if rec.flipped else a]

        for k in changed:
            ref = corner_uvs(first, k)
            differ = [r for r in recs[1:] if not np.allclose(corner_uvs(r, k), ref, atol=1e-6)]
            if differ:
                name = self.src.doc["meshes"][first.mesh].get("name") or f"mesh {first.mesh}"
                warnings.warn(f"{name} is drawn by {len(recs)} nodes and stays one mesh: it keeps the UV set {k} of "
                              f"its first instance (node {first.node}); {len(differ)} other instance(s) had different "
                              "UVs", UVToolWarning, stacklevel=5)
                return

    def finish_extensions(self) -> None:
        used = extensions_in(self.doc) | self.extensions
        if used:
            self.doc["extensionsUsed"] = sorted(used)
        else:
            self.doc.pop("extensionsUsed", None)
        required = [e for e in self.src.doc.get("extensionsRequired", []) if e in used]
        if required:
            self.doc["extensionsRequired"] = required
        else:
            self.doc.pop("extensionsRequired", None)


def _same_normals(mesh: Mesh, read: Mesh) -> bool:
    """True unless the command gave the mesh normals other than the ones read."""
    if mesh.N is None:
        return True
    if read.N is None:
        return False
    return mesh.N.shape == read.N.shape and np.array_equal(mesh.N, read.N) and np.array_equal(mesh.FN, read.FN)


def _unit32(N: np.ndarray) -> np.ndarray:
    out = unit(N).astype(np.float32)
    bad = ~(np.linalg.norm(out, axis=1) > 0.5)
    out[bad] = (0.0, 0.0, 1.0)
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    return out

