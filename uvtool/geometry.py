"""Small geometry used by every stage: face areas and normals, bounding boxes,
UV bounds, the L2 stretch formula, and the named tolerances that decide what
counts as degenerate.

One definition each, so the stages cannot drift apart: a face that ``analyze``
calls degenerate is degenerate for ``unwrap`` and ``project`` too.

Tolerances (relative, so they do not depend on the mesh's units)
-----------------------------------------------------------------
DEGENERATE_AREA
    A face is degenerate when its 3D area is at most
    ``DEGENERATE_AREA * diag3**2`` (``diag3``: the bounding-box diagonal of the
    positions).
ZERO_UV_AREA
    A face with positive 3D area is collapsed in UV when its UV area is at
    most ``ZERO_UV_AREA * diag_uv**2`` (``diag_uv``: the bounding-box diagonal
    of the finite UVs its UV set uses).
UV_LIMIT
    A texture coordinate is usable when it is finite and within
    ``[-UV_LIMIT, UV_LIMIT]``: beyond, texel arithmetic and UV areas overflow,
    so such UVs count with NaN and infinity.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "bounds",
    "DEGENERATE_AREA",
    "ZERO_UV_AREA",
    "UV_LIMIT",
    "usable_uvs",
    "cross_normals",
    "face_normals",
    "double_areas",
    "face_areas",
    "bbox_diagonal",
    "used_uv_bounds",
    "stretch_l2",
    "stacked_copies",
    "unit",
]

DEGENERATE_AREA = 1e-12
ZERO_UV_AREA = 1e-12
UV_LIMIT = 1e12
POSITION_LIMIT = 1e100  # past it, products of coordinates (areas, their squares) overflow float64


def usable_uvs(UV: np.ndarray) -> np.ndarray:
    """(k,) bool: rows of ``UV`` (k, 2) that are finite and within ``UV_LIMIT``."""
    with np.errstate(invalid="ignore"):
        return (np.abs(UV) <= UV_LIMIT).all(axis=1)


def _edge_columns(V: np.ndarray, F: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The edge vectors ``b - a`` and ``c - a`` of every face, one (m,) array per coordinate.

    Gathering a coordinate column at a time is 2-3x faster than gathering rows
    of ``V`` (measured: cross products of 1.3M faces 177 -> 87 ms).
    """
    cols = [np.ascontiguousarray(V[:, k]) for k in range(V.shape[1])]
    a = [c[F[:, 0]] for c in cols]
    return [c[F[:, 1]] - x for c, x in zip(cols, a)], [c[F[:, 2]] - x for c, x in zip(cols, a)]


def cross_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Unnormalised face normals ``(b - a) x (c - a)``.

    Parameters
    ----------
    V : (n, 3) float64
    F : (m, 3) int64

    Returns
    -------
    (m, 3) float64
        Length twice the face's area; zero for a degenerate face.
    """
    (x1, y1, z1), (x2, y2, z2) = _edge_columns(V, F)
    out = np.empty((len(F), 3))
    out[:, 0] = y1 * z2 - z1 * y2
    out[:, 1] = z1 * x2 - x1 * z2
    out[:, 2] = x1 * y2 - y1 * x2
    return out


def unit(v: np.ndarray) -> np.ndarray:
    """Vectors along the last axis of ``v`` scaled to length 1; zero vectors stay zero."""
    n = lengths(v)[..., None]
    return np.divide(v, n, out=np.zeros_like(v), where=n > 1e-300)


def lengths(v: np.ndarray) -> np.ndarray:
    """Euclidean lengths of the finite vectors along the last axis of ``v``, shape ``v.shape[:-1]``.

    The same bits as ``np.linalg.norm`` (summed as it sums them; by components for 3-vectors, 1.6x
    faster), except where squaring would overflow or underflow (components beyond about 1e150 or
    below 1e-150, which a file may hold: a normal of (1e300, 1e300, 1e300) has length 1.7e300, not
    inf): those are measured scaled by their largest component."""
    with np.errstate(over="ignore", under="ignore"):
        if v.shape[-1] == 3:
            x, y, z = v[..., 0], v[..., 1], v[..., 2]
            n = np.sqrt((x * x + y * y) + z * z)
        else:
            n = np.linalg.norm(v, axis=-1)
    risky = ~((n > 1e-150) & (n < 1e150))
    if risky.any():
        w = v[risky]
        s = np.abs(w).max(axis=-1)
        n[risky] = np.where(s > 0, s * np.linalg.norm(w / np.where(s > 0, s, 1.0)[..., None], axis=-1), 0.0)
    return n


def group_normals(labels: np.ndarray, count: int, normals: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """(count, 3) unit weighted sum of the ``normals`` (m, 3) of each group ``labels`` (m,) in
    0..count-1 (a chart's area-weighted mean normal); zero where they cancel or a group is empty."""
    return unit(np.column_stack([np.bincount(labels, weights=normals[:, k] * weights, minlength=count)
                                 for k in range(3)]))


def face_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(m, 3) float64 unit face normals (counter-clockwise corners face the
    viewer); zero for a degenerate face. Same convention as libigl's
    ``per_face_normals`` up to the zero rows."""
    return unit(cross_normals(V, F))


def double_areas(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Twice the area of every face.

    Parameters
    ----------
    V : (n, 2) or (n, 3) float64
    F : (m, 3) int64

    Returns
    -------
    (m,) float64
        Signed for 2-D input (counter-clockwise positive), non-negative for 3-D.
    """
    e1, e2 = _edge_columns(V, F)
    if V.shape[1] == 2:
        return e1[0] * e2[1] - e1[1] * e2[0]
    (x1, y1, z1), (x2, y2, z2) = e1, e2
    x, y, z = y1 * z2 - z1 * y2, z1 * x2 - x1 * z2, x1 * y2 - y1 * x2
    return np.sqrt((x * x + z * z) + y * y)  # np.einsum("ij,ij->i")'s order: areas keep their last bit


def face_areas(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(m,) float64 face areas (signed for 2-D ``V``, as :func:`double_areas`)."""
    return 0.5 * double_areas(V, F)


def bounds(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Column-wise minimum and maximum (d,) of ``X`` (k, d), k > 0.

    One column at a time: numpy reduces a narrow (k, 3) array along axis 0
    about five times slower than its columns one by one (measured: 66 ms
    against 13 ms at k = 655k); below a few thousand rows one call per
    reduction costs less (a chart of a few faces is measured thousands of times).
    """
    if len(X) < 4096:
        return X.min(axis=0), X.max(axis=0)
    return (np.array([X[:, j].min() for j in range(X.shape[1])]),
            np.array([X[:, j].max() for j in range(X.shape[1])]))


def bbox_diagonal(X: np.ndarray) -> float:
    """Length of the bounding-box diagonal of the rows of ``X`` (k, d); 0 when empty."""
    if len(X) == 0:
        return 0.0
    lo, hi = bounds(X)
    return float(np.linalg.norm(hi - lo))


def used_uv_bounds(UV: np.ndarray, FUV: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """Bounds of the UVs that faces use, and whether they lie in the unit square.

    Parameters
    ----------
    UV : (k, 2) float64
    FUV : (m, 3) int64

    Returns
    -------
    lo, hi : (2,) float64
        Bounds of the used usable UVs (:func:`usable_uvs`; zeros when there are none).
    inside_unit_square : bool
        True when there is at least one used UV and every used UV is usable
        and in ``[0, 1]^2``. A NaN, infinite or out-of-range UV is never inside.
    """
    used = np.zeros(len(UV), dtype=bool)
    used[FUV.ravel()] = True
    values = UV[used]
    finite = usable_uvs(values)
    good = values[finite]
    if len(good) == 0:
        return np.zeros(2), np.zeros(2), False
    lo, hi = bounds(good)
    inside = bool(finite.all() and (lo >= 0).all() and (hi <= 1).all())
    return lo, hi, inside


def stretch_l2(s1: np.ndarray, s2: np.ndarray, weights: np.ndarray) -> float:
    """Sander et al. 2001's L2 stretch, ``sqrt(sum w (s1^2 + s2^2) / 2 / sum w)``.

    Parameters
    ----------
    s1, s2 : (k,) float64
        Singular values of each face's UV -> surface Jacobian (already scaled
        to one density).
    weights : (k,) float64
        3D face areas.
    """
    return float(np.sqrt(np.sum(weights * (s1**2 + s2**2) / 2) / np.sum(weights)))


def used_vertices(F: np.ndarray, n: int) -> np.ndarray:
    """(n,) bool: vertices some face uses (O(n + m), no sort; ``np.unique`` would
    also load ``numpy.ma``, 25 ms of ``uvtool info``'s start)."""
    mask = np.zeros(n, dtype=bool)
    mask[F.ravel()] = True
    return mask


STACKED_LAYERS = 4.0  # faces covering more than this many times a frame's area in all: looked at for copies


def stacked_copies(UV: np.ndarray, FUV: np.ndarray, frame_area: float) -> tuple[np.ndarray, np.ndarray] | None:
    """The faces ``FUV`` (k, 3) grouped by their UV corners, exactly equal and in the same order,
    when their UV areas add up to more than :data:`STACKED_LAYERS` times ``frame_area`` (a mesh
    whose faces all take the whole texture, or parts sharing one set of UVs: rasterisers then
    draw each set once); None otherwise, or when no two are copies.

    Returns
    -------
    first : (u,) int64
        One face (the first) of each set, as rows of ``FUV``.
    copy_of : (k,) int64
        The set of every face.
    """
    if not len(FUV) or not np.abs(double_areas(UV, FUV)).sum() / 2 > STACKED_LAYERS * frame_area:
        return None
    from .grouping import weld_exact

    first, copy_of = weld_exact(np.column_stack([UV[FUV[:, 0]], UV[FUV[:, 1]], UV[FUV[:, 2]]]))
    return (first, copy_of) if len(first) < len(FUV) else None
