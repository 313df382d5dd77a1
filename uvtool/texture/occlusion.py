"""Ambient occlusion: the fraction of a cosine-weighted hemisphere of rays from a
surface point that leave without hitting the mesh within a distance.

With directions drawn with density ``cos θ / π`` about the shading normal,
the fraction of unoccluded rays estimates ``(1/π) ∫ V(ω) cos θ dω``, the
ambient occlusion a glTF ``occlusionTexture`` holds (1: open, 0: enclosed).
Each sample gets ``rays`` directions on a Cranley-Patterson-rotated
stratified pattern (``u₁ = (i + ξ₁)/rays``, ``u₂ = frac(i φ + ξ₂)``, φ the
golden ratio) mapped to the disk and lifted to the hemisphere (Malley), so
estimates converge faster than with independent directions; ``ξ`` come from
a seeded generator, so a bake is reproducible.

Rays start a little above the surface along its geometric normal (1e-5 of the
bounding-box diagonal; a ray leaving below the face's plane hits the face and
counts as occluded). They are traced by Embree (the ``embreex`` package,
``pip install uvtool[ao]``): Intel's ray tracing kernels, far faster than a
BVH written here could be, and what trimesh uses when it is installed.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..errors import MeshDataError
from ..geometry import bbox_diagonal, unit

__all__ = ["Occluder", "ambient_occlusion"]

GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0
CHUNK = 1 << 20  # rays per Embree call


class Occluder:
    """An Embree scene of a mesh's triangles, answering "does this ray hit
    anything before ``distance``?".

    Raises
    ------
    MeshDataError
        If embreex is not installed.
    """

    def __init__(self, V: np.ndarray, F: np.ndarray):
        try:
            from embreex import mesh_construction, rtcore_scene
        except ImportError:
            raise MeshDataError("ambient occlusion traces rays with Embree: pip install 'uvtool[ao]' (embreex)") from None
        self.scene = rtcore_scene.EmbreeScene()
        self._mesh = mesh_construction.TriangleMesh(self.scene, np.ascontiguousarray(V[F], dtype=np.float32))
        self.scene.run(np.zeros((1, 3), np.float32), np.ones((1, 3), np.float32), query="OCCLUDED")  # build now

    def occluded(self, origins: np.ndarray, directions: np.ndarray, distance: float) -> np.ndarray:
        """(n,) bool: whether each ray hits a triangle within ``distance``."""
        dists = np.full(len(origins), distance, dtype=np.float32)
        hit = self.scene.run(np.ascontiguousarray(origins, np.float32), np.ascontiguousarray(directions, np.float32),
                             dists=dists, query="OCCLUDED")
        return np.asarray(hit) >= 0


def ambient_occlusion(occluder: Occluder, V: np.ndarray, P: np.ndarray, N: np.ndarray, G: np.ndarray, rays: int = 64,
                      distance: float | None = None, seed: int = 0) -> np.ndarray:
    """Ambient occlusion at surface points.

    Parameters
    ----------
    occluder : Occluder
        The scene the rays are traced against.
    V : (n, 3) float64
        The mesh's vertices (for its size: offsets and the default distance).
    P : (k, 3) float64
        Points on the surface.
    N : (k, 3) float64
        Unit shading normals (the hemisphere's axis).
    G : (k, 3) float64
        Unit geometric normals of the faces the points lie on, on N's side.
    rays : int
        Rays per point.
    distance : float, optional
        Hits further than this (mesh units) do not occlude; default the
        bounding-box diagonal.
    seed : int

    Returns
    -------
    (k,) float64 in [0, 1]
    """
    diag = bbox_diagonal(V) or 1.0
    distance = float(distance if distance is not None else diag)
    k = len(P)
    rng = np.random.default_rng(seed)
    xi = rng.random((k, 2))
    T = unit(np.cross(N, np.where(np.abs(N[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])))
    B = np.cross(N, T)
    origins = P + G * (1e-5 * diag)
    per_chunk = max(1, CHUNK // rays)
    i = np.arange(rays)

    def trace(start: int) -> np.ndarray:
        sl = slice(start, min(start + per_chunk, k))
        u1 = (i[None, :] + xi[sl, :1]) / rays  # (c, rays)
        u2 = (i[None, :] * GOLDEN + xi[sl, 1:]) % 1.0
        r, phi = np.sqrt(u1), 2.0 * np.pi * u2
        x, y, z = r * np.cos(phi), r * np.sin(phi), np.sqrt(np.maximum(1.0 - u1, 0.0))
        d = x[..., None] * T[sl, None] + y[..., None] * B[sl, None] + z[..., None] * N[sl, None]
        o = np.broadcast_to(origins[sl, None], d.shape)
        hit = occluder.occluded(o.reshape(-1, 3), d.reshape(-1, 3), distance).reshape(-1, rays)
        return 1.0 - hit.mean(axis=1)

    starts = range(0, k, per_chunk)
    with ThreadPoolExecutor(max_workers=min(len(starts), os.cpu_count() or 1) or 1) as pool:  # Embree drops the GIL
        return np.concatenate(list(pool.map(trace, starts))) if k else np.zeros(0)
