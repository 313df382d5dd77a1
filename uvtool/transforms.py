"""Texture-coordinate transforms: 3x3 affine/projective matrices on UVs and
KHR_texture_transform.

Matrices act on homogeneous column vectors ``(u, v, 1)`` in uvtool's UV space
(origin bottom-left). KHR_texture_transform is defined in glTF's UV space
(origin top-left, ``v`` down): there ``M = T(offset) R(rotation) S(scale)`` with
``R = [[cos r, sin r], [-sin r, cos r]]``, the matrix three.js, Babylon.js and
Blender implement (the GLSL listing in the extension's README has the sign of
the sines swapped; KhronosGroup/glTF#1563).
"""

from __future__ import annotations

import math

import numpy as np

from .errors import MeshDataError
from .mesh import TextureTransform

__all__ = [
    "FLIP_V",
    "khr_matrix",
    "khr_matrix_uv",
    "apply_matrix",
    "affine_matrix",
    "as_texture_transform",
    "parse_transform",
    "fit_matrix",
]

# Maps uvtool UVs (bottom-left origin) to glTF UVs (top-left origin) and back: its own inverse.
FLIP_V = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 1.0], [0.0, 0.0, 1.0]])


def khr_matrix(t: TextureTransform) -> np.ndarray:
    """(3, 3) float64 matrix of a KHR_texture_transform, in glTF UV space."""
    c, s = math.cos(t.rotation), math.sin(t.rotation)
    T = np.array([[1.0, 0.0, t.offset[0]], [0.0, 1.0, t.offset[1]], [0.0, 0.0, 1.0]])
    R = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    S = np.diag([t.scale[0], t.scale[1], 1.0])
    return T @ R @ S


def khr_matrix_uv(t: TextureTransform) -> np.ndarray:
    """(3, 3) matrix of a KHR_texture_transform expressed in uvtool's UV space."""
    return FLIP_V @ khr_matrix(t) @ FLIP_V


def apply_matrix(UV: np.ndarray, M: np.ndarray) -> np.ndarray:
    """Apply a 3x3 affine or projective matrix to UVs.

    Parameters
    ----------
    UV : (k, 2) float64
    M : (3, 3) float64

    Returns
    -------
    (k, 2) float64

    Raises
    ------
    MeshDataError
        If a projective matrix sends a coordinate to infinity (w == 0) or
        behind the projection (w changes sign across the UVs).
    """
    M = np.asarray(M, dtype=np.float64)
    H = np.column_stack([UV, np.ones(len(UV))]) @ M.T
    w = H[:, 2]
    if len(w) and (np.any(np.abs(w) < 1e-12) or (w.min() < 0 < w.max())):
        raise MeshDataError("the projective transform sends some UVs to infinity (w = 0 between them)")
    return H[:, :2] / w[:, None]


def affine_matrix(scale=(1.0, 1.0), offset=(0.0, 0.0), rotate_deg: float = 0.0) -> np.ndarray:
    """(3, 3) matrix ``T(offset) R(rotate) S(scale)`` in uvtool's UV space, the
    rotation counter-clockwise (v up) about the origin."""
    r = math.radians(rotate_deg)
    c, s = math.cos(r), math.sin(r)
    return (
        np.array([[1.0, 0.0, offset[0]], [0.0, 1.0, offset[1]], [0.0, 0.0, 1.0]])
        @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        @ np.diag([scale[0], scale[1], 1.0])
    )


def as_texture_transform(M: np.ndarray) -> TextureTransform:
    """Express an affine matrix in uvtool UV space as a KHR_texture_transform.

    Raises
    ------
    MeshDataError
        If ``M`` is projective, or shears (KHR_texture_transform holds only
        offset, rotation and axis scales).
    """
    M = np.asarray(M, dtype=np.float64)
    if not np.allclose(M[2], [0.0, 0.0, 1.0]):
        raise MeshDataError("KHR_texture_transform cannot hold a projective matrix; apply it to the UVs instead")
    G = FLIP_V @ M @ FLIP_V  # in glTF space: G = T R S
    A = G[:2, :2]
    sx = math.hypot(A[0, 0], A[1, 0])
    if sx == 0:
        raise MeshDataError("the transform collapses UVs (zero scale)")
    c, s = A[0, 0] / sx, -A[1, 0] / sx
    sy = s * A[0, 1] + c * A[1, 1]
    t = TextureTransform(offset=(float(G[0, 2]), float(G[1, 2])), rotation=math.atan2(s, c), scale=(sx, float(sy)))
    if not np.allclose(khr_matrix(t), G, atol=1e-9 * max(1.0, np.abs(G).max())):
        raise MeshDataError("KHR_texture_transform cannot hold a shear; apply the transform to the UVs instead")
    return t


def parse_transform(text: str) -> np.ndarray:
    """Parse ``--transform``: nine numbers (a 3x3 matrix, row by row, separated
    by commas or spaces), or ``scale=SX[,SY] offset=OX,OY rotate=DEG`` in any
    order and subset, composed as ``T(offset) R(rotate) S(scale)``.

    Examples
    --------
    >>> parse_transform("scale=10 offset=-4.5,-4.5")[0].tolist()
    [10.0, 0.0, -4.5]
    """
    text = text.strip()
    if "=" not in text:
        try:
            values = [float(t) for t in text.replace(",", " ").split()]
        except ValueError:
            values = []
        if len(values) != 9 or not all(map(math.isfinite, values)):
            raise MeshDataError(f"a transform needs 9 numbers (a 3x3 matrix) or scale=/offset=/rotate=, got {text!r}")
        M = np.array(values).reshape(3, 3)
        if abs(np.linalg.det(M)) < 1e-300:
            raise MeshDataError("the transform matrix is singular")
        return M
    parts = {"scale": (1.0, 1.0), "offset": (0.0, 0.0), "rotate": (0.0,)}
    for item in text.split():
        key, _, value = item.partition("=")
        if key not in parts:
            raise MeshDataError(f"unknown transform part {key!r} (use scale=, offset=, rotate=)")
        try:
            nums = tuple(float(x) for x in value.split(","))
        except ValueError:
            raise MeshDataError(f"transform {key}= needs numbers, got {value!r}") from None
        want = 1 if key == "rotate" else 2
        if key == "scale" and len(nums) == 1:
            nums = nums * 2
        if len(nums) != want or not all(map(math.isfinite, nums)):
            raise MeshDataError(f"transform {key}= needs {want} number(s), got {value!r}")
        parts[key] = nums
    if 0.0 in parts["scale"]:
        raise MeshDataError("transform scale= must not be zero")
    return affine_matrix(parts["scale"], parts["offset"], parts["rotate"][0])


def fit_matrix(UV: np.ndarray) -> np.ndarray:
    """The similarity that maps the bounding box of ``UV`` (k, 2) into [0,1]^2,
    keeping the aspect ratio: the longer side spans [0, 1], the shorter one is
    centred.

    Raises
    ------
    MeshDataError
        If all UVs coincide (nothing to fit).
    """
    lo, hi = UV.min(axis=0), UV.max(axis=0)
    size = float((hi - lo).max())
    if not size > 0:
        raise MeshDataError("all UVs coincide: fitting has nothing to scale")
    s = 1.0 / size
    offset = -lo * s + (1.0 - (hi - lo) * s) / 2
    return np.array([[s, 0.0, offset[0]], [0.0, s, offset[1]], [0.0, 0.0, 1.0]])
