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
from ..mesh import Material, Mesh, UVSet
from ..files import read_bytes, resolve_reference
from ..geometry import UV_LIMIT, usable_uvs
from .images import read_image

__all__ = ["parse_obj", "format_obj"]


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
    text = data.decode("utf-8", errors="replace").replace("\\\n", " ")
    v_lines, vt_lines, vn_lines, corners, sizes, counts, face_mtl, mtl_names, mtllibs = _scan_lines(text)
    if not sizes:
        raise MeshReadError(f"{name}: no faces found (is this an OBJ file?)")

    V = _floats(v_lines, 3, "v", name)
    VT = _floats(vt_lines, 2, "vt", name, fill=0.0, finite=False) if vt_lines else np.zeros((0, 2))
    if not usable_uvs(VT).all():
        bad = int(np.count_nonzero(~usable_uvs(VT)))
        warnings.warn(f"{name}: {bad} texture coordinate(s) are NaN, infinite or beyond ±{UV_LIMIT:g}",
                      UVToolWarning, stacklevel=2)
    VN = _floats(vn_lines, 3, "vn", name) if vn_lines else np.zeros((0, 3))

    sizes_a = np.asarray(sizes, dtype=np.int64)
    if sizes_a.min() < 3:
        raise MeshReadError(f"{name}: {int(np.count_nonzero(sizes_a < 3))} face(s) have fewer than 3 corners")
    idx = _corner_indices(corners, name)  # (c, 3) with 0 = absent
    seen = np.repeat(np.asarray(counts, dtype=np.int64), sizes_a, axis=0)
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
    if mtl_names:
        lib = _read_mtllibs(mtllibs, base_dir, name, allow_dirs)
        fm_poly = np.asarray(face_mtl, dtype=np.int64)
        if (fm_poly < 0).any():  # faces before the first usemtl
            mtl_names = mtl_names + ["default"]
            fm_poly = np.where(fm_poly < 0, len(mtl_names) - 1, fm_poly)
        materials = tuple(lib.get(n, Material(name=n)) for n in mtl_names)
        FM = fm_poly[poly_of_tri]
    elif mtllibs:
        lib = _read_mtllibs(mtllibs, base_dir, name, allow_dirs)
        if lib:
            materials = (next(iter(lib.values())),)
    return Mesh(V, F, uv_sets, N, FN, materials, FM, name=os.path.splitext(os.path.basename(name))[0])


def _scan_lines(text: str):
    """Sort the lines of an OBJ file by kind, line by line (any OBJ)."""
    v_lines, vt_lines, vn_lines = [], [], []
    corners: list[str] = []
    sizes: list[int] = []
    counts: list[tuple[int, int, int]] = []  # (#v, #vt, #vn) seen before each face
    face_mtl: list[int] = []
    mtl_names: list[str] = []
    mtllibs: list[str] = []
    current = -1
    for line in text.splitlines():
        head, _, rest = line.strip().partition(" ")
        if head == "v":
            v_lines.append(rest)
        elif head == "f":
            toks = rest.split()
            corners.extend(toks)
            sizes.append(len(toks))
            counts.append((len(v_lines), len(vt_lines), len(vn_lines)))
            face_mtl.append(current)
        elif head == "vt":
            vt_lines.append(rest)
        elif head == "vn":
            vn_lines.append(rest)
        elif head == "usemtl":
            key = rest.strip()
            if key not in mtl_names:
                mtl_names.append(key)
            current = mtl_names.index(key)
        elif head == "mtllib":
            mtllibs.append(rest.strip())
    return v_lines, vt_lines, vn_lines, corners, sizes, counts, face_mtl, mtl_names, mtllibs


def _floats(lines: list[str], width: int, what: str, name: str, fill: float | None = None,
            finite: bool = True) -> np.ndarray:
    """Parse the first ``width`` numbers of each line into an (r, width) array;
    with ``finite``, NaN or infinity is an error."""
    fast = _uniform_floats(lines, width)
    if fast is not None:
        arr = fast
        if finite and not np.isfinite(arr).all():
            bad = int(np.count_nonzero(~np.isfinite(arr).all(axis=1)))
            raise MeshReadError(f"{name}: {bad} {what} line(s) hold NaN or infinite values")
        return arr
    rows = [ln.split()[:width] for ln in lines]
    if fill is not None:
        rows = [r + [str(fill)] * (width - len(r)) if len(r) < width else r for r in rows]
    try:
        arr = np.array(rows, dtype=np.float64)
        if arr.shape != (len(lines), width):
            raise ValueError
    except ValueError:
        bad = next(i for i, r in enumerate(rows) if len(r) != width or not _all_float(r))
        raise MeshReadError(f"{name}: cannot read {what} line {bad + 1}: '{what} {lines[bad].strip()}'") from None
    if finite and not np.isfinite(arr).all():
        bad = int(np.count_nonzero(~np.isfinite(arr).all(axis=1)))
        raise MeshReadError(f"{name}: {bad} {what} line(s) hold NaN or infinite values")
    return arr


def _uniform_floats(lines: list[str], width: int) -> np.ndarray | None:
    """The common case in one pass of C code: every line holds exactly ``width`` numbers.
    None when the counts do not add up (a ``w`` or colour column, a short line) or a
    token is not a number; the caller then reads line by line."""
    tokens = " ".join(lines).split()
    if len(tokens) != width * len(lines):
        return None
    try:
        return np.array(tokens, dtype=np.float64).reshape(len(lines), width)
    except ValueError:
        return None


def _all_float(tokens: list[str]) -> bool:
    try:
        [float(t) for t in tokens]
        return True
    except ValueError:
        return False


def _corner_indices(corners: list[str], name: str) -> np.ndarray:
    """(c, 3) int64 raw OBJ indices (v, vt, vn) of each corner token; 0 = absent."""
    fast = _uniform_corners(corners)
    if fast is not None:
        return fast
    out = np.zeros((len(corners), 3), dtype=np.int64)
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


def _uniform_corners(corners: list[str]) -> np.ndarray | None:
    """(c, 3) raw indices when every corner has one form (``v``, ``v/vt``, ``v//vn`` or
    ``v/vt/vn``), parsed in one pass of C code; None otherwise (the caller reads token by token).

    With ``s`` slashes over ``n`` corners, ``s == 2n`` means every corner has two;
    ``s == n`` means one each unless some corner has two (then another has none).
    """
    text = " ".join(corners)
    n = len(corners)
    slashes = text.count("/")
    if slashes == 0:
        parts = 1
    elif slashes == 2 * n:
        parts, text = 3, text.replace("//", "/0/")  # 0 marks an absent index (OBJ indices are never 0)
    elif slashes == n and re.search(r"/\S*/", text) is None:
        parts = 2
    else:
        return None
    tokens = text.replace("/", " ").split() if parts > 1 else text.split()
    if len(tokens) != parts * n:
        return None
    try:
        vals = np.array(tokens, dtype=np.int64).reshape(n, parts)
    except (ValueError, OverflowError):
        return None
    out = np.zeros((n, 3), dtype=np.int64)
    out[:, :parts] = vals
    return out


def _resolve(raw: np.ndarray, seen: np.ndarray, what: str, name: str, required: bool = False) -> np.ndarray:
    """OBJ 1-based / negative-relative indices to 0-based; -1 where absent."""
    out = np.where(raw > 0, raw - 1, np.where(raw < 0, seen + raw, -1))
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


def _read_mtllibs(libs: list[str], base_dir: str | None, name: str, allow_dirs=()) -> dict[str, Material]:
    """Materials of every ``mtllib`` that can be read; a missing library is a warning, one
    outside the asset's folder an error (:func:`uvtool.files.resolve_reference`)."""
    out: dict[str, Material] = {}
    if base_dir is None:
        warnings.warn(f"{name}: materials are not read from standard input", UVToolWarning, stacklevel=3)
        return out
    for lib in libs:
        path = resolve_reference(base_dir, lib, "material library", name, allow_dirs)
        if not os.path.exists(path):
            warnings.warn(f"{name}: material library {lib} not found; materials skipped", UVToolWarning, stacklevel=3)
            continue
        text = read_bytes(path, "material library").decode("utf-8", errors="replace")
        out.update(_parse_mtl(text, os.path.dirname(path), path, allow_dirs))
    return out


_MAP_OPTIONS = {"-blendu": 1, "-blendv": 1, "-bm": 1, "-boost": 1, "-cc": 1, "-clamp": 1, "-imfchan": 1,
                "-mm": 2, "-o": 3, "-s": 3, "-t": 3, "-texres": 1, "-type": 1}


def _parse_mtl(text: str, base_dir: str, where: str, allow_dirs=()) -> dict[str, Material]:
    mats: dict[str, dict] = {}
    cur = None
    for line in text.splitlines():
        head, _, rest = line.strip().partition(" ")
        rest = rest.strip()
        if head == "newmtl":
            cur = mats.setdefault(rest, {"name": rest, "kd": (1.0, 1.0, 1.0), "d": 1.0, "map": None})
        elif cur is None:
            continue
        elif head == "Kd":
            try:
                kd = [float(t) for t in rest.split()[:3]]
                cur["kd"] = tuple(kd + kd[-1:] * (3 - len(kd)))
            except (ValueError, IndexError):
                pass
        elif head == "d":
            try:
                cur["d"] = float(rest.split()[0])
            except (ValueError, IndexError):
                pass
        elif head == "map_Kd":
            cur["map"] = _strip_map_options(rest)
    out = {}
    for key, m in mats.items():
        texture = None
        if m["map"]:
            path = resolve_reference(base_dir, m["map"].replace("\\", "/"), "texture", where, allow_dirs)
            try:
                texture = read_image(path)
            except MeshReadError as exc:
                warnings.warn(f"{where}: {exc}; material {key} left untextured", UVToolWarning, stacklevel=4)
        # A texture replaces Kd (as Blender's importer does): exporters write Kd 0.8 by habit.
        rgb = (1.0, 1.0, 1.0) if texture is not None else m["kd"]
        out[key] = Material(name=key, base_color=(*rgb, m["d"]), texture=texture)
    return out


def _strip_map_options(rest: str) -> str:
    toks = rest.split()
    i = 0
    while i < len(toks) and toks[i] in _MAP_OPTIONS:
        i += 1 + _MAP_OPTIONS[toks[i]]
    return " ".join(toks[i:])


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
