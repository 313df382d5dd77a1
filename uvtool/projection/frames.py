"""Axes, frames and centres for projections.

An axis ``a`` and a reference direction give a right-handed frame
``(e1, e2, a)``. Without an explicit up direction, ``e1`` is the coordinate
axis after the dominant one, cyclically: about ``y`` the frame is
``(z, x, y)``, about ``z`` ``(x, y, z)``, about ``x`` ``(y, z, x)``.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import MeshDataError
from ..geometry import bbox_diagonal, bounds, double_areas, used_vertices

__all__ = ["parse_axis", "frame", "default_up", "principal_axes", "center_of", "scale_of"]

_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
NEXT_AXIS = np.roll(np.eye(3), -1, axis=0)  # row k: the coordinate axis after axis k, cyclically


def parse_axis(axis, what: str = "axis") -> np.ndarray:
    """Unit vector from ``'x'``, ``'-y'``, a 3-sequence, or ``'X,Y,Z'`` text."""
    if isinstance(axis, str):
        key = axis.strip().lower()
        sign = -1.0 if key.startswith("-") else 1.0
        key = key.lstrip("+-")
        if key in _AXES:
            return sign * np.array(_AXES[key])
        try:
            axis = [float(t) for t in axis.split(",")]
        except ValueError:
            raise MeshDataError(f"{what} must be x, y, z (optionally signed) or X,Y,Z, got {axis!r}") from None
    a = np.asarray(axis, dtype=np.float64).ravel()
    if a.shape != (3,) or not np.isfinite(a).all() or np.linalg.norm(a) == 0:
        raise MeshDataError(f"{what} must be a finite non-zero 3-vector, got {axis!r}")
    return a / np.linalg.norm(a)


def frame(axis: np.ndarray, up: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(e1, e2) with (e1, e2, axis) right-handed; ``up`` (if given) becomes e2's direction."""
    if up is None:
        # e1 is the coordinate axis after the dominant one, cyclically (about y: z,
        # about z: x, about x: y), made perpendicular to the axis.
        ref = NEXT_AXIS[int(np.argmax(np.abs(axis)))]
        e1 = ref - axis * (ref @ axis)
        e1 /= np.linalg.norm(e1)
        return e1, _cross(axis, e1)
    e2 = up - axis * (up @ axis)
    if np.linalg.norm(e2) < 1e-9 * max(np.linalg.norm(up), 1e-300):
        raise MeshDataError("the up direction is parallel to the axis; give another up direction")
    e2 /= np.linalg.norm(e2)
    return _cross(e2, axis), e2


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross`` of two 3-vectors, the same products and differences (np.cross costs
    ~100 µs a call: a unwrap of 3,000 small parts frames ~18k charts)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def default_up(axis: np.ndarray) -> np.ndarray:
    """+v of a planar view along ``axis``: +y, or -z (+z) looking along +y (-y), so u is +x."""
    if abs(axis[1]) < 0.99:
        return np.array([0.0, 1.0, 0.0])
    return np.array([0.0, 0.0, -math.copysign(1.0, axis[1])])


def principal_axes(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Area-weighted principal axes of a surface.

    Returns
    -------
    centre : (3,) float64
        Area-weighted centroid (vertex mean if the area is zero).
    variances : (3,) float64
        Ascending.
    axes : (3, 3) float64
        Columns are the unit axes matching ``variances``.
    """
    area = double_areas(V, F)
    w = np.bincount(F.ravel(), weights=np.repeat(area, 3), minlength=len(V))
    if w.sum() <= 0:
        w = used_vertices(F, len(V)).astype(np.float64)
    w = w / w.sum()
    c = w @ V
    d = V - c
    cov = (d * w[:, None]).T @ d
    var, axes = np.linalg.eigh(cov)
    return c, var, axes


def center_of(V, F, center) -> np.ndarray:
    if center is None:
        lo, hi = bounds(V[used_vertices(F, len(V))])
        return (lo + hi) / 2
    c = np.asarray(center, dtype=np.float64).ravel()
    if c.shape != (3,) or not np.isfinite(c).all():
        raise MeshDataError(f"centre must be three finite numbers, got {center!r}")
    return c


def scale_of(V: np.ndarray) -> float:
    """The bounding-box diagonal of ``V``, or 1 where it is 0."""
    return bbox_diagonal(V) or 1.0
