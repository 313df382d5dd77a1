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
from typing import NamedTuple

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
    scan = _scan_bytes(data)
    if scan is None:
        scan = _scan_lines(data.decode("utf-8", errors="replace").replace("\\\n", " "))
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
        lib = _read_mtllibs(scan.mtllibs, base_dir, name, allow_dirs)
        fm_poly = scan.face_mtl
        if (fm_poly < 0).any():  # faces before the first usemtl
            mtl_names = mtl_names + ["default"]
            fm_poly = np.where(fm_poly < 0, len(mtl_names) - 1, fm_poly)
        materials = tuple(lib.get(n, Material(name=n)) for n in mtl_names)
        FM = fm_poly[poly_of_tri]
    elif scan.mtllibs:
        lib = _read_mtllibs(scan.mtllibs, base_dir, name, allow_dirs)
        if lib:
            materials = (next(iter(lib.values())),)
    return Mesh(V, F, uv_sets, N, FN, materials, FM, name=os.path.splitext(os.path.basename(name))[0])


class _Lines(NamedTuple):
    """The lines of one kind (``v``, ``vt``, ``vn`` or ``f``)."""

    text: bytes  # their contents after the keyword, each ended by a line break
    tokens: np.ndarray  # (r,) int64: whitespace-separated tokens on each line


class _Scan(NamedTuple):
    """An OBJ file sorted by line kind."""

    v: _Lines
    vt: _Lines
    vn: _Lines
    f: _Lines  # tokens: the corners of each face
    counts: np.ndarray  # (faces, 3) int64: v, vt and vn lines before each face
    face_mtl: np.ndarray  # (faces,) int64 index into mtl_names of the face's usemtl, -1 before any
    mtl_names: list[str]
    mtllibs: list[str]


def _scan_lines(text: str) -> _Scan:
    """Sort the lines of an OBJ file by kind, line by line (any OBJ)."""
    rows: dict[str, list[str]] = {"v": [], "vt": [], "vn": [], "f": []}
    counts: list[tuple[int, int, int]] = []
    face_mtl: list[int] = []
    mtl_names: list[str] = []
    mtllibs: list[str] = []
    current = -1
    for line in text.splitlines():
        head, *rest = line.split(None, 1)[:2] or [""]
        rest = rest[0] if rest else ""
        if head in rows:
            if head == "f":
                counts.append((len(rows["v"]), len(rows["vt"]), len(rows["vn"])))
                face_mtl.append(current)
            rows[head].append(rest)
        elif head == "usemtl":
            key = rest.strip()
            if key not in mtl_names:
                mtl_names.append(key)
            current = mtl_names.index(key)
        elif head == "mtllib":
            mtllibs.append(rest.strip())
    kinds = {k: _Lines("".join(r + "\n" for r in lines).encode(), np.array([len(r.split()) for r in lines],
                                                                           dtype=np.int64))
             for k, lines in rows.items()}
    return _Scan(**kinds, counts=np.array(counts, dtype=np.int64).reshape(-1, 3),
                 face_mtl=np.array(face_mtl, dtype=np.int64), mtl_names=mtl_names, mtllibs=mtllibs)


def _scan_bytes(data: bytes) -> _Scan | None:
    """:func:`_scan_lines` for the common file, in a few passes of numpy over its bytes.

    Lines are classified by their first bytes, keywords blanked, and the lines of each
    kind gathered run by run (a run: consecutive lines of one kind). None for a file the
    line-by-line reader must take: continued or indented lines, line breaks other than
    \\n and \\r\\n, control bytes other than tabs, non-ASCII text on the lines read.
    """
    if b"\\" in data and (b"\\\n" in data or b"\\\r\n" in data):
        return None
    if b"\r" in data and data.count(b"\r") != data.count(b"\r\n"):
        return None
    n = len(data)
    a = np.frombuffer(data + b"\n\n\n", dtype=np.uint8).copy()
    body = a[:n]
    starts = np.concatenate([[0], np.flatnonzero(body == 10) + 1])
    if np.count_nonzero(body < 32) != len(starts) - 1 + data.count(b"\t") + data.count(b"\r"):
        return None  # control bytes besides \t, \n and \r
    blank = body <= 32  # the separators of str.split() in what is left
    starts = starts[starts < n]
    if not len(starts):
        return None
    ends = np.append(starts[1:], n)  # each line's bytes with its line break
    c0, c1, c2 = a[starts], a[starts + 1], a[starts + 2]
    if ((c0 == 32) | (c0 == 9)).any():
        return None  # indented lines (the line reader strips them)
    blank1, blank2 = c1 <= 32, c2 <= 32
    is_v, is_f = (c0 == ord("v")) & blank1, (c0 == ord("f")) & blank1
    is_vt = (c0 == ord("v")) & (c1 == ord("t")) & blank2
    is_vn = (c0 == ord("v")) & (c1 == ord("n")) & blank2
    read = is_v | is_f | is_vt | is_vn
    if not data.isascii():
        high = np.searchsorted(starts, np.flatnonzero(body >= 128), side="right") - 1
        if read[high].any() or any(b in data for b in (b"\xc2\x85", b"\xe2\x80\xa8", b"\xe2\x80\xa9")):
            return None  # Python splits text at more spaces and line breaks than these
    mtl_names, mtllibs, usemtl_at, usemtl_id = _material_lines(data, starts, ends, c0)
    a[starts[read]] = 32  # blank the keywords
    a[starts[is_vt | is_vn] + 1] = 32
    blank[starts[read]] = True
    blank[starts[is_vt | is_vn] + 1] = True
    first = ~blank  # the first byte of each token
    first[1:] &= blank[:-1]
    tokens = np.diff(np.searchsorted(np.flatnonzero(first), np.append(starts, n)))
    del blank, first
    text = body.tobytes()

    def lines(rows: np.ndarray) -> _Lines:
        if not len(rows):
            return _Lines(b"", tokens[rows])
        cut = np.flatnonzero(np.diff(rows) != 1) + 1
        run_starts, run_ends = starts[rows[np.r_[0, cut]]], ends[rows[np.r_[cut - 1, -1]]]
        return _Lines(b"".join(text[i:j] for i, j in zip(run_starts.tolist(), run_ends.tolist())), tokens[rows])

    f_rows = np.flatnonzero(is_f)
    face_mtl = np.full(len(f_rows), -1, dtype=np.int64)
    if usemtl_at:
        latest = np.searchsorted(np.asarray(usemtl_at), f_rows, side="right") - 1
        face_mtl[latest >= 0] = np.asarray(usemtl_id)[latest[latest >= 0]]
    counts = np.stack([np.cumsum(k)[f_rows] for k in (is_v, is_vt, is_vn)], axis=1)  # defined before each face
    return _Scan(lines(np.flatnonzero(is_v)), lines(np.flatnonzero(is_vt)), lines(np.flatnonzero(is_vn)),
                 lines(f_rows), counts, face_mtl, mtl_names, mtllibs)


def _material_lines(data: bytes, starts: np.ndarray, ends: np.ndarray, c0: np.ndarray):
    """The ``mtllib`` libraries and ``usemtl`` names of a file, with the line number and
    name index of each ``usemtl``."""
    mtl_names: list[str] = []
    mtllibs: list[str] = []
    usemtl_at: list[int] = []
    usemtl_id: list[int] = []
    for i in np.flatnonzero((c0 == ord("u")) | (c0 == ord("m"))).tolist():
        head, *rest = data[starts[i]:ends[i]].decode("utf-8", errors="replace").split(None, 1)
        rest = rest[0].strip() if rest else ""
        if head == "mtllib":
            mtllibs.append(rest)
        elif head == "usemtl":
            if rest not in mtl_names:
                mtl_names.append(rest)
            usemtl_at.append(i)
            usemtl_id.append(mtl_names.index(rest))
    return mtl_names, mtllibs, usemtl_at, usemtl_id


def _floats(lines: _Lines, width: int, what: str, name: str, fill: float | None = None,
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
