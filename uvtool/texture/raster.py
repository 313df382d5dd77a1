"""Rasterising a UV layout: for every texel sample inside a face, the face and
its barycentric point, hence the 3D surface point a bake evaluates.

Samples: ``samples = s^2`` stratified points per texel at
``((i + (a + 0.5) / s) / W, (j + (b + 0.5) / s) / H)``; image row 0 is the top
(``v = 1`` edge), as images are stored. Where faces overlap in UV the last
one drawn wins. UVs are taken modulo nothing: texels outside [0,1]^2 are not
covered.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

__all__ = ["Samples", "rasterize"]


@dataclass(frozen=True)
class Samples:
    """Covered texel samples.

    Attributes
    ----------
    face : (h, w, s) int64, -1 where no face covers the sample
    bary : (h, w, s, 3) float64 barycentric coordinates in that face
    """

    face: np.ndarray
    bary: np.ndarray

    @property
    def coverage(self) -> np.ndarray:
        """(h, w) float64: fraction of each texel's samples that a face covers."""
        return (self.face >= 0).mean(axis=2)

    def interpolate(self, X: np.ndarray, FX: np.ndarray) -> np.ndarray:
        """(n, d) per-corner values ``X[FX]`` interpolated at the covered samples,
        in the order of ``face >= 0`` (row-major over texels, then samples)."""
        face = self.face.ravel()
        idx = np.flatnonzero(face >= 0)
        X = np.ascontiguousarray(X, dtype=np.float64)
        out = np.empty((len(idx), X.shape[1]))
        _interpolate(idx, face, self.bary.reshape(-1, 3), X, np.ascontiguousarray(FX, dtype=np.int64), out)
        return out


@numba.njit(cache=True, parallel=True)
def _interpolate(idx, face, bary, X, FX, out):
    for n in numba.prange(len(idx)):
        k = idx[n]
        f = face[k]
        for d in range(X.shape[1]):
            out[n, d] = (bary[k, 0] * X[FX[f, 0], d] + bary[k, 1] * X[FX[f, 1], d]
                         + bary[k, 2] * X[FX[f, 2], d])


@numba.njit(cache=True)
def _raster(T, W, H, s, face, bary):
    for f in range(T.shape[0]):
        x0, y0 = T[f, 0, 0] * W, (1.0 - T[f, 0, 1]) * H
        x1, y1 = T[f, 1, 0] * W, (1.0 - T[f, 1, 1]) * H
        x2, y2 = T[f, 2, 0] * W, (1.0 - T[f, 2, 1]) * H
        area = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)
        if area == 0.0 or not np.isfinite(area):
            continue
        i0 = max(int(np.floor(min(x0, x1, x2))), 0)
        i1 = min(int(np.floor(max(x0, x1, x2))), W - 1)
        j0 = max(int(np.floor(min(y0, y1, y2))), 0)
        j1 = min(int(np.floor(max(y0, y1, y2))), H - 1)
        tol = -1e-12 * abs(area)
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                for b in range(s):
                    for a in range(s):
                        px = i + (a + 0.5) / s
                        py = j + (b + 0.5) / s
                        w0 = ((x1 - px) * (y2 - py) - (y1 - py) * (x2 - px)) / area
                        w1 = ((x2 - px) * (y0 - py) - (y2 - py) * (x0 - px)) / area
                        w2 = 1.0 - w0 - w1
                        # Signed areas with the triangle's own orientation: inside when all three agree.
                        if w0 * abs(area) >= tol and w1 * abs(area) >= tol and w2 * abs(area) >= tol:
                            k = b * s + a
                            face[j, i, k] = f
                            bary[j, i, k, 0] = w0
                            bary[j, i, k, 1] = w1
                            bary[j, i, k, 2] = w2


def rasterize(UV: np.ndarray, FUV: np.ndarray, width: int, height: int, samples: int = 1) -> Samples:
    """Find, for every texel sample, the face covering it and its barycentric point.

    Parameters
    ----------
    UV : (k, 2) float64
    FUV : (m, 3) int64
    width, height : int
    samples : int
        A square number of samples per texel (1, 4, 9, 16, ...).
    """
    s = int(round(np.sqrt(samples)))
    if s * s != samples or s < 1:
        raise ValueError("samples must be a square number: 1, 4, 9, 16, ...")
    face = np.full((height, width, samples), -1, dtype=np.int64)
    bary = np.zeros((height, width, samples, 3))
    _raster(np.ascontiguousarray(UV[FUV], dtype=np.float64), width, height, s, face, bary)
    return Samples(face, bary)
