"""Environment maps: equirectangular pictures and cube maps, looked up by direction.

* **Equirectangular** (2:1), three.js's convention: a direction ``d`` (+Y up)
  has ``u = atan2(d_z, d_x) / 2π + 1/2`` and ``v = asin(d_y) / π + 1/2``
  (``v = 1``, the top row, straight up).
* **Cube maps** in the OpenGL face order and orientation
  (:mod:`uvtool.projection.cubemap`, the table ``project cubemap`` uses):
  six square faces +X, -X, +Y, -Y, +Z, -Z, ``t`` running down each face
  image. Stored as one horizontal cross (4:3), a 3 x 2 sheet (3:2), or six
  files named by a ``{face}`` pattern (px, nx, py, ny, pz, nz).

Lookups are filtered as textures are (:mod:`uvtool.pictures.sampling`):
bilinear on a mip chain, at the level where one texel spans the angle the
lookup covers (an output texel, a pixel), so a conversion to a smaller map
averages instead of aliasing. The level comes from angles, not from screen
differences of map coordinates: those are meaningless across an
equirectangular map's poles, where neighbouring directions differ by half a
turn in longitude. Faces of a cube map are clamped at their edges.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from ..errors import MeshDataError
from ..mesh import CLAMP_TO_EDGE, REPEAT
from ..projection.cubemap import LAYOUTS, face_coords, face_directions, face_of
from .sampling import MipTexture, lookup

__all__ = [
    "FACE_FILES",
    "EnvMap",
    "cube_sheet",
    "envmap_from_pixels",
    "equirect_directions",
    "equirect_uv",
    "face_paths",
    "to_cube",
    "to_equirect",
]

FACE_FILES = ("px", "nx", "py", "ny", "pz", "nz")


def equirect_uv(D: np.ndarray) -> np.ndarray:
    """(n, 2) equirectangular ``(u, v)`` of directions ``D`` (n, 3), any length."""
    D = np.asarray(D, dtype=np.float64)
    n = np.linalg.norm(D, axis=1)
    y = np.clip(D[:, 1] / np.where(n > 0, n, 1), -1, 1)
    return np.column_stack([np.arctan2(D[:, 2], D[:, 0]) / (2 * np.pi) + 0.5, np.arcsin(y) / np.pi + 0.5])


def equirect_directions(uv: np.ndarray) -> np.ndarray:
    """(n, 3) unit directions of equirectangular ``(u, v)`` (n, 2)."""
    phi = (uv[:, 0] - 0.5) * 2 * np.pi
    theta = (uv[:, 1] - 0.5) * np.pi
    return np.column_stack([np.cos(theta) * np.cos(phi), np.sin(theta), np.cos(theta) * np.sin(phi)])


@dataclass(frozen=True)
class EnvMap:
    """An environment: an equirectangular texture, or six cube faces.

    Attributes
    ----------
    kind : str
        ``equirect`` or ``cube``.
    textures : tuple of MipTexture
        One (equirect, linear RGB) or six (faces in OpenGL order).
    """

    kind: str
    textures: tuple

    @property
    def levels(self) -> int:
        return len(self.textures[0].widths)

    def sample(self, D: np.ndarray, lod: np.ndarray | None = None) -> np.ndarray:
        """(n, 3) linear colour seen along directions ``D`` (n, 3).

        ``lod`` (n,) asks for a level (an output texel's size, a blurred
        reflection on a rough surface); without it, level 0 bilinear.
        """
        D = np.asarray(D, dtype=np.float64)
        out = np.zeros((len(D), 3))
        if self.kind == "equirect":
            parts = [(np.arange(len(D)), self.textures[0], equirect_uv(D))]
        else:
            face = face_of(D)
            parts = []
            for k in range(6):
                rows = np.flatnonzero(face == k)
                if len(rows):
                    st = face_coords(D[rows], np.full(len(rows), k))
                    parts.append((rows, self.textures[k], np.column_stack([st[:, 0], 1 - st[:, 1]])))
        for rows, tex, uv in parts:
            J = np.zeros((len(rows), 4))  # a footprint of 2^lod texels along u and v
            if lod is not None:
                scale = np.exp2(np.asarray(lod, dtype=np.float64)[rows])
                J[:, 0], J[:, 3] = scale / tex.widths[0], scale / tex.heights[0]
            values, _ = lookup(tex, uv, J, "trilinear")
            out[rows] = values[:, :3]
        return out

    @property
    def texel_angle(self) -> float:
        """Angle (radians) one texel of level 0 spans: latitude per row of an
        equirectangular map, at a cube face's centre for a cube map."""
        tex = self.textures[0]
        return math.pi / tex.heights[0] if self.kind == "equirect" else (math.pi / 2) / tex.widths[0]

    def sample_at(self, D: np.ndarray, angle: float) -> np.ndarray:
        """(n, 3) colours along ``D`` (n, 3) for lookups that each cover ``angle``
        radians (a pixel, an output texel): trilinear at the level where a texel
        spans that angle."""
        lod = math.log2(max(angle / self.texel_angle, 1.0))
        return self.sample(D, lod=np.full(len(D), lod))


def _check_square_faces(faces):
    sizes = {f.shape[:2] for f in faces}
    if len(sizes) != 1 or next(iter(sizes))[0] != next(iter(sizes))[1]:
        raise MeshDataError(f"cube map faces must be square and of one size, got {sorted(sizes)}")


def envmap_from_pixels(pixels, layout: str | None = None) -> EnvMap:
    """An :class:`EnvMap` from sRGB uint8 pictures (row 0 on top).

    Parameters
    ----------
    pixels : (h, w, c) uint8 or list of six (s, s, c) uint8 faces
    layout : str or None
        ``equirect``, ``cross`` or ``3x2``; None guesses from the aspect
        ratio (2:1 equirect, 4:3 cross, 3:2 3x2).

    Raises
    ------
    MeshDataError
        If the picture fits no layout.
    """
    if isinstance(pixels, (list, tuple)):
        if len(pixels) != 6:
            raise MeshDataError(f"a cube map has six faces, got {len(pixels)}")
        _check_square_faces(pixels)
        faces = list(pixels)
    else:
        h, w = pixels.shape[:2]
        if layout is None:
            layout = {(2, 1): "equirect", (4, 3): "cross", (3, 2): "3x2"}.get(
                next(((a, b) for a, b in ((2, 1), (4, 3), (3, 2)) if w * b == h * a), None))
        if layout is None:
            raise MeshDataError(f"an environment map is a 2:1 equirectangular picture, a 4:3 cross or a 3:2 sheet "
                                f"of cube faces; this one is {w}x{h}")
        if layout == "equirect":
            return EnvMap("equirect", (MipTexture.from_pixels(pixels[..., :3], (REPEAT, CLAMP_TO_EDGE)),))
        if layout not in LAYOUTS:
            raise MeshDataError(f"unknown environment layout {layout!r}")
        (cols, rows), cells = LAYOUTS[layout]
        if w * rows != h * cols:
            raise MeshDataError(f"a {layout} cube map is {cols}:{rows}; this one is {w}x{h}")
        s = w // cols
        faces = [pixels[r * s:(r + 1) * s, c * s:(c + 1) * s] for c, r in cells]
    return EnvMap("cube", tuple(MipTexture.from_pixels(f[..., :3], (CLAMP_TO_EDGE, CLAMP_TO_EDGE)) for f in faces))


def to_cube(env: EnvMap, size: int) -> list[np.ndarray]:
    """Six (size, size, 3) linear faces, OpenGL order, sampled at the texel centres."""
    t = (np.arange(size) + 0.5) / size
    s_grid, t_grid = np.meshgrid(t, t)  # rows: t (down the face), columns: s
    st = np.column_stack([s_grid.ravel(), t_grid.ravel()])
    faces = []
    for k in range(6):
        D = face_directions(np.full(len(st), k), st)
        faces.append(env.sample_at(D, (math.pi / 2) / size).reshape(size, size, 3))
    return faces


def to_equirect(env: EnvMap, width: int) -> np.ndarray:
    """A (width/2, width, 3) linear equirectangular picture sampled at the texel centres."""
    h = width // 2
    u = (np.arange(width) + 0.5) / width
    v = 1 - (np.arange(h) + 0.5) / h
    uu, vv = np.meshgrid(u, v)
    D = equirect_directions(np.column_stack([uu.ravel(), vv.ravel()]))
    return env.sample_at(D, math.pi / h).reshape(h, width, 3)


def cube_sheet(faces: list[np.ndarray], layout: str = "cross") -> np.ndarray:
    """The six faces placed in one picture (empty cells black)."""
    (cols, rows), cells = LAYOUTS[layout]
    s = faces[0].shape[0]
    out = np.zeros((rows * s, cols * s, faces[0].shape[2]), dtype=faces[0].dtype)
    for f, (c, r) in zip(faces, cells):
        out[r * s:(r + 1) * s, c * s:(c + 1) * s] = f
    return out


def face_paths(pattern: str) -> list[str]:
    """The six file names of a ``{face}`` pattern, OpenGL order."""
    if "{face}" not in pattern:
        raise MeshDataError(f"six cube faces need a file pattern with {{face}}, got {os.path.basename(pattern)!r}")
    return [pattern.replace("{face}", name) for name in FACE_FILES]
