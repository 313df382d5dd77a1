"""Pinhole cameras for the software renderer, in the OpenGL conventions.

World space is glTF's: +Y up, a model faces +Z. A :class:`Camera` looks from
``eye`` at ``target`` with a vertical field of view ``fov`` (degrees); its
view matrix is ``lookAt`` and its projection OpenGL's ``perspective``
(clip ``w`` is the distance in front of the eye). Pixel ``(i, j)`` has its
centre at ``x = i + 0.5`` from the left and ``y = j + 0.5`` from the top.

Named views (:data:`VIEWS`) place the eye on a direction from the centre of
the mesh's bounding box at the distance where its bounding sphere fills the
narrower field of view, as the three.js reference scene does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import MeshDataError

__all__ = ["VIEWS", "Camera", "fit_camera", "look_at", "perspective"]

# name -> (direction from the target to the eye, up vector)
VIEWS = {
    "iso": ((1.0, 0.8, 1.3), (0.0, 1.0, 0.0)),
    "front": ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
    "back": ((0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),
    "left": ((-1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    "right": ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    "top": ((0.0, 1.0, 0.0), (0.0, 0.0, -1.0)),
    "bottom": ((0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
}


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v)
    if not n > 0 or not np.isfinite(n):
        raise MeshDataError(f"a camera direction must be a finite non-zero vector, got {v.tolist()}")
    return v / n


def look_at(eye, target, up) -> np.ndarray:
    """(4, 4) view matrix: world to eye space (the eye looks down its -Z)."""
    eye = np.asarray(eye, dtype=np.float64)
    f = _unit(np.asarray(target, dtype=np.float64) - eye)
    s = np.cross(f, _unit(up))
    if np.linalg.norm(s) < 1e-9:  # looking along up: any perpendicular up will do
        s = np.cross(f, (1.0, 0.0, 0.0) if abs(f[0]) < 0.9 else (0.0, 0.0, 1.0))
    s = _unit(s)
    u = np.cross(s, f)
    M = np.eye(4)
    M[0, :3], M[1, :3], M[2, :3] = s, u, -f
    M[:3, 3] = -M[:3, :3] @ eye
    return M


def perspective(fov_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """(4, 4) OpenGL perspective projection (vertical field of view in degrees)."""
    t = 1.0 / math.tan(math.radians(fov_deg) / 2)
    P = np.zeros((4, 4))
    P[0, 0], P[1, 1] = t / aspect, t
    P[2, 2], P[2, 3] = (far + near) / (near - far), 2 * far * near / (near - far)
    P[3, 2] = -1.0
    return P


@dataclass(frozen=True)
class Camera:
    """A pinhole camera and the picture it takes.

    Attributes
    ----------
    eye, target, up : (3,) float
    fov : float
        Vertical field of view, degrees.
    width, height : int
        Picture size in pixels.
    near, far : float
        Clip distances in front of the eye.
    """

    eye: tuple
    target: tuple
    up: tuple = (0.0, 1.0, 0.0)
    fov: float = 35.0
    width: int = 512
    height: int = 512
    near: float = 0.01
    far: float = 1000.0

    def __post_init__(self):
        if not 0.1 <= self.fov <= 170:
            raise MeshDataError(f"the field of view must be within 0.1..170 degrees, got {self.fov}")
        if not 0 < self.near < self.far:
            raise MeshDataError("the camera needs 0 < near < far")

    @property
    def view(self) -> np.ndarray:
        return look_at(self.eye, self.target, self.up)

    @property
    def projection(self) -> np.ndarray:
        return perspective(self.fov, self.width / self.height, self.near, self.far)

    def clip_coordinates(self, V: np.ndarray) -> np.ndarray:
        """(n, 4) homogeneous clip coordinates of world points ``V`` (n, 3)."""
        M = self.projection @ self.view
        return np.asarray(V, dtype=np.float64) @ M[:, :3].T + M[:, 3]

    def rays(self) -> np.ndarray:
        """(height, width, 3) unit world directions through the pixel centres."""
        view = self.view
        t = math.tan(math.radians(self.fov) / 2)
        x = ((np.arange(self.width) + 0.5) / self.width * 2 - 1) * t * self.width / self.height
        y = (1 - (np.arange(self.height) + 0.5) / self.height * 2) * t
        d = (x[None, :, None] * view[0, :3] + y[:, None, None] * view[1, :3] - view[2, :3])
        return d / np.linalg.norm(d, axis=2, keepdims=True)

    def orbit(self, degrees: float) -> Camera:
        """The camera turned about the vertical (+Y) axis through the target."""
        a = math.radians(degrees)
        c, s = math.cos(a), math.sin(a)
        R = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
        target = np.asarray(self.target, dtype=np.float64)
        eye = target + R @ (np.asarray(self.eye, dtype=np.float64) - target)
        up = R @ np.asarray(self.up, dtype=np.float64)
        return Camera(tuple(eye), self.target, tuple(up), self.fov, self.width, self.height, self.near, self.far)


def fit_camera(V: np.ndarray, view: str = "iso", width: int = 512, height: int = 512, fov: float = 35.0,
               eye=None, target=None) -> Camera:
    """A camera on a named view that frames the points ``V`` (n, 3), or one at
    ``eye`` looking at ``target`` (default: the centre of ``V``'s bounding box).

    Raises
    ------
    MeshDataError
        For an unknown view name.
    """
    lo, hi = (V.min(axis=0), V.max(axis=0)) if len(V) else (np.zeros(3), np.zeros(3))
    centre = (lo + hi) / 2
    r = max(float(np.linalg.norm(hi - lo)) / 2, 1e-9)
    target = centre if target is None else np.asarray(target, dtype=np.float64)
    if eye is None:
        if view not in VIEWS:
            raise MeshDataError(f"unknown view {view!r} (one of: {', '.join(VIEWS)})")
        direction, up = VIEWS[view]
        half = math.radians(fov) / 2
        half = min(half, math.atan(math.tan(half) * width / height))
        distance = r / math.sin(half)
        eye = target + _unit(direction) * distance
    else:
        up = VIEWS["front"][1]
        eye = np.asarray(eye, dtype=np.float64)
    reach = float(np.linalg.norm(np.asarray(eye) - target)) + r
    return Camera(tuple(map(float, eye)), tuple(map(float, target)), up, fov, width, height,
                  near=reach / 1e4, far=reach * 4)
