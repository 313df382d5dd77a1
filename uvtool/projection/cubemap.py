"""Cube maps in the OpenGL convention (ARB_texture_cube_map, table 3.25).

A direction ``r`` selects the face of its major axis; then

====  ==========  =====  =====  ====
face  target      sc     tc     ma
====  ==========  =====  =====  ====
0     +X          -rz    -ry    rx
1     -X          +rz    -ry    rx
2     +Y          +rx    +rz    ry
3     -Y          +rx    -rz    ry
4     +Z          +rx    -ry    rz
5     -Z          -rx    -ry    rz
====  ==========  =====  =====  ====

and ``s = (sc / |ma| + 1) / 2``, ``t = (tc / |ma| + 1) / 2``. As in OpenGL, ``t``
runs down a face image (row 0 at ``t = 0``). Ties between axes go to x, then y.

Layouts place the six face images in one texture; in uvtool's UV space (origin
bottom-left) a face cell's ``v`` is ``1 - t``:

* ``3x2``: top row +X, -X, +Y; bottom row -Y, +Z, -Z.
* ``cross``: the horizontal cross (4 x 3 cells), edges continuous between
  neighbours::

          +Y
      -X  +Z  +X  -Z
          -Y
"""

from __future__ import annotations

import numpy as np

from ..errors import MeshDataError

__all__ = ["FACE_NAMES", "LAYOUTS", "face_of", "face_coords", "behind_face", "face_directions", "cube_coords",
           "layout_uv"]

FACE_NAMES = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")

# (axis of ma, (axis, sign) of sc, (axis, sign) of tc) per face, from the table above.
_TABLE = (
    (0, (2, -1), (1, -1)),
    (0, (2, +1), (1, -1)),
    (1, (0, +1), (2, +1)),
    (1, (0, +1), (2, -1)),
    (2, (0, +1), (1, -1)),
    (2, (0, -1), (1, -1)),
)
_SC_AXIS = np.array([row[1][0] for row in _TABLE])
_SC_SIGN = np.array([row[1][1] for row in _TABLE], dtype=float)
_TC_AXIS = np.array([row[2][0] for row in _TABLE])
_TC_SIGN = np.array([row[2][1] for row in _TABLE], dtype=float)
_MA_AXIS = np.array([row[0] for row in _TABLE])

# Cell (column, row from the top) of each face, and the grid size (columns, rows).
LAYOUTS = {
    "3x2": ((3, 2), ((0, 0), (1, 0), (2, 0), (0, 1), (1, 1), (2, 1))),
    "cross": ((4, 3), ((2, 1), (0, 1), (1, 0), (1, 2), (1, 1), (3, 1))),
}


def face_of(directions: np.ndarray) -> np.ndarray:
    """(k,) int64 cube face (0..5 = +X, -X, +Y, -Y, +Z, -Z) of each direction (k, 3)."""
    d = np.asarray(directions, dtype=np.float64)
    ax, ay, az = np.abs(d[:, 0]), np.abs(d[:, 1]), np.abs(d[:, 2])
    # Column-wise comparisons: much faster than argmax over a length-3 axis.
    x_major = (ax >= ay) & (ax >= az)
    y_major = ~x_major & (ay >= az)
    axis = np.where(x_major, 0, np.where(y_major, 1, 2))
    negative = np.where(x_major, d[:, 0], np.where(y_major, d[:, 1], d[:, 2])) < 0
    return (2 * axis + negative).astype(np.int64)


def face_coords(directions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(k, 2) float64 ``(s, t)`` of each direction on a *given* face.

    On the face the direction selects (:func:`face_of`) this is the OpenGL
    lookup; on another face it extends that face's projection, which is finite
    while the direction is in front of the face (``ma`` has the face's sign).
    Directions at or behind the face's plane (:func:`behind_face`) get ``ma``
    clamped to 1e-12 of their largest coordinate, so the result stays finite.
    """
    d = np.ascontiguousarray(directions, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    flat = d.ravel()
    base = 3 * np.arange(len(d))
    sc = _SC_SIGN[f] * flat[base + _SC_AXIS[f]]
    tc = _TC_SIGN[f] * flat[base + _TC_AXIS[f]]
    ma = np.maximum(_signed_ma(d, f), _ma_floor(d))
    return np.column_stack([(sc / ma + 1) / 2, (tc / ma + 1) / 2])


def behind_face(directions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(k,) bool: directions (k, 3) at or behind the plane of their given face (k,)
    (at most 1e-12 of their largest coordinate in front), whose :func:`face_coords`
    are the clamp's, not a projection: a point there is a right angle or more
    from the face's axis."""
    d = np.ascontiguousarray(directions, dtype=np.float64)
    return _signed_ma(d, np.asarray(faces, dtype=np.int64)) <= _ma_floor(d)


def _signed_ma(d: np.ndarray, f: np.ndarray) -> np.ndarray:
    """(k,) the coordinate along face ``f``'s axis, positive in front of the face."""
    return np.where(f % 2 == 0, 1.0, -1.0) * d.ravel()[3 * np.arange(len(d)) + _MA_AXIS[f]]


def _ma_floor(d: np.ndarray) -> np.ndarray:
    """(k,) the least ``ma`` :func:`face_coords` divides by: 1e-12 of the largest coordinate."""
    largest = np.maximum(np.maximum(np.abs(d[:, 0]), np.abs(d[:, 1])), np.abs(d[:, 2]))
    return 1e-12 * np.maximum(largest, 1e-300)


def face_directions(faces: np.ndarray, st: np.ndarray) -> np.ndarray:
    """(k, 3) float64 directions (not unit) of points ``(s, t)`` (k, 2) on cube
    faces (k,): the inverse of :func:`face_coords` (``|ma| = 1``)."""
    f = np.asarray(faces, dtype=np.int64)
    st = np.asarray(st, dtype=np.float64)
    d = np.zeros((len(f), 3))
    rows = np.arange(len(f))
    d[rows, _MA_AXIS[f]] = np.where(f % 2 == 0, 1.0, -1.0)
    d[rows, _SC_AXIS[f]] = _SC_SIGN[f] * (2 * st[:, 0] - 1)
    d[rows, _TC_AXIS[f]] = _TC_SIGN[f] * (2 * st[:, 1] - 1)
    return d


def cube_coords(directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """OpenGL cube-map lookup: ``(face, st)`` with face (k,) int64 and st (k, 2).

    Raises
    ------
    MeshDataError
        For a zero direction, which selects no face.
    """
    d = np.asarray(directions, dtype=np.float64)
    if len(d) and not (d != 0).any(axis=1).all():
        raise MeshDataError("a zero direction has no cube-map face")
    face = face_of(d)
    return face, face_coords(d, face)


def layout_uv(faces: np.ndarray, st: np.ndarray, layout: str = "3x2", inset: float = 0.0) -> np.ndarray:
    """Place per-face ``(s, t)`` in a layout's cell, in uvtool UV space.

    Parameters
    ----------
    faces : (k,) int64
    st : (k, 2) float64
    layout : str
        A key of :data:`LAYOUTS`.
    inset : float
        Margin kept free inside every cell, as a fraction of the whole texture
        (padding in texels divided by the resolution).

    Returns
    -------
    (k, 2) float64 UVs.
    """
    if layout not in LAYOUTS:
        raise MeshDataError(f"unknown cube layout {layout!r} (one of: {', '.join(LAYOUTS)})")
    (cols, rows), cells = LAYOUTS[layout]
    cells = np.asarray(cells, dtype=np.float64)
    cw, ch = 1.0 / cols, 1.0 / rows
    if not 0 <= inset < min(cw, ch) / 2:
        raise MeshDataError(f"padding leaves no room in a {cols}x{rows} cube layout cell")
    col, row = cells[faces, 0], cells[faces, 1]
    u = col * cw + inset + st[:, 0] * (cw - 2 * inset)
    v_top = row * ch + inset + st[:, 1] * (ch - 2 * inset)  # distance from the top of the texture
    return np.column_stack([u, 1.0 - v_top])
