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
bounding-box diagonal); a ray leaving below the face's plane counts as
occluded without being traced (the face itself blocks it). The rays are made,
traced (Embree's packet queries, :mod:`uvtool.texture.embree`) and counted in
one numba kernel, a chunk of points per thread.
"""

from __future__ import annotations

import numba
import numpy as np

from ..geometry import bbox_diagonal
from ..threads import thread_pool
from . import embree

__all__ = ["Occluder", "ambient_occlusion"]

GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0
CHUNK = 1 << 14  # points per kernel call: small enough that two threads share the work evenly
_LANES = 12  # float32 / uint32 fields of Embree's RTCRay


class Occluder:
    """An Embree scene of a mesh's triangles, answering "does this ray hit
    anything before ``distance``?" for rays made in :func:`ambient_occlusion`.

    Raises
    ------
    MeshDataError
        If Embree (embreex) is not installed.
    """

    def __init__(self, V: np.ndarray, F: np.ndarray):
        self.scene = embree.Scene(V, F)
        self.packet = embree.packet_function(self.scene.width)


def _aligned(shape: tuple[int, ...], dtype, align: int = 64) -> np.ndarray:
    """A zeroed array whose data starts on an ``align``-byte boundary (Embree's packets must be aligned)."""
    n = int(np.prod(shape)) * np.dtype(dtype).itemsize
    raw = np.zeros(n + align, np.uint8)
    start = -raw.ctypes.data % align
    return raw[start:start + n].view(dtype).reshape(shape)


@numba.njit(cache=True, nogil=True)
def _trace(packet, scene, P, N, G, offset, xi, rays, distance, free, ray, valid):  # pragma: no cover - numba
    """For each point p, ``free[p]`` = the fraction of its ``rays`` stratified
    cosine-weighted directions about ``N[p]`` that leave ``P[p]``, lifted by
    ``offset`` along ``G[p]`` turned to N's side, without a hit within ``distance``. ``ray`` (12, W) uint32 and ``valid`` (W,) int32 are the
    packet's aligned buffers (W lanes, SoA as in RTCRayW)."""
    W = valid.shape[0]
    turn = 2.0 * np.pi * ((np.arange(rays) * GOLDEN) % 1.0)  # azimuths before each point's rotation
    cos_turn, sin_turn = np.cos(turn), np.sin(turn)
    f = ray.view(np.float32)
    ray_ptr, valid_ptr = ray.ctypes.data, valid.ctypes.data
    for p in range(P.shape[0]):
        norm = 1.0 / np.sqrt(N[p, 0] * N[p, 0] + N[p, 1] * N[p, 1] + N[p, 2] * N[p, 2])
        n0, n1, n2 = N[p, 0] * norm, N[p, 1] * norm, N[p, 2] * norm
        side = offset if G[p, 0] * n0 + G[p, 1] * n1 + G[p, 2] * n2 >= 0.0 else -offset  # G on N's side
        g0, g1, g2 = G[p, 0] * side, G[p, 1] * side, G[p, 2] * side
        a0, a1 = (1.0, 0.0) if abs(n0) < 0.9 else (0.0, 1.0)  # T = N x a / |N x a|, B = N x T
        t0, t1, t2 = -n2 * a1, n2 * a0, n0 * a1 - n1 * a0
        norm = 1.0 / np.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
        t0, t1, t2 = t0 * norm, t1 * norm, t2 * norm
        b0, b1, b2 = n1 * t2 - n2 * t1, n2 * t0 - n0 * t2, n0 * t1 - n1 * t0
        o0, o1, o2 = P[p, 0] + g0, P[p, 1] + g1, P[p, 2] + g2
        c, s = np.cos(2.0 * np.pi * xi[p, 1]), np.sin(2.0 * np.pi * xi[p, 1])
        open_rays = 0
        for start in range(0, rays, W):
            traced = 0
            for k in range(W):
                i = start + k
                valid[k] = 0
                if i >= rays:
                    continue
                u1 = (i + xi[p, 0]) / rays
                r = np.sqrt(u1)  # azimuth 2π (i φ + ξ₂): the table's turned by the point's ξ₂
                x, y, z = r * (cos_turn[i] * c - sin_turn[i] * s), r * (sin_turn[i] * c + cos_turn[i] * s), np.sqrt(max(1.0 - u1, 0.0))
                dx = x * t0 + y * b0 + z * n0
                dy = x * t1 + y * b1 + z * n1
                dz = x * t2 + y * b2 + z * n2
                if dx * g0 + dy * g1 + dz * g2 <= 0.0:
                    continue  # into the face: occluded
                f[0, k], f[1, k], f[2, k], f[3, k] = o0, o1, o2, 0.0
                f[4, k], f[5, k], f[6, k], f[7, k] = dx, dy, dz, 0.0
                f[8, k] = distance
                ray[9, k], ray[10, k], ray[11, k] = 0xFFFFFFFF, 0, 0  # mask, id, flags
                valid[k] = -1
                traced += 1
            if traced:
                packet(valid_ptr, scene, ray_ptr, 0)
                for k in range(W):
                    if valid[k] and f[8, k] >= 0.0:  # a hit sets tfar to -inf
                        open_rays += 1
        free[p] = open_rays / rays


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
        Shading normals (the hemisphere's axis; any non-zero length).
    G : (k, 3) float64
        Unit geometric normals of the faces the points lie on (either side:
        turned to N's).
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
    P, N, G = (np.ascontiguousarray(a, dtype=np.float64) for a in (P, N, G))
    free = np.zeros(k)
    width = occluder.scene.width

    def trace(start: int) -> None:
        sl = slice(start, min(start + CHUNK, k))
        _trace(occluder.packet, occluder.scene.handle, P[sl], N[sl], G[sl], 1e-5 * diag, xi[sl], rays,
               np.float32(distance), free[sl], _aligned((_LANES, width), np.uint32), _aligned((width,), np.int32))

    starts = range(0, k, CHUNK)
    with thread_pool(len(starts)) as pool:  # the kernel drops the GIL
        list(pool.map(trace, starts))
    return free
