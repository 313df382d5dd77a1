"""Wavefront OBJ + MTL: a reader that keeps every corner's ``vt`` and a writer.

The reader handles ``v``/``vt``/``vn``, faces ``f v``, ``f v/vt``, ``f v//vn``,
``f v/vt/vn`` with positive or negative (relative) indices, quads and n-gons
(fan-triangulated from their first corner), ``mtllib`` + ``usemtl`` and the
``Kd``/``d``/``map_Kd`` entries of the MTL. Lines, points, groups and
smoothing groups are ignored.
"""

from __future__ import annotations

import os
import re
import warnings

import numpy as np

from ..errors import MeshReadError, UVToolWarning
from ..geometry import UV_LIMIT, usable_uvs
from ..mesh import Material, Mesh, UVSet
from .mtl import read_mtllibs
from .obj_lines import Lines, scan_obj

__all__ = ["format_obj", "parse_obj"]


def parse_obj(data: bytes, name: str, base_dir: str | None, allow_dirs=()) -> Mesh:
    """Parse OBJ bytes.

    Parameters
    ----------
    data : bytes
        The file's contents.
    name : str
        File name used in messages.
    base_dir : str or None
        Folder against which ``mtllib`` and texture paths resolve; None (stdin)
        skips materials.

    Returns
    -------
    Mesh
        With one UV set if the faces carry ``vt`` and corner normals if they
        carry ``vn``.
    """
    if b"\x00" in data[:4096]:
        raise MeshReadError(f"{name}: binary data, not a text OBJ file")
    scan = scan_obj(data)
    if not len(scan.f.tokens):
        raise MeshReadError(f"{name}: no faces found (is this an OBJ file?)")

    V = _floats(scan.v, 3, "v", name)
    VT = _floats(scan.vt, 2, "vt", name, fill=0.0, finite=False)
    if not usable_uvs(VT).all():
        bad = int(np.count_nonzero(~usable_uvs(VT)))
        warnings.warn(f"{name}: {bad} texture coordinate(s) are NaN, infinite or beyond ±{UV_LIMIT:g}",
                      UVToolWarning, stacklevel=2)
    VN = _floats(scan.vn, 3, "vn", name)

    sizes_a = scan.f.tokens
    if sizes_a.min() < 3:
        raise MeshReadError(f"{name}: {int(np.count_nonzero(sizes_a < 3))} face(s) have fewer than 3 corners")
    idx = _corner_indices(scan.f.text, int(sizes_a.sum()), name)  # (c, 3) with 0 = absent
    seen = np.repeat(scan.counts, sizes_a, axis=0)
    iv = _resolve(idx[:, 0], seen[:, 0], "vertex", name, required=True)
    ivt = _resolve(idx[:, 1], seen[:, 1], "texture coordinate", name)
    ivn = _resolve(idx[:, 2], seen[:, 2], "normal", name)

    tri = _fan(sizes_a)  # (m, 3) corner indices
    poly_of_tri = np.repeat(np.arange(len(sizes_a)), sizes_a - 2)
    F = iv[tri]

    uv_sets = ()
    if (ivt >= 0).any():
        FUV = ivt[tri]
        missing = (FUV < 0).any(axis=1)
        if missing.any():
            warnings.warn(
                f"{name}: {int(missing.sum())} face(s) have no vt; they get UV (0, 0)", UVToolWarning, stacklevel=2
            )
            VT = np.vstack([VT, [[0.0, 0.0]]])
            FUV = np.where(FUV < 0, len(VT) - 1, FUV)
        uv_sets = (UVSet(VT, FUV),)
    N = FN = None
    if (ivn >= 0).all():
        N, FN = VN, ivn[tri]

    materials, FM = (), None
    mtl_names = scan.mtl_names
    if mtl_names:
        lib = read_mtllibs(scan.mtllibs, base_dir, name, allow_dirs)
        fm_poly = scan.face_mtl
        if (fm_poly < 0).any():  # faces before the first usemtl
            mtl_names = mtl_names + ["default"]
            fm_poly = np.where(fm_poly < 0, len(mtl_names) - 1, fm_poly)
        materials = tuple(lib.get(n, Material(name=n)) for n in mtl_names)
        FM = fm_poly[poly_of_tri]
    elif scan.mtllibs:
        lib = read_mtllibs(scan.mtllibs, base_dir, name, allow_dirs)
        if lib:
            materials = (next(iter(lib.values())),)
    return Mesh(V, F, uv_sets, N, FN, materials, FM, name=os.path.splitext(os.path.basename(name))[0])


def _floats(lines: Lines, width: int, what: str, name: str, fill: float | None = None,
            finite: bool = True) -> np.ndarray:
    """Parse the first ``width`` numbers of each line into an (r, width) array, padding short
    lines with ``fill`` (else they are an error); with ``finite``, NaN or infinity is an error."""
    r = len(lines.tokens)
    arr = None
    k = int(lines.tokens[0]) if r else width
    if r and k >= width and (lines.tokens == k).all():  # the common case, parsed in C
        arr = _numbers(lines.text, np.float64, r * k)
        arr = None if arr is None else arr.reshape(r, k)[:, :width]
    if arr is None:
        arr = _float_rows(lines.text.decode("utf-8", errors="replace").splitlines(), width, what, name, fill)
    if finite and not np.isfinite(arr).all():
        bad = int(np.count_nonzero(~np.isfinite(arr).all(axis=1)))
        raise MeshReadError(f"{name}: {bad} {what} line(s) hold NaN or infinite values")
    return arr


def _numbers(text: bytes, dtype, count: int) -> np.ndarray | None:
    """The ``count`` whitespace-separated numbers of ``text``, or None if it holds other tokens."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)  # numpy < 2.3 warns at a token it cannot read
        try:
            out = np.fromstring(text, dtype=dtype, sep=" ")
        except (ValueError, DeprecationWarning):
            return None
    return out if out.size == count else None


def _float_rows(lines: list[str], width: int, what: str, name: str, fill: float | None) -> np.ndarray:
    """Line by line: a token that is no number, or a short line without ``fill``, is an error."""
    rows = [ln.split()[:width] for ln in lines]
    if fill is not None:
        rows = [r + [str(fill)] * (width - len(r)) if len(r) < width else r for r in rows]
    try:
        arr = np.array(rows, dtype=np.float64).reshape(len(lines), width)
        if any(len(r) != width for r in rows):
            raise ValueError
    except ValueError:
        bad = next(i for i, r in enumerate(rows) if len(r) != width or not _all_float(r))
        raise MeshReadError(f"{name}: cannot read {what} line {bad + 1}: '{what} {lines[bad].strip()}'") from None
    return arr


def _all_float(tokens: list[str]) -> bool:
    try:
        [float(t) for t in tokens]
        return True
    except ValueError:
        return False


def _corner_indices(text: bytes, n: int, name: str) -> np.ndarray:
    """(n, 3) int64 raw OBJ indices (v, vt, vn) of the ``n`` corner tokens of ``text``; 0 = absent."""
    fast = _uniform_corners(text, n)
    if fast is not None:
        return fast
    corners = text.decode("utf-8", errors="replace").split()
    out = np.zeros((n, 3), dtype=np.int64)
    try:
        if not any("/" in c for c in corners):
            out[:, 0] = np.array(corners, dtype=np.int64)
            return out
        parts = [c.split("/") for c in corners]
        for k in range(3):
            col = [p[k] if len(p) > k and p[k] else "0" for p in parts]
            out[:, k] = np.array(col, dtype=np.int64)
    except OverflowError:
        raise MeshReadError(f"{name}: a face corner index is larger than any mesh can have") from None
    except ValueError:
        bad = next(c for c in corners if not all(t.lstrip("-").isdigit() for t in c.split("/") if t))
        raise MeshReadError(f"{name}: cannot read face corner '{bad}'") from None
    return out


def _uniform_corners(text: bytes, n: int) -> np.ndarray | None:
    """(n, 3) raw indices when every corner has one form (``v``, ``v/vt``, ``v//vn`` or
    ``v/vt/vn``), parsed in C; None otherwise (the caller reads token by token).

    With ``s`` slashes over ``n`` corners, ``s == 2n`` means every corner has two;
    ``s == n`` means one each unless some corner has two (then another has none).
    """
    slashes = text.count(b"/")
    if slashes == 0:
        parts = 1
    elif slashes == 2 * n:
        parts, text = 3, text.replace(b"//", b"/0/")  # 0 marks an absent index (OBJ indices are never 0)
    elif slashes == n and re.search(rb"/\S*/", text) is None:
        parts = 2
    else:
        return None
    vals = _numbers(text.replace(b"/", b" ") if parts > 1 else text, np.int64, parts * n)
    big = np.iinfo(np.int64)
    if vals is None or (len(vals) and (vals.max() == big.max or vals.min() == big.min)):
        return None  # saturated: the token reader names the index
    out = np.zeros((n, 3), dtype=np.int64)
    out[:, :parts] = vals.reshape(n, parts)
    return out


def _resolve(raw: np.ndarray, seen: np.ndarray, what: str, name: str, required: bool = False) -> np.ndarray:
    """OBJ 1-based / negative-relative indices to 0-based; -1 where absent."""
    if not required and not raw.any():
        return np.full(len(raw), -1, dtype=np.int64)
    out = raw - 1
    if raw.min() <= 0:
        out = np.where(raw > 0, out, np.where(raw < 0, seen + raw, -1))
    absent = raw == 0
    if required and absent.any():
        raise MeshReadError(f"{name}: {int(absent.sum())} face corner(s) have no vertex index")
    bad = ~absent & ((out < 0) | (out >= seen))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise MeshReadError(
            f"{name}: {int(bad.sum())} face corner(s) reference a {what} that does not exist "
            f"(first: index {int(raw[i])} with {int(seen[i])} defined before it)"
        )
    return out


def _fan(sizes: np.ndarray) -> np.ndarray:
    """Fan triangulation: (m, 3) corner indices for polygons of the given sizes."""
    offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    ntri = sizes - 2
    base = np.repeat(offsets, ntri)
    local = np.arange(int(ntri.sum())) - np.repeat(np.cumsum(ntri) - ntri, ntri) + 1
    return np.stack([base, base + local, base + local + 1], axis=1)


def format_obj(mesh: Mesh, mtl_name: str | None, texture_names: dict[int, str]) -> tuple[bytes, bytes | None]:
    """Serialise ``mesh`` as OBJ text (and MTL text when it has materials).

    Parameters
    ----------
    mesh : Mesh
        UV set 0 is written as ``vt`` (OBJ holds one UV set).
    mtl_name : str or None
        File name the OBJ's ``mtllib`` line refers to; None writes no materials.
    texture_names : dict
        Material index -> file name of its texture (written by the caller).

    Returns
    -------
    obj, mtl : bytes, bytes or None
    """
    out = ["# written by uvtool\n"]
    if mtl_name:
        out.append(f"mtllib {mtl_name}\n")
    out.append(_rows("v", mesh.V))
    has_uv = bool(mesh.uv_sets)
    if has_uv:
        out.append(_rows("vt", mesh.uv_sets[0].UV))
    has_n = mesh.N is not None
    if has_n:
        out.append(_rows("vn", mesh.N))
    cols = [mesh.F + 1]
    if has_uv:
        cols.append(mesh.uv_sets[0].FUV + 1)
    if has_n:
        cols.append(mesh.FN + 1)
    # One corner: "v", "v/vt", "v//vn" or "v/vt/vn".
    corner_fmt = {(False, False): "%d", (True, False): "%d/%d", (False, True): "%d//%d", (True, True): "%d/%d/%d"}
    face_fmt = "f " + " ".join([corner_fmt[has_uv, has_n]] * 3) + "\n"
    flat = np.stack(cols, axis=2).reshape(len(mesh.F), -1)  # (m, 3 * attributes)
    fm = mesh.face_materials
    if mtl_name and mesh.materials:
        order = np.argsort(fm, kind="stable")
        groups = np.split(order, np.flatnonzero(np.diff(fm[order])) + 1)
    else:
        groups = [np.arange(len(mesh.F))]
    for g in groups:
        if mtl_name and mesh.materials and len(g):
            out.append(f"usemtl {mesh.materials[fm[g[0]]].name}\n")
        out.append("".join(face_fmt % tuple(r) for r in flat[g].tolist()))
    obj = "".join(out).encode()
    if not mtl_name:
        return obj, None
    mtl = ["# written by uvtool\n"]
    for i, mat in enumerate(mesh.materials):
        r, g_, b, alpha = mat.base_color
        mtl.append(f"\nnewmtl {mat.name}\nKd {r:.6g} {g_:.6g} {b:.6g}\nd {alpha:.6g}\nillum 1\n")
        if i in texture_names:
            mtl.append(f"map_Kd {texture_names[i]}\n")
    return obj, "".join(mtl).encode()


def _rows(tag: str, X: np.ndarray) -> str:
    if not len(X):
        return ""
    fmt = tag + " %r" * X.shape[1] + "\n"  # repr: the shortest text that reads back exactly
    return "".join(fmt % tuple(r) for r in X.tolist())
