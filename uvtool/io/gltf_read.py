"""glTF 2.0 reader (``.gltf`` with external or data-URI buffers, and ``.glb``).

Every triangle primitive of every mesh instanced by the default scene is read,
with its node's world transform applied (normals by the inverse transpose, or
its adjugate where a node is scaled to zero: :func:`_normal_matrix`; winding
flipped where the transform mirrors). The primitives become one
:class:`~uvtool.mesh.Mesh` whose ``FM`` says which material each face has.
``TEXCOORD_0..n`` become UV sets with ``v = 1 - v_gltf`` (uvtool's UV origin is
bottom-left).
"""

from __future__ import annotations

import base64
import json
import os
import struct
import urllib.parse
import warnings

import numpy as np

from ..errors import MeshReadError, UVToolWarning
from ..mesh import Material, Mesh, UVSet
from ..files import MAX_FILE_BYTES, read_bytes, resolve_reference
from ..geometry import unit, usable_uvs
from .gltf_read_materials import MaterialReading, gltf_index
from .gltf_refs import check_references
from .gltf_source import GltfSource, Primitive

__all__ = ["parse_gltf", "GLB_MAGIC", "SUPPORTED_REQUIRED"]

GLB_MAGIC = b"glTF"
_CHUNK_JSON, _CHUNK_BIN = 0x4E4F534A, 0x004E4942
_COMPONENT = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}


# Extensions a file may require that leave the geometry readable as plain accessors
# (compressed geometry, Draco or meshopt, is refused by name).
SUPPORTED_REQUIRED = frozenset({
    "KHR_texture_transform", "KHR_mesh_quantization", "KHR_texture_basisu", "EXT_texture_webp", "EXT_texture_avif",
    "KHR_materials_unlit", "KHR_materials_variants", "KHR_lights_punctual", "EXT_mesh_gpu_instancing",
})


def parse_gltf(data: bytes, name: str, base_dir: str | None, allow_dirs=()) -> Mesh:
    """Parse glTF or GLB bytes into a Mesh.

    Parameters
    ----------
    data : bytes
    name : str
        File name for messages.
    base_dir : str or None
        Folder for relative buffer and image URIs; None (stdin) allows only
        GLB-embedded and data-URI resources.
    allow_dirs : iterable of str
        Further folders URIs may resolve into (see :func:`uvtool.files.resolve_reference`).
    """
    try:
        doc, glb_bin = _split_container(data, name)
        return _Reader(doc, glb_bin, name, base_dir, allow_dirs).mesh()
    except MeshReadError:
        raise
    except RecursionError:
        raise MeshReadError(f"{name}: malformed glTF (nested too deeply)") from None
    except (KeyError, IndexError, TypeError, ValueError, AttributeError, struct.error) as exc:
        raise MeshReadError(f"{name}: malformed glTF ({type(exc).__name__}: {exc})") from None


def _normal_matrix(lin: np.ndarray) -> np.ndarray:
    """(3, 3): row normals times this point along the normals of the surface transformed by
    ``lin`` (3, 3): its inverse (the inverse transpose, for row vectors), or where ``lin`` is
    singular (a node scaled to 0 along an axis, as animations hide parts: valid glTF, and an
    error here before) its adjugate, ``det(lin) * inv(lin)`` wherever the inverse exists: the
    directions the inverse tends to (zero where the surface collapses to a line or a point)."""
    try:
        return np.linalg.inv(lin)
    except np.linalg.LinAlgError:
        c0, c1, c2 = lin[:, 0], lin[:, 1], lin[:, 2]
        return np.array([np.cross(c1, c2), np.cross(c2, c0), np.cross(c0, c1)])  # det(lin) * inv(lin), det 0


def _split_container(data: bytes, name: str) -> tuple[dict, bytes | None]:
    if data[:4] == GLB_MAGIC:
        if len(data) < 20:
            raise MeshReadError(f"{name}: truncated GLB header")
        version, length = struct.unpack_from("<II", data, 4)
        if version != 2:
            raise MeshReadError(f"{name}: GLB version {version}; only glTF 2.0 is supported")
        if length > len(data):
            raise MeshReadError(f"{name}: truncated GLB ({len(data)} of {length} bytes)")
        pos, doc, binary = 12, None, None
        while pos + 8 <= length:
            clen, ctype = struct.unpack_from("<II", data, pos)
            chunk = data[pos + 8 : pos + 8 + clen]
            if len(chunk) < clen:
                raise MeshReadError(f"{name}: truncated GLB chunk")
            if ctype == _CHUNK_JSON and doc is None:
                doc = _json(chunk, name)
            elif ctype == _CHUNK_BIN and binary is None:
                binary = chunk
            pos += 8 + clen
        if doc is None:
            raise MeshReadError(f"{name}: GLB has no JSON chunk")
        return doc, binary
    return _json(data, name), None


def _json(raw: bytes, name: str) -> dict:
    try:
        doc = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise MeshReadError(f"{name}: not glTF JSON ({exc})") from None
    if not isinstance(doc, dict) or "asset" not in doc:
        raise MeshReadError(f"{name}: not a glTF document (no 'asset')")
    version = str(doc["asset"].get("version", ""))
    if not version.startswith("2."):
        raise MeshReadError(f"{name}: glTF version {version or '?'}; only glTF 2.0 is supported")
    for key, items in doc.items():  # the strings uvtool carries into names, file names and media types
        if isinstance(items, list):
            for i, item in enumerate(items):
                for member in ("name", "uri", "mimeType"):
                    if isinstance(item, dict) and member in item and not isinstance(item[member], str):
                        raise MeshReadError(f"{name}: malformed glTF ({key}[{i}].{member} is not a string)")
    required = doc.get("extensionsRequired", [])
    if not isinstance(required, list):
        raise MeshReadError(f"{name}: malformed glTF (extensionsRequired is not a list)")
    unknown = sorted({str(e) for e in required if e not in SUPPORTED_REQUIRED and not str(e).startswith("KHR_materials_")})
    if unknown:
        hint = " (decompress it first, e.g. `gltf-transform copy`)" if {"KHR_draco_mesh_compression",
                                                                         "EXT_meshopt_compression"} & set(unknown) else ""
        raise MeshReadError(f"{name}: requires {', '.join(unknown)}, which uvtool cannot read{hint}")
    return doc


class _Reader(MaterialReading):
    def __init__(self, doc: dict, glb_bin: bytes | None, name: str, base_dir: str | None, allow_dirs=()):
        self.doc, self.glb_bin, self.name, self.base_dir = doc, glb_bin, name, base_dir
        self.allow_dirs = tuple(allow_dirs)
        self._buffers: dict[int, bytes] = {}
        self._raw: dict[int, np.ndarray] = {}
        self._uris: dict[str, bytes] = {}
        self.images: dict[int, object] = {}
        self.ktx2_images: dict[tuple[int, int], object] = {}  # (fallback image, KTX2 image) -> Image with both
        self._materials: dict[int | None, int] = {}
        self.materials: list[Material] = []

    # -- resources ---------------------------------------------------------------
    def _uri_bytes(self, uri: str, what: str) -> bytes:
        if uri not in self._uris:
            self._uris[uri] = self._read_uri(uri, what)
        return self._uris[uri]

    def _read_uri(self, uri: str, what: str) -> bytes:
        if uri.startswith("data:"):
            head, _, payload = uri.partition(",")
            if len(payload) * 3 // 4 > MAX_FILE_BYTES:
                raise MeshReadError(f"{self.name}: a data: URI of {len(payload)} characters is over the size limit")
            return base64.b64decode(payload) if head.endswith(";base64") else urllib.parse.unquote_to_bytes(payload)
        if self.base_dir is None:
            raise MeshReadError(f"{self.name}: {what} '{uri}' is an external file, which stdin input cannot resolve")
        return read_bytes(self._path(uri, what), what)

    def _path(self, uri: str, what: str) -> str:
        return resolve_reference(self.base_dir, urllib.parse.unquote(uri), what, self.name, self.allow_dirs)

    def buffer(self, i: int) -> bytes:
        if i not in self._buffers:
            b = self.doc["buffers"][gltf_index(i, "buffer")]
            if "uri" in b:
                data = self._uri_bytes(b["uri"], "buffer")
            elif i == 0 and self.glb_bin is not None:
                data = self.glb_bin
            else:
                raise MeshReadError(f"{self.name}: buffer {i} has no data")
            if len(data) < b["byteLength"]:
                raise MeshReadError(f"{self.name}: buffer {i} is truncated ({len(data)} of {b['byteLength']} bytes)")
            self._buffers[i] = data
        return self._buffers[i]

    def view_bytes(self, i: int) -> tuple[bytes, int, int | None]:
        bv = self.doc["bufferViews"][gltf_index(i, "bufferView")]
        off = _count(bv.get("byteOffset", 0), "byteOffset")
        data = self.buffer(bv["buffer"])
        if off + _count(bv["byteLength"], "byteLength") > len(data):
            raise MeshReadError(f"{self.name}: bufferView {i} runs past the end of its buffer")
        return data, off, bv.get("byteStride")

    def raw(self, i: int) -> np.ndarray:
        """(count, width) values of accessor ``i`` in its own component type, sparse
        substitutions applied, not normalised (what the writer copies)."""
        if i in self._raw:
            return self._raw[i]
        acc = self.doc["accessors"][gltf_index(i, "accessor")]
        dtype = np.dtype(_COMPONENT[acc["componentType"]]).newbyteorder("<")
        width, count = _WIDTH[acc["type"]], _count(acc["count"], "accessor count")
        item = dtype.itemsize * width
        if count * item > MAX_FILE_BYTES:
            raise MeshReadError(f"{self.name}: accessor {i} declares {count} elements, more than any file can hold")
        if "bufferView" in acc:
            data, off, stride = self.view_bytes(gltf_index(acc["bufferView"], "bufferView"))
            off += _count(acc.get("byteOffset", 0), "byteOffset")
            if stride is not None and (_count(stride, "byteStride") < item or stride % dtype.itemsize):
                raise MeshReadError(f"{self.name}: accessor {i}: byteStride {stride} does not fit its "
                                    f"{item}-byte elements")
            stride = stride or item
            need = off + stride * (count - 1) + item if count else off
            if need > len(data):
                raise MeshReadError(f"{self.name}: accessor {i} runs past the end of its buffer")
            # A view of the buffer, not a copy: the reader is kept with the mesh (the writer copies from it),
            # and a copy would hold every accessor twice (94 MB for a 5M-face GLB's indices and positions).
            out = np.ndarray((count, width), dtype=dtype, buffer=data, offset=off, strides=(stride, dtype.itemsize))
            if "sparse" in acc:
                out = out.copy()
        else:
            out = np.zeros((count, width), dtype=dtype)
        if "sparse" in acc:
            sp_ = acc["sparse"]
            n = _count(sp_["count"], "sparse count")
            if n > count:
                raise MeshReadError(f"{self.name}: accessor {i} has more sparse values than elements")
            idt = np.dtype(_COMPONENT[sp_["indices"]["componentType"]]).newbyteorder("<")
            d, o, _ = self.view_bytes(sp_["indices"]["bufferView"])
            idx = np.frombuffer(d, idt, n, o + sp_["indices"].get("byteOffset", 0)).astype(np.int64)
            d, o, _ = self.view_bytes(sp_["values"]["bufferView"])
            vals = np.frombuffer(d, dtype, n * width, o + sp_["values"].get("byteOffset", 0)).reshape(n, width)
            if n and (idx.min() < 0 or idx.max() >= count):
                raise MeshReadError(f"{self.name}: accessor {i}: sparse indices fall outside its {count} elements")
            out[idx] = vals
        out.setflags(write=False)
        self._raw[i] = out
        return out

    def accessor(self, i: int) -> np.ndarray:
        """(count, width) float64 (or int64 for integer SCALAR) values of accessor ``i``."""
        out = self.raw(i)
        if self.doc["accessors"][i].get("normalized") and out.dtype.kind in "iu":
            scale = float(np.iinfo(out.dtype).max)
            return np.maximum(out.astype(np.float64) / scale, -1.0)
        if out.dtype.kind in "iu":
            return out.astype(np.int64)
        return out.astype(np.float64)

    # -- scene -------------------------------------------------------------------
    def instances(self):
        """(node index, mesh index, 4x4 world matrix) of every mesh the default scene shows."""
        doc = self.doc
        nodes = doc.get("nodes", [])
        if doc.get("scenes"):
            roots = doc["scenes"][gltf_index(doc.get("scene", 0), "scene")].get("nodes", [])
        else:
            children = {c for n in nodes for c in n.get("children", [])}
            roots = [i for i in range(len(nodes)) if i not in children]
        stack = [(r, np.eye(4)) for r in reversed(roots)]
        seen: set[int] = set()
        while stack:
            i, parent = stack.pop()
            if not isinstance(i, int) or isinstance(i, bool) or not 0 <= i < len(nodes):
                raise MeshReadError(f"{self.name}: node index {i!r} does not exist ({len(nodes)} nodes)")
            if i in seen:  # glTF 2.0 3.5.3: nodes form strict trees (this also ends cycles and instance bombs)
                raise MeshReadError(f"{self.name}: node {i} is reached twice (a cycle or a second parent); "
                                    "glTF node hierarchies must be trees")
            seen.add(i)
            node = nodes[i]
            with np.errstate(over="ignore", invalid="ignore"):  # non-finite: mesh() names the node
                world = parent @ _local_matrix(node)
            if "mesh" in node:
                yield i, node["mesh"], world
            stack.extend((c, world) for c in reversed(node.get("children", [])))

    def mesh(self) -> Mesh:
        Vs, Fs, Ns, FMs, UVs = [], [], [], [], []
        n_sets = 0
        offset = skipped = 0
        records = []
        for node_index, mesh_index, world in self.instances():
            for prim_index, prim in enumerate(self.doc["meshes"][gltf_index(mesh_index, "mesh")]["primitives"]):
                mode = prim.get("mode", 4)
                if mode not in (4, 5, 6):
                    skipped += 1
                    continue
                attrs = prim["attributes"]
                P = self.accessor(attrs["POSITION"])[:, :3]
                tri = _triangles(self.accessor(prim["indices"])[:, 0] if "indices" in prim else np.arange(len(P)), mode)
                if tri.size and (tri.min() < 0 or tri.max() >= len(P)):
                    raise MeshReadError(f"{self.name}: primitive indices fall outside its {len(P)} vertices")
                if not np.isfinite(world).all():  # a NaN, an infinity or a product of nodes past float64
                    raise MeshReadError(f"{self.name}: node {node_index}'s transform (with its parents') holds NaN "
                                        "or infinite values")
                lin = world[:3, :3]
                with np.errstate(over="ignore", invalid="ignore"):  # a huge finite transform: the positions say so
                    flipped = bool(np.linalg.det(lin) < 0)
                if flipped:
                    tri = tri[:, ::-1]
                face0 = sum(len(f) for f in Fs)
                records.append(Primitive(node_index, mesh_index, prim_index, face0, face0 + len(tri), offset, len(P),
                                         flipped, world))
                moved = not np.array_equal(world, np.eye(4))  # most files place their meshes as they are
                with np.errstate(over="ignore", invalid="ignore"):  # beyond float64: the positions check names them
                    Vs.append(P @ lin.T + world[:3, 3] if moved else P)
                Fs.append(tri + offset if offset else tri)
                if "NORMAL" in attrs:
                    Ns.append(unit(self.accessor(attrs["NORMAL"])[:, :3] @ _normal_matrix(lin)))
                else:
                    Ns.append(None)
                sets = []
                k = 0
                while f"TEXCOORD_{k}" in attrs:
                    uv = self.accessor(attrs[f"TEXCOORD_{k}"])[:, :2]
                    if not usable_uvs(uv).all():
                        warnings.warn(f"{self.name}: TEXCOORD_{k} holds NaN, infinite or out-of-range values", UVToolWarning,
                                      stacklevel=3)
                    sets.append(np.column_stack([uv[:, 0], 1.0 - uv[:, 1]]))
                    k += 1
                n_sets = max(n_sets, k)
                UVs.append(sets)
                # A "material" present must be an index (null too is refused: the editor keeps the member).
                material = gltf_index(prim["material"], "material") if "material" in prim else None
                FMs.append((len(tri), self.material(material)))
                offset += len(P)
        if skipped:
            warnings.warn(f"{self.name}: {skipped} point/line primitive(s) skipped", UVToolWarning, stacklevel=3)
        if not Fs or sum(len(f) for f in Fs) == 0:
            raise MeshReadError(f"{self.name}: the scene has no triangles")
        # One primitive (the usual case) is used as it is: no second copy of a 5M-face mesh's arrays.
        V = np.ascontiguousarray(Vs[0]) if len(Vs) == 1 else np.vstack(Vs)
        F = np.ascontiguousarray(Fs[0]) if len(Fs) == 1 else np.vstack(Fs)
        uv_sets = []
        for k in range(n_sets):
            parts, lacking = [], 0
            for P, sets, f in zip(Vs, UVs, Fs):
                if k < len(sets):
                    parts.append(sets[k])
                else:
                    parts.append(np.zeros((len(P), 2)))
                    lacking += len(f)
            if lacking:
                warnings.warn(
                    f"{self.name}: {lacking} face(s) have no TEXCOORD_{k}; they get UV (0, 0)", UVToolWarning, stacklevel=3
                )
            uv_sets.append(UVSet(np.vstack(parts), F))
        N = FN = None
        if all(n is not None for n in Ns):
            N, FN = np.vstack(Ns), F
        FM = np.repeat(np.array([k for _, k in FMs], dtype=np.int64), [n for n, _ in FMs]) \
            if len(self.materials) > 1 else None
        mesh = Mesh(V, F, tuple(uv_sets), N, FN, tuple(self.materials), FM, name=os.path.splitext(os.path.basename(self.name))[0])
        try:
            source = self.source(mesh, records)
        except (MeshReadError, KeyError, IndexError, TypeError, ValueError, AttributeError) as exc:
            warnings.warn(f"{self.name}: the rest of the document cannot be kept when writing glTF "
                          f"({str(exc).removeprefix(self.name + ': ')}); only its meshes will be written",
                          UVToolWarning, stacklevel=3)
            source = None
        return mesh.replace(document=source)

    def source(self, mesh: Mesh, records: list) -> GltfSource:
        """What the lossless writer needs: the document, every buffer and image's bytes
        (read now, while the files are the ones the mesh came from), the primitives' places."""
        check_references(self.doc)
        for i in range(len(self.doc.get("buffers", []))):
            self.buffer(i)
        for i in range(len(self.doc.get("bufferViews", []))):
            self.view_bytes(i)
        images = []
        for i, im in enumerate(self.doc.get("images", [])):
            if "uri" in im and "bufferView" not in im:
                images.append(self._uri_bytes(im["uri"], "image"))
            elif "bufferView" in im:
                images.append(None)
            else:
                raise MeshReadError(f"image {i} has neither a uri nor a bufferView")
        by_index = {v: k for k, v in self._materials.items()}
        return GltfSource(self.doc, self, tuple(images), tuple(records),
                          tuple(by_index[k] for k in range(len(self.materials))), mesh)


def _count(n, what: str) -> int:
    if not isinstance(n, int) or isinstance(n, bool) or n < 0:
        raise ValueError(f"{what} {n!r} is not a non-negative integer")
    return n


def _local_matrix(node: dict) -> np.ndarray:
    if "matrix" in node:
        return np.asarray(node["matrix"], dtype=np.float64).reshape(4, 4).T  # column-major
    M = np.eye(4)
    x, y, z, w = node.get("rotation", (0.0, 0.0, 0.0, 1.0))
    R = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    M[:3, :3] = R * np.asarray(node.get("scale", (1.0, 1.0, 1.0)))[None, :]
    M[:3, 3] = node.get("translation", (0.0, 0.0, 0.0))
    return M


def _triangles(idx: np.ndarray, mode: int) -> np.ndarray:
    """(t, 3) triangles from an index list in glTF mode 4 (list), 5 (strip), 6 (fan)."""
    idx = np.asarray(idx, dtype=np.int64)
    if mode == 4:
        return idx[: len(idx) // 3 * 3].reshape(-1, 3)
    k = np.arange(max(len(idx) - 2, 0))
    if mode == 5:
        even = k % 2 == 0
        a = idx[k]
        b = np.where(even, idx[k + 1], idx[k + 2])
        c = np.where(even, idx[k + 2], idx[k + 1])
        return np.stack([a, b, c], axis=1)
    return np.stack([np.full(len(k), idx[0] if len(idx) else 0), idx[k + 1], idx[k + 2]], axis=1)
