"""Reading and writing meshes; the format comes from the extension.

Read: OBJ (+MTL), PLY, STL, OFF, glTF, GLB. Write: GLB, glTF (+ .bin + images),
OBJ (+ MTL + images), PLY (per-vertex UVs). A mesh read from glTF is written
back into its own document (:mod:`.gltf_edit`), keeping what the command did
not change. Every output file is written to a temporary file beside
the target and renamed into place, and no output may overwrite an input.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import logging
import os
import re
import sys
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import MeshDataError, MeshReadError, MeshWriteError, UVToolWarning
from ..mesh import TEXTURE_SLOTS, Mesh, UVSet
from ..transforms import apply_matrix, khr_matrix_uv
from ..files import atomic_write, nbytes, read_bytes, was_read, write_pieces
from .obj import format_obj, parse_obj

# The glTF and PLY modules are imported where a file of theirs is read or written: `uvtool info` of an
# OBJ does not pay for them (44 ms of its start-up).

__all__ = ["READ_FORMATS", "WRITE_FORMATS", "read_mesh", "write_mesh", "format_of", "atomic_write"]

READ_FORMATS = ("obj", "ply", "stl", "off", "gltf", "glb")
WRITE_FORMATS = ("glb", "gltf", "obj", "ply")


def format_of(path: str, allowed: tuple[str, ...]) -> str:
    """Format name from a file's extension; MeshReadError naming the file if it is not in ``allowed``."""
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    if ext not in allowed:
        raise MeshReadError(
            f"{path}: unsupported extension '.{ext}' (supported: {', '.join('.' + a for a in allowed)})"
            if ext
            else f"{path}: no extension; name the format ({', '.join(allowed)})"
        )
    return ext


def _sniff(data: bytes) -> str | None:
    """Format recognisable from the first bytes, if any."""
    head = data[:64].lstrip()
    if data[:4] == b"glTF":  # GLB's magic number (gltf_read.GLB_MAGIC)
        return "glb"
    if head[:3] == b"ply":
        return "ply"
    if re.match(rb"^(ST)?(C)?(N)?(4)?OFF\b", head):
        return "off"
    if head[:1] == b"{":
        return "gltf"
    return None


def read_mesh(path: str, format: str | None = None, data: bytes | None = None, allow_dirs=()) -> Mesh:
    """Read a mesh file.

    Parameters
    ----------
    path : str
        File path, or ``-`` for standard input (then ``format`` is required).
    format : str, optional
        One of :data:`READ_FORMATS`; default from the extension.
    data : bytes, optional
        The file's contents, if already in memory (``path`` names it in messages).
    allow_dirs : iterable of str
        Folders besides the mesh's own that the files it references (glTF
        buffers and images, OBJ ``mtllib`` and ``map_Kd``) may lie in; a
        reference outside all of them is an error.

    Returns
    -------
    Mesh
        Corner UVs exactly as stored (``UV`` + ``FUV``, no merging).

    Raises
    ------
    MeshReadError
        With the file name and the problem: missing file, wrong extension,
        truncated or garbage data, NaN/inf coordinates, indices out of range,
        no faces.
    """
    stdin = path == "-"
    if stdin and format is None:
        raise MeshReadError("reading standard input needs a format (one of: " + ", ".join(READ_FORMATS) + ")")
    fmt = format.lower() if format else format_of(path, READ_FORMATS)
    if fmt not in READ_FORMATS:
        raise MeshReadError(f"unknown format '{format}' (one of: {', '.join(READ_FORMATS)})")
    name = "<stdin>" if stdin else path
    if data is None:
        try:
            data = sys.stdin.buffer.read() if stdin else read_bytes(path, "mesh file")
        except OSError as exc:
            raise MeshReadError(f"standard input: cannot read ({exc.strerror})") from None
    if not data.strip():
        raise MeshReadError(f"{name}: empty file")
    sniffed = _sniff(data)
    if sniffed and sniffed != fmt and {sniffed, fmt} != {"gltf", "glb"}:
        raise MeshReadError(f"{name}: contents look like {sniffed.upper()}, not {fmt.upper()} (wrong extension?)")
    if sniffed in ("gltf", "glb"):
        fmt = sniffed
    base_dir = None if stdin else os.path.dirname(os.path.abspath(path))
    try:
        if fmt == "obj":
            mesh = parse_obj(data, name, base_dir, allow_dirs)
        elif fmt in ("gltf", "glb"):
            from .gltf_read import parse_gltf

            mesh = parse_gltf(data, name, base_dir, allow_dirs)
        elif fmt == "stl" and (binary := _binary_stl(data, name)) is not None:
            mesh = binary
        else:
            mesh = _read_with_trimesh(data, fmt, name)
            if fmt == "stl":
                V, F = _shared_corners(mesh.V, mesh.F)
                mesh = mesh.replace(V=V, F=F)  # UVs and normals index arrays of their own
    except MeshDataError as exc:
        raise MeshReadError(f"{name}: {exc}") from None
    if len(mesh.F) == 0:
        raise MeshReadError(f"{name}: the mesh has no faces")
    return mesh.replace(source=None if stdin else os.path.abspath(path), name=mesh.name or "mesh")


_STL_RECORD = np.dtype([("normal", "<f4", 3), ("corners", "<f4", (3, 3)), ("attributes", "<u2")])  # 50 bytes


def _binary_stl(data: bytes, name: str) -> Mesh | None:
    """A binary STL (an 80-byte header, a little-endian face count, 50 bytes a face), or None
    when the size does not say binary (ASCII, which trimesh reads).

    The surface trimesh's loader gives (a vertex per corner in file order, faces ``0 1 2``,
    ``3 4 5``, ...; facet normals and attribute bytes not kept) with its exactly equal corners
    made one vertex (:func:`_shared_corners`, on the file's float32), without trimesh's
    copies and without importing it (a 5.2M-face scan: trimesh 5.6 s and 2.6 GB; this ~2 s,
    the 189 MB of float32 corners the largest array)."""
    if len(data) < 84:
        return None
    count = int.from_bytes(data[80:84], "little")
    if len(data) - 84 != count * _STL_RECORD.itemsize:
        return None
    if count == 0:
        raise MeshReadError(f"{name}: no faces found in this STL file")
    records = np.frombuffer(data, dtype=_STL_RECORD, count=count, offset=84)["corners"]  # (count, 3, 3), strided
    corners = np.empty((3 * count, 3), dtype=np.float32)
    corners.reshape(count, 3, 3)[...] = records  # one copy (a reshape of the strided view copies twice)
    if not np.isfinite(corners).all():
        bad = int(np.count_nonzero(~np.isfinite(corners).all(axis=1)))
        raise MeshReadError(f"{name}: {bad} vertex position(s) are NaN or infinite")
    V, F = _shared_corners(corners)
    return Mesh(V, F, (), name=os.path.splitext(os.path.basename(name))[0])


def _shared_corners(P: np.ndarray, F: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """An STL's positions ``P`` (n, 3) float32 or float64 and faces ``F`` (m, 3) (None: ``0 1 2``,
    ``3 4 5``, ...) with exactly equal positions made one vertex: ``(V, F)``, V float64.

    STL cannot share a vertex between facets: every corner is a copy of the position, so
    welding them loses nothing the file said (there are no attributes to tell copies apart)
    and gives the vertices the surface has (every stage welds positions anyway:
    :func:`uvtool.connectivity.topology`). Without it a 5.2M-face scan carries 15.7M
    vertices (377 MB) through every stage and into every output instead of its 2.6M.
    Vertices are numbered in order of first occurrence; faces are kept as they are,
    degenerate ones included. float32 positions are welded as they are (widening keeps
    equality) and only the distinct ones widened."""
    from ..grouping import weld_exact

    first, inverse = weld_exact(P)
    return P[first].astype(np.float64), inverse.reshape(-1, 3) if F is None else inverse[F]


def _read_with_trimesh(data: bytes, fmt: str, name: str) -> Mesh:
    """PLY, ASCII STL and OFF through trimesh with ``process=False`` (nothing merged)."""
    import trimesh

    logging.getLogger("trimesh").setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            loaded = trimesh.load(io.BytesIO(data), file_type=fmt, process=False, force="mesh")
    except Exception as exc:  # trimesh raises anything from its parsers on bad data
        raise MeshReadError(f"{name}: not a readable {fmt.upper()} file ({type(exc).__name__}: {exc})") from None
    faces = getattr(loaded, "faces", None)
    if faces is None or len(faces) == 0:
        raise MeshReadError(f"{name}: no faces found in this {fmt.upper()} file")
    V = np.asarray(loaded.vertices, dtype=np.float64)
    F = np.asarray(faces, dtype=np.int64)
    if not np.isfinite(V).all():
        bad = int(np.count_nonzero(~np.isfinite(V).all(axis=1)))
        raise MeshReadError(f"{name}: {bad} vertex position(s) are NaN or infinite")
    uv_sets = ()
    uv = getattr(getattr(loaded, "visual", None), "uv", None)
    if uv is not None and len(uv) == len(V):
        uv_sets = (UVSet(np.asarray(uv, dtype=np.float64)[:, :2], F),)
    return Mesh(V, F, uv_sets, name=os.path.splitext(os.path.basename(name))[0])


# -- writing --------------------------------------------------------------------


@dataclass(frozen=True)
class _Output:
    path: str
    data: bytes | list  # or the pieces of it, written one after another (atomic_write)


def _protected(mesh: Mesh, extra) -> set[str]:
    paths = {mesh.source} if mesh.source else set()
    paths |= {m.texture.source for m in mesh.materials if m.texture is not None and m.texture.source}
    paths |= {os.path.abspath(p) for p in extra}
    return {os.path.realpath(p) for p in paths}


def _companion(stem: str, label: str, ext: str, taken: set[str]) -> str:
    label = re.sub(r"\.(png|jpe?g|ktx2|webp|avif|dds)$", "", label, flags=re.IGNORECASE)
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", label).strip("_") or "texture"
    name = f"{stem}_{safe}{ext}"
    k = 1
    while name in taken:
        k += 1
        name = f"{stem}_{safe}_{k}{ext}"
    taken.add(name)
    return name


def write_mesh(mesh: Mesh, path: str, format: str | None = None, protect=()) -> list[str]:
    """Write ``mesh``; companion files (.bin, .mtl, textures) go beside ``path``.

    Parameters
    ----------
    mesh : Mesh
    path : str
        Target file, or ``-`` for standard output (GLB or OBJ; ``format`` required).
    format : str, optional
        One of :data:`WRITE_FORMATS`; default from the extension.
    protect : iterable of str
        Further paths that must not be overwritten. The mesh's own source file
        and texture files are always protected.

    Returns
    -------
    list of str
        The files written (``-`` for standard output).

    Raises
    ------
    MeshWriteError
        If a target is an input, its folder does not exist, or writing fails.
    """
    stdout = path == "-"
    if stdout and format is None:
        raise MeshWriteError("writing to standard output needs a format (glb, obj or ply)")
    if format:
        fmt = format.lower()
        if fmt not in WRITE_FORMATS:
            raise MeshWriteError(f"cannot write format '{format}' (one of: {', '.join(WRITE_FORMATS)})")
    else:
        ext = os.path.splitext(path)[1].lower().lstrip(".")
        if ext not in WRITE_FORMATS:
            raise MeshWriteError(
                f"{path}: cannot write '.{ext}' files (supported: {', '.join('.' + f for f in WRITE_FORMATS)})"
            )
        fmt = ext
    if stdout and fmt == "gltf":
        raise MeshWriteError("a .gltf has companion files; write GLB to standard output instead")
    for k, uvs in enumerate(mesh.uv_sets):
        bad = int(np.count_nonzero(~uvs.finite_faces()))
        if bad:
            raise MeshWriteError(f"UV set {k} has {bad} face(s) with NaN, infinite or out-of-range UVs; recompute them "
                                 "(`uvtool project` or `uvtool unwrap`) before writing")
    folder = os.path.dirname(path) if not stdout else "."  # as the caller gave it: reports name the same paths
    if not os.path.isdir(folder or "."):
        raise MeshWriteError(f"{path}: folder {os.path.abspath(folder or '.')} does not exist")
    stem = os.path.splitext(os.path.basename(path))[0] if not stdout else "mesh"
    outputs = _encode(mesh, fmt, stem, folder, stdout)
    if stdout:
        write_pieces(sys.stdout.buffer, outputs[-1].data)
        sys.stdout.buffer.flush()
        return ["-"]
    guard = _protected(mesh, protect)
    for out in outputs:  # every file checked before any is written
        if os.path.realpath(out.path) in guard or was_read(out.path):
            raise MeshWriteError(f"{out.path}: refusing to overwrite an input (a file this command reads)")
    done = []
    try:
        for out in outputs:  # the main file last, so it never points at missing companions
            atomic_write(out.path, out.data)
            done.append(out.path)
    except BaseException:
        for p in done:  # no companion (.bin, textures, .mtl) is left behind without its main file
            with contextlib.suppress(OSError):
                os.unlink(p)
        raise
    return [o.path for o in outputs]


def _encode(mesh: Mesh, fmt: str, stem: str, folder: str, stdout: bool) -> list[_Output]:
    join = lambda name: os.path.join(folder, name)  # noqa: E731
    if fmt in ("glb", "gltf"):
        from .gltf_write import glb_parts

        build = _gltf_builder(mesh)
        if fmt == "glb":
            doc, binary, _ = build(mesh)
            return [_Output(join(stem + ".glb"), glb_parts(doc, binary))]
        taken: set[str] = set()
        doc, binary, images = build(mesh, image_uri=lambda i, im: _companion(stem, im.name, im.extension, taken))
        outs = [_Output(join(uri), im.data) for uri, im in images]
        if nbytes(binary):
            doc["buffers"][0]["uri"] = stem + ".bin"
            outs.append(_Output(join(stem + ".bin"), binary))
        outs.append(_Output(join(stem + ".gltf"), json.dumps(doc, indent=1).encode()))
        return outs
    if mesh.document is not None:
        _warn_flattened(mesh, f"{fmt.upper()} holds one flattened mesh")
    if fmt == "ply":
        return [_Output(join(stem + ".ply"), _encode_ply(mesh))]
    return _encode_obj(mesh, stem, join, stdout)


def _encode_ply(mesh: Mesh) -> bytes:
    if len(mesh.uv_sets) > 1:
        warnings.warn(f"PLY holds one UV set; {len(mesh.uv_sets) - 1} more not written", UVToolWarning, stacklevel=4)
    textured = [m.name for m in mesh.materials if m.images()]
    if textured:
        warnings.warn(f"PLY holds no materials; the textures of {', '.join(textured)} are not written", UVToolWarning,
                      stacklevel=4)
    from .ply import format_ply

    return format_ply(_bake_texture_transform(mesh))


def _gltf_builder(mesh: Mesh):
    """The document the mesh was read from, edited (lossless), when the command kept
    its vertices and faces; else a new document, with a warning naming what is lost."""
    from .gltf_edit import edit_gltf, same_geometry
    from .gltf_write import build_gltf

    if mesh.document is None:
        return build_gltf
    if same_geometry(mesh, mesh.document):
        return edit_gltf
    _warn_flattened(mesh, "this command changed the vertices, so the glTF is written anew")
    return build_gltf


def _warn_flattened(mesh: Mesh, why: str) -> None:
    from .gltf_edit import flattening_losses

    lost = flattening_losses(mesh.document)
    if lost:
        warnings.warn(f"{why}; not kept from {os.path.basename(mesh.source or mesh.name)}: " + "; ".join(lost),
                      UVToolWarning, stacklevel=4)


def _encode_obj(mesh: Mesh, stem: str, join, stdout: bool) -> list[_Output]:
    if len(mesh.uv_sets) > 1:
        warnings.warn(f"OBJ holds one UV set; {len(mesh.uv_sets) - 1} more not written", UVToolWarning, stacklevel=3)
    mesh = _bake_texture_transform(mesh)
    others = sorted({slot.key for m in mesh.materials for slot in TEXTURE_SLOTS[1:] if getattr(m, slot.field) is not None})
    if others:
        warnings.warn(f"OBJ/MTL holds the base-colour texture only; not written: {', '.join(others)}", UVToolWarning,
                      stacklevel=3)
    if stdout or not mesh.materials:
        if stdout and mesh.materials:
            warnings.warn("materials and textures are not written to standard output", UVToolWarning, stacklevel=3)
        obj, _ = format_obj(mesh, None, {})
        return [_Output(join(stem + ".obj"), obj)]
    taken: set[str] = set()
    names, outs, seen = {}, [], {}
    for i, mat in enumerate(mesh.materials):
        if mat.texture is None:
            continue
        key = id(mat.texture)
        if key not in seen:
            seen[key] = _companion(stem, mat.texture.name, mat.texture.extension, taken)
            outs.append(_Output(join(seen[key]), mat.texture.data))
        names[i] = seen[key]
    obj, mtl = format_obj(mesh, stem + ".mtl", names)
    outs.append(_Output(join(stem + ".mtl"), mtl))
    outs.append(_Output(join(stem + ".obj"), obj))
    return outs


def _bake_texture_transform(mesh: Mesh) -> Mesh:
    """OBJ has no texture transform: apply the first material's to UV set 0."""
    transforms = {m.transform for m in mesh.materials if m.transform is not None}
    if not transforms or not mesh.uv_sets:
        return mesh
    if len(transforms) > 1:
        warnings.warn("materials have different texture transforms; OBJ gets the first one", UVToolWarning, stacklevel=4)
    t = next(m.transform for m in mesh.materials if m.transform is not None)
    uv0 = mesh.uv_sets[0]
    baked = UVSet(apply_matrix(uv0.UV, khr_matrix_uv(t)), uv0.FUV)
    mats = tuple(dataclasses.replace(m, transform=None) for m in mesh.materials)
    return mesh.replace(uv_sets=(baked,) + mesh.uv_sets[1:], materials=mats)
