"""glTF 2.0 writer: builds the JSON document, the binary buffer and the images.

Vertices are split per distinct corner ``(position, UV_0..k, normal)`` with
:func:`uvtool.seams.split_vertices`, so each UV seam becomes duplicated
vertices (``V2 = V[vmap]``). Faces are grouped into one primitive per
material; all primitives share the vertex accessors. UVs are written with
glTF's top-left origin (``v_gltf = 1 - v``).

When a material has a normal map, NORMAL (the mesh's, or angle-weighted
vertex normals) and TANGENT (MikkTSpace, :mod:`uvtool.tangents`, on that
material's UV set) are written, and vertices are split by tangent frame too.
An image carrying KTX2 bytes is written twice: the KTX2 under
KHR_texture_basisu and the PNG/JPEG as the fallback ``source``.
"""

from __future__ import annotations

import json
import struct

import numpy as np

from .._version import __version__
from ..errors import MeshDataError
from ..mesh import TEXTURE_SLOTS, Image, Material, Mesh
from ..seams import split_vertices
from ..geometry import bounds, lengths, unit
from ..geometry import cross_normals
from ..files import nbytes, pieces
from .images import strip_colour_profile

__all__ = ["build_gltf", "pack_glb", "glb_parts"]

_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963
_FLOAT, _USHORT, _UINT = 5126, 5123, 5125


class _Buffer:
    """Accumulates 4-byte-aligned buffer views and their accessors."""

    def __init__(self):
        self.chunks: list[bytes] = []
        self.length = 0
        self.views: list[dict] = []
        self.accessors: list[dict] = []

    def view(self, data, target: int | None = None) -> int:
        """A view of ``data`` (bytes, or a buffer such as an array's memoryview: kept as it is
        until :meth:`data` joins the chunks, not copied first)."""
        pad = (-self.length) % 4
        if pad:
            self.chunks.append(b"\x00" * pad)
            self.length += pad
        size = memoryview(data).nbytes
        view = {"buffer": 0, "byteOffset": self.length, "byteLength": size}
        if target is not None:
            view["target"] = target
        self.chunks.append(data)
        self.length += size
        self.views.append(view)
        return len(self.views) - 1

    def accessor(self, arr: np.ndarray, component: int, type_: str, target: int, minmax: bool = False) -> int:
        # The array's own bytes (a copy of each by tobytes() held 377 MB more while a
        # 15.7M-vertex GLB was joined).
        view = self.view(memoryview(np.ascontiguousarray(arr)).cast("B"), target)
        acc = {"bufferView": view, "componentType": component, "count": int(arr.shape[0]), "type": type_}
        if minmax:
            lo, hi = bounds(arr)
            acc["min"] = [float(x) for x in lo]
            acc["max"] = [float(x) for x in hi]
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def data(self) -> list:
        """The buffer as its pieces, padding included (written one after another, never
        joined: a joined copy held 377 MB beside the arrays for a 15.7M-vertex GLB)."""
        return [*self.chunks, b"\x00" * ((-self.length) % 4)]


def build_gltf(mesh: Mesh, image_uri=None) -> tuple[dict, bytes, list[tuple[str, Image]]]:
    """Build a glTF document for ``mesh``.

    Parameters
    ----------
    mesh : Mesh
    image_uri : callable or None
        ``image_uri(index, Image) -> str`` gives the URI of each image written
        beside a ``.gltf``; None embeds images in the binary buffer (GLB).

    Returns
    -------
    doc : dict
        The JSON document; ``buffers[0]`` has no ``uri`` (set it for ``.gltf``).
    binary : list
        The buffer, padded to 4 bytes, as its pieces (bytes-like; :func:`uvtool.files.nbytes`).
    images : list of (uri, Image)
        External images to write (empty for GLB).
    """
    buf = _Buffer()
    materials = list(mesh.materials) or [Material(name="default")]
    fm = mesh.face_materials
    used = np.unique(fm)
    N, FN = mesh.N, mesh.FN
    tangent_set = _normal_mapped_uv_set(mesh, materials, used)
    if tangent_set is not None:
        from ..texture.tangents import mikktspace, vertex_normals  # numba: only a normal-mapped mesh needs it
    if tangent_set is not None and N is None:
        N, FN = vertex_normals(mesh.V, mesh.F), mesh.F
    attr_faces = [s.FUV for s in mesh.uv_sets]
    if N is not None:
        attr_faces.append(FN)
    if tangent_set is not None:
        uvt = mesh.uv_sets[tangent_set]
        T, FT = mikktspace(mesh.V, mesh.F, unit(N), FN, uvt.UV, uvt.FUV)
        attr_faces.append(FT)
    split = split_vertices(mesh.F, *attr_faces)
    V2 = mesh.V[split.vmap].astype(np.float32)
    attributes = {"POSITION": buf.accessor(V2, _FLOAT, "VEC3", _ARRAY_BUFFER, minmax=True)}
    if N is not None:
        N2 = _unit_normals(N[split.amaps[len(mesh.uv_sets)]], mesh.V, mesh.F, split)
        attributes["NORMAL"] = buf.accessor(N2, _FLOAT, "VEC3", _ARRAY_BUFFER)
    if tangent_set is not None:
        T2 = T[split.amaps[-1]].astype(np.float32)
        T2[:, :3] /= np.linalg.norm(T2[:, :3], axis=1, keepdims=True)
        attributes["TANGENT"] = buf.accessor(T2, _FLOAT, "VEC4", _ARRAY_BUFFER)
    for k, uvs in enumerate(mesh.uv_sets):
        amap = split.amaps[k]
        uv_gl = np.empty((len(amap), 2), dtype=np.float32)  # a column at a time: no (n, 2) float64 gather
        uv_gl[:, 0] = uvs.UV[amap, 0]
        uv_gl[:, 1] = 1.0 - uvs.UV[amap, 1]
        attributes[f"TEXCOORD_{k}"] = buf.accessor(uv_gl, _FLOAT, "VEC2", _ARRAY_BUFFER)

    index_type = np.uint16 if len(V2) < 65535 else np.uint32
    doc: dict = {"asset": {"version": "2.0", "generator": f"uvtool {__version__}"}}
    gl_materials, textures, samplers, images, external = [], [], [], [], []
    sampler_ids: dict = {}
    image_ids: dict = {}
    primitives = []
    extensions: set[str] = set()

    def add_image(image: Image) -> int:
        named = {"name": image.name} if image.name else {}
        if image_uri is None:
            images.append({"bufferView": buf.view(image.data), "mimeType": image.mime_type, **named})
        else:
            uri = image_uri(len(images), image)
            images.append({"uri": uri, "mimeType": image.mime_type, **named})
            external.append((uri, image))
        return len(images) - 1

    def texture_info(mat: Material, image: Image) -> dict:
        key = id(image)
        if key not in image_ids:
            image = strip_colour_profile(image)
            png = add_image(image)
            ktx = None
            if image.ktx2 is not None:
                ktx = add_image(Image(image.ktx2, "image/ktx2", image.name))
                extensions.add("KHR_texture_basisu")
            image_ids[key] = (png, ktx)
        png, ktx = image_ids[key]
        s = mat.sampler
        skey = (s.wrap_s, s.wrap_t, s.mag_filter, s.min_filter)
        if skey not in sampler_ids:
            sampler_ids[skey] = len(samplers)
            sd = {"wrapS": s.wrap_s, "wrapT": s.wrap_t}
            if s.mag_filter is not None:
                sd["magFilter"] = s.mag_filter
            if s.min_filter is not None:
                sd["minFilter"] = s.min_filter
            samplers.append(sd)
        tex = {"sampler": sampler_ids[skey], "source": png}
        if ktx is not None:
            tex["extensions"] = {"KHR_texture_basisu": {"source": ktx}}
        textures.append(tex)
        info: dict = {"index": len(textures) - 1}
        texcoord = min(mat.texcoord, len(mesh.uv_sets) - 1)
        if texcoord:
            info["texCoord"] = texcoord
        if mat.transform is not None:
            t = mat.transform
            info["extensions"] = {
                "KHR_texture_transform": {
                    "offset": [float(t.offset[0]), float(t.offset[1])],
                    "rotation": float(t.rotation),
                    "scale": [float(t.scale[0]), float(t.scale[1])],
                }
            }
            extensions.add("KHR_texture_transform")
        return info

    for mat_index in used:
        mat = materials[mat_index]
        faces = split.F2[fm == mat_index].astype(index_type)
        idx = buf.accessor(faces.reshape(-1, 1), _USHORT if index_type is np.uint16 else _UINT, "SCALAR",
                           _ELEMENT_ARRAY_BUFFER)
        acc = buf.accessors[idx]
        acc["min"], acc["max"] = [int(faces.min())], [int(faces.max())]
        primitives.append({"attributes": dict(attributes), "indices": idx, "material": len(gl_materials), "mode": 4})
        pbr: dict = {
            "baseColorFactor": [float(c) for c in mat.base_color],
            "metallicFactor": float(mat.metallic),
            "roughnessFactor": float(mat.roughness),
        }
        gm = {"name": mat.name, "pbrMetallicRoughness": pbr}
        for slot in TEXTURE_SLOTS:
            image = getattr(mat, slot.field)
            if image is not None and mesh.uv_sets:
                (pbr if slot.in_pbr else gm)[slot.key] = texture_info(mat, image)
        if "normalTexture" in gm and mat.normal_scale != 1.0:
            gm["normalTexture"]["scale"] = float(mat.normal_scale)
        if "occlusionTexture" in gm and mat.occlusion_strength != 1.0:
            gm["occlusionTexture"]["strength"] = float(mat.occlusion_strength)
        if any(mat.emissive):
            gm["emissiveFactor"] = [float(c) for c in mat.emissive]
        if mat.base_color[3] < 1.0:
            gm["alphaMode"] = "BLEND"
        gl_materials.append(gm)

    doc["scene"] = 0
    doc["scenes"] = [{"nodes": [0]}]
    doc["nodes"] = [{"mesh": 0, "name": mesh.name or "mesh"}]
    doc["meshes"] = [{"name": mesh.name or "mesh", "primitives": primitives}]
    doc["materials"] = gl_materials
    if textures:
        doc["textures"], doc["samplers"], doc["images"] = textures, samplers, images
    if extensions:
        doc["extensionsUsed"] = sorted(extensions)
    binary = buf.data()
    doc["accessors"] = buf.accessors
    doc["bufferViews"] = buf.views
    doc["buffers"] = [{"byteLength": nbytes(binary)}]
    return doc, binary, external


def _normal_mapped_uv_set(mesh: Mesh, materials: list, used: np.ndarray) -> int | None:
    """The UV set the used materials' normal maps are mapped with (tangents are
    per vertex, so one set), or None without normal maps."""
    sets = {min(materials[i].texcoord, len(mesh.uv_sets) - 1) for i in used if materials[i].normal_texture is not None}
    if not sets or not mesh.uv_sets:
        return None
    if len(sets) > 1:
        raise MeshDataError(f"normal maps on UV sets {sorted(sets)}: TANGENT can follow only one")
    return sets.pop()


def pack_glb(doc: dict, binary) -> bytes:
    """The GLB container: 12-byte header, JSON chunk (space padded), BIN chunk;
    ``binary`` bytes or a list of pieces (what the builders return)."""
    return b"".join(glb_parts(doc, binary))


def glb_parts(doc: dict, binary) -> list:
    """:func:`pack_glb`'s bytes in the pieces that make it up, ``binary``'s among them as they
    are: written one after another they are the file, without a copy of the binary chunk
    (150 MB at 5M faces)."""
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * ((-len(js)) % 4)
    size = nbytes(binary)
    total = 12 + 8 + len(js) + (8 + size if size else 0)
    out = [struct.pack("<4sII", b"glTF", 2, total), struct.pack("<II", len(js), 0x4E4F534A), js]
    if size:
        out += [struct.pack("<II", size, 0x004E4942), *pieces(binary)]
    return out


def _unit_normals(N2: np.ndarray, V: np.ndarray, F: np.ndarray, split) -> np.ndarray:
    """Unit float32 normals; zero ones get the area-weighted normal of the vertex's
    faces, or +Z if that is zero too (the validator rejects non-unit normals)."""
    length = lengths(N2)
    bad = ~(length > 1e-12)
    if bad.any():
        fn = np.repeat(cross_normals(V, F), 3, axis=0)
        vn = np.column_stack([np.bincount(split.F2.ravel(), weights=fn[:, k], minlength=len(N2)) for k in range(3)])
        N2 = np.where(bad[:, None], vn, N2)
        length = lengths(N2)
        bad = ~(length > 1e-12)
        N2 = np.where(bad[:, None], [0.0, 0.0, 1.0], N2)
        length = np.where(bad, 1.0, length)
    out = (N2 / length[:, None]).astype(np.float32)
    # Renormalise after the cast so float32 rounding keeps |n| within the validator's tolerance.
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    return out

