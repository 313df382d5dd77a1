"""Shading for the software renderer: Lambert + normalised Blinn-Phong, shadow maps.

All in linear light, one white directional light of radiance 1 plus a
hemisphere ambient (sky 0.4 above, ground 0.15 below, blended by ``n·up``):

* diffuse ``base (1 − metallic) max(n·l, 0)``;
* specular ``F0 (s + 8) / 8 (n·h)^s max(n·l, 0)`` with ``h`` the half vector,
  ``F0 = mix(0.04, base, metallic)`` and the exponent from glTF's
  roughness, ``s = 2 / α² − 2`` with ``α = roughness²`` (clamped to 1..2048);
* ambient ``hemisphere · (base (1 − metallic) + F0 / 2) · occlusion``;
* an environment map adds its colour along the reflected view ray, times
  Schlick's Fresnel term and ``(1 − roughness)²``, looked up at a mip level
  growing with roughness.

**Shadow maps**: the scene's depth seen from the light (an orthographic view
along it covering the bounding sphere). A point is lit where its own depth
minus a bias is not behind the map's. The bias grows with the slope,
``(1 + 2 tan θ)`` map texels (θ between normal and light, capped at 10
texels), and percentage-closer filtering averages the comparison over a 3 x 3
block of texels with bilinear weights (soft, unaliased edges).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from ..threads import over_rows
from .camera import look_at
from .zbuffer import rasterize_clip

__all__ = ["GROUND", "SKY", "ShadowMap", "blinn_phong", "schlick", "shadow_map", "unit_rows"]

SKY, GROUND = 0.4, 0.15
UP = np.array([0.0, 1.0, 0.0])


def unit_rows(X: np.ndarray) -> np.ndarray:
    """Rows of ``X`` (n, 3) scaled to unit length (zero rows stay zero)."""
    n = np.sqrt(np.einsum("ij,ij->i", X, X))
    return X / np.where(n > 0, n, 1.0)[:, None]


def schlick(F0: np.ndarray, cos: np.ndarray) -> np.ndarray:
    """(n, 3) Schlick's Fresnel approximation for reflectance ``F0`` (n, 3) at ``cos`` (n,)."""
    return F0 + (1 - F0) * (1 - np.clip(cos, 0, 1))[:, None] ** 5


def blinn_phong(base, metallic, roughness, N, L, Vd, lit, occlusion) -> np.ndarray:
    """(n, 3) linear colour of surface points.

    Parameters
    ----------
    base : (n, 3) linear base colour
    metallic, roughness : (n,)
    N : (n, 3) unit shading normals (facing the viewer)
    L : (3,) unit direction towards the light
    Vd : (n, 3) unit directions towards the eye
    lit : (n,) fraction of the light reaching the point (shadows)
    occlusion : (n,) ambient occlusion (1: open)
    """
    ndl = np.clip(N @ L, 0, None)
    H = unit_rows(Vd + L)
    ndh = np.clip(np.einsum("ij,ij->i", N, H), 0, None)
    alpha = np.maximum(roughness, 1e-3) ** 2
    s = np.clip(2 / alpha ** 2 - 2, 1, 2048)
    F0 = 0.04 + (base - 0.04) * metallic[:, None]
    diffuse = base * (1 - metallic)[:, None]
    spec = F0 * ((s + 8) / 8 * ndh ** s)[:, None]
    hemi = GROUND + (SKY - GROUND) * (0.5 + 0.5 * N[:, 1])
    direct = (diffuse + spec) * (ndl * lit)[:, None]
    ambient = (diffuse + F0 / 2) * (hemi * occlusion)[:, None]
    return direct + ambient


@dataclass(frozen=True)
class ShadowMap:
    """Depth of the scene seen from a directional light.

    Attributes
    ----------
    matrix : (4, 4) world to the light's clip space (orthographic, ``w = 1``)
    depth : (s, s) float64 nearest ``z`` per texel (+inf: nothing)
    texel_depth : float
        One texel's width in depth units (for the bias).
    """

    matrix: np.ndarray
    depth: np.ndarray
    texel_depth: float

    def lit(self, P: np.ndarray, N: np.ndarray, L: np.ndarray) -> np.ndarray:
        """(n,) fraction of the light reaching points ``P`` (n, 3) with normals ``N``."""
        C = P @ self.matrix[:3, :3].T + self.matrix[:3, 3]
        s = self.depth.shape[0]
        x = (C[:, 0] * 0.5 + 0.5) * s - 0.5
        y = (0.5 - C[:, 1] * 0.5) * s - 0.5
        cos = np.clip(N @ L, 1e-3, 1.0)
        tan = np.sqrt(1 - cos ** 2) / cos
        bias = self.texel_depth * np.minimum(1 + 2 * tan, 10.0)
        out = np.empty(len(P))
        z = C[:, 2] - bias
        over_rows(len(P), lambda lo, hi: _pcf(self.depth, x, y, z, out, lo, hi))
        return out


@numba.njit(cache=True, nogil=True)
def _pcf(depth, x, y, z, out, lo, hi):
    s = depth.shape[0]
    for n in range(lo, hi):
        x0, y0 = math.floor(x[n]), math.floor(y[n])
        fx, fy = x[n] - x0, y[n] - y0
        total = 0.0
        weight = 0.0
        # A 3x3 block of bilinear PCF taps = a 4x4 texel footprint with tent weights.
        for dj in range(-1, 3):
            wy = (1 - fy) if dj == -1 else (fy if dj == 2 else 1.0)
            for di in range(-1, 3):
                wx = (1 - fx) if di == -1 else (fx if di == 2 else 1.0)
                i = min(max(int(x0) + di, 0), s - 1)
                j = min(max(int(y0) + dj, 0), s - 1)
                w = wx * wy
                total += w * (1.0 if z[n] <= depth[j, i] else 0.0)
                weight += w
        out[n] = total / weight


def shadow_map(V: np.ndarray, F: np.ndarray, L: np.ndarray, size: int = 2048) -> ShadowMap:
    """Render the depth of triangles ``V[F]`` seen along ``-L`` (L: unit, towards the light)."""
    lo, hi = V.min(axis=0), V.max(axis=0)
    centre = (lo + hi) / 2
    r = max(float(np.linalg.norm(hi - lo)) / 2, 1e-9) * 1.01
    view = look_at(centre + 2 * r * L, centre, UP if abs(L[1]) < 0.99 else (0.0, 0.0, 1.0))
    proj = np.array([[1 / r, 0, 0, 0], [0, 1 / r, 0, 0], [0, 0, -1 / r, -2.0], [0, 0, 0, 1.0]])
    M = proj @ view
    C = V @ M[:, :3].T + M[:, 3]
    frags = rasterize_clip(C, F, size, size, near=0.0)
    return ShadowMap(M, frags.depth, 2.0 / size)
