"""OBJ lines sorted by kind: the ``v``, ``vt``, ``vn`` and ``f`` lines gathered,
each kind's text in one piece, with the tokens on each line, the lines defined
before each face and the ``usemtl`` / ``mtllib`` entries.

Two readers give the same :class:`Scan`: :func:`scan_bytes`, a few numpy passes
over the bytes for the common file, and :func:`scan_lines`, line by line, for
any file (indented or continued lines, unusual line breaks, control bytes,
non-ASCII text on the lines read). :func:`scan_obj` takes the first that can.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["Lines", "Scan", "scan_bytes", "scan_lines", "scan_obj"]


def scan_obj(data: bytes) -> Scan:
    """:func:`scan_bytes` of the file's bytes, else :func:`scan_lines` of its text."""
    scan = scan_bytes(data)
    if scan is None:
        scan = scan_lines(data.decode("utf-8", errors="replace").replace("\\\n", " "))
    return scan


class Lines(NamedTuple):
    """The lines of one kind (``v``, ``vt``, ``vn`` or ``f``)."""

    text: bytes  # their contents after the keyword, each ended by a line break
    tokens: np.ndarray  # (r,) int64: whitespace-separated tokens on each line


class Scan(NamedTuple):
    """An OBJ file sorted by line kind."""

    v: Lines
    vt: Lines
    vn: Lines
    f: Lines  # tokens: the corners of each face
    counts: np.ndarray  # (faces, 3) int64: v, vt and vn lines before each face
    face_mtl: np.ndarray  # (faces,) int64 index into mtl_names of the face's usemtl, -1 before any
    mtl_names: list[str]
    mtllibs: list[str]


def scan_lines(text: str) -> Scan:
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
    kinds = {k: Lines("".join(r + "\n" for r in lines).encode(), np.array([len(r.split()) for r in lines],
                                                                           dtype=np.int64))
             for k, lines in rows.items()}
    return Scan(**kinds, counts=np.array(counts, dtype=np.int64).reshape(-1, 3),
                 face_mtl=np.array(face_mtl, dtype=np.int64), mtl_names=mtl_names, mtllibs=mtllibs)


def scan_bytes(data: bytes) -> Scan | None:
    """:func:`scan_lines` for the common file, in a few passes of numpy over its bytes.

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

    def lines(rows: np.ndarray) -> Lines:
        if not len(rows):
            return Lines(b"", tokens[rows])
        cut = np.flatnonzero(np.diff(rows) != 1) + 1
        run_starts, run_ends = starts[rows[np.r_[0, cut]]], ends[rows[np.r_[cut - 1, -1]]]
        return Lines(b"".join(text[i:j] for i, j in zip(run_starts.tolist(), run_ends.tolist())), tokens[rows])

    f_rows = np.flatnonzero(is_f)
    face_mtl = np.full(len(f_rows), -1, dtype=np.int64)
    if usemtl_at:
        latest = np.searchsorted(np.asarray(usemtl_at), f_rows, side="right") - 1
        face_mtl[latest >= 0] = np.asarray(usemtl_id)[latest[latest >= 0]]
    counts = np.stack([np.cumsum(k)[f_rows] for k in (is_v, is_vt, is_vn)], axis=1)  # defined before each face
    return Scan(lines(np.flatnonzero(is_v)), lines(np.flatnonzero(is_vt)), lines(np.flatnonzero(is_vn)),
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
