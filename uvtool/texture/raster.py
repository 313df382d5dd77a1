"""Rasterising a UV layout: for every texel sample inside a face, the face and
its barycentric point, hence the 3D surface point a bake evaluates.

Samples: ``samples = s^2`` stratified points per texel at
``((i + (a + 0.5) / s) / W, (j + (b + 0.5) / s) / H)``; image row 0 is the top
(``v = 1`` edge), as images are stored. Where faces overlap in UV the last
one drawn wins, and ``other`` keeps one earlier claimant of a sample that lies
strictly inside both (samples on a shared edge are not claimed twice), so a
bake can tell texels that several surface points compete for. ``rasterize`` takes UVs as they are (texels outside
[0,1]^2 are not covered); ``tile_copies`` first brings faces that lie in
other periods of a repeating or mirrored texture into [0,1]^2.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numba
import numpy as np

from ..errors import MeshDataError
from ..mesh import CLAMP_TO_EDGE, MIRRORED_REPEAT, REPEAT
from ..strips import SPAN_COLUMNS, next_open, open_links, strip_extent
from ..threads import over_rows

__all__ = ["Samples", "rasterize", "barycentric_at", "tile_copies"]


@dataclass(frozen=True)
class Samples:
    """Covered texel samples.

    Attributes
    ----------
    face : (h, w, s) int64, -1 where no face covers the sample
    bary : (h, w, s, 3) float64 barycentric coordinates in that face, or None
        (``rasterize(..., barycentric=False)``)
    other : (h, w, s) int64 or None
        Another face the sample lies strictly inside (-1: none).
    """

    face: np.ndarray
    bary: np.ndarray | None
    other: np.ndarray | None = None

    @property
    def coverage(self) -> np.ndarray:
        """(h, w) float64: fraction of each texel's samples that a face covers."""
        return (self.face >= 0).mean(axis=2)

    @cached_property
    def covered(self) -> np.ndarray:
        """(n,) int64: the flat indices of the covered samples (``face >= 0``), ascending:
        the order of every per-sample result (found once, however many ask)."""
        return np.flatnonzero(self.face.ravel() >= 0)

    @property
    def covered_faces(self) -> np.ndarray:
        """(n,) int64: the face of every covered sample, in the order of ``interpolate``."""
        return self.face.ravel()[self.covered]

    def interpolate(self, X: np.ndarray, FX: np.ndarray) -> np.ndarray:
        """(n, d) per-corner values ``X[FX]`` interpolated at the covered samples,
        in the order of ``face >= 0`` (row-major over texels, then samples)."""
        face, idx = self.face.ravel(), self.covered
        X = np.ascontiguousarray(X, dtype=np.float64)
        out = np.empty((len(idx), X.shape[1]))
        bary, FX = self.bary.reshape(-1, 3), np.ascontiguousarray(FX, dtype=np.int64)
        over_rows(len(idx), lambda lo, hi: _interpolate(idx, face, bary, X, FX, out, lo, hi))
        return out


@numba.njit(cache=True, nogil=True)
def _interpolate(idx, face, bary, X, FX, out, lo, hi):
    for n in range(lo, hi):
        k = idx[n]
        f = face[k]
        for d in range(X.shape[1]):
            out[n, d] = (bary[k, 0] * X[FX[f, 0], d] + bary[k, 1] * X[FX[f, 1], d]
                         + bary[k, 2] * X[FX[f, 2], d])


INSIDE = 1e-6  # a barycentric coordinate above this is strictly inside (a second claim counts)


@numba.njit(cache=True, nogil=True)
def _band_faces(T, H, r0, r1, out):  # pragma: no cover - numba
    """The number ``k`` of faces of ``T`` (m, 3, 2) that may reach texel rows ``[r0, r1)``
    of a texture ``H`` rows high, their indices ascending in ``out[:k]``: the faces whose
    rows, as :func:`_raster` clamps them, all lie outside are left out (so a band's drawing
    does not visit every face of the layout; faces with NaN corners, which are never drawn,
    may be left out too)."""
    k = 0
    for f in range(T.shape[0]):
        y0, y1, y2 = (1.0 - T[f, 0, 1]) * H, (1.0 - T[f, 1, 1]) * H, (1.0 - T[f, 2, 1]) * H
        if np.floor(max(y0, y1, y2)) < r0 or np.floor(min(y0, y1, y2)) > r1 - 1.0:
            continue
        out[k] = f
        k += 1
    return k


@numba.njit(cache=True, nogil=True)
def _raster(T, faces, W, H, s, r0, r1, base, face, bary, other, strict, want_bary):
    """Draw the faces ``faces`` (ascending indices into ``T``; every face that reaches them)
    into texel rows ``[r0, r1)`` of arrays whose row 0 is texel row ``base``
    (a face wider than :data:`~uvtool.strips.SPAN_COLUMNS` texels only over the columns it
    reaches in each row: a fan of 40k slivers no longer costs their bounding boxes).

    The result is that of drawing the faces in order, each sample keeping the last face over
    it and, as ``other``, the face before the last consecutive pair of claims strictly inside
    both. The faces are drawn last first: a sample's first claim is its face, and once a pair
    of consecutive strict claims gives its ``other`` nothing can change it, so a texel whose
    samples are all settled is linked past (:func:`~uvtool.strips.next_open`) and faces
    stacked many deep cost their rows, not their texels again (20,480 faces over half the
    texture each: 4e10 samples drawn before)."""
    ahead = open_links(r1 - r0, W)
    # The samples' offsets in a texel, (a + 0.5) / s, divided once (the same values): the two
    # divisions a sample were a fifth of the drawing.
    off = np.empty(s)
    for a in range(s):
        off[a] = (a + 0.5) / s
    for q in range(len(faces) - 1, -1, -1):
        f = faces[q]
        x0, y0 = T[f, 0, 0] * W, (1.0 - T[f, 0, 1]) * H
        x1, y1 = T[f, 1, 0] * W, (1.0 - T[f, 1, 1]) * H
        x2, y2 = T[f, 2, 0] * W, (1.0 - T[f, 2, 1]) * H
        area = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)
        if area == 0.0 or not np.isfinite(area):
            continue
        # Clamp in floating point before converting: a UV of 1e20 must not overflow the integers.
        i0 = int(max(np.floor(min(x0, x1, x2)), 0.0))
        i1 = int(min(np.floor(max(x0, x1, x2)), W - 1.0))
        j0 = int(max(np.floor(min(y0, y1, y2)), float(r0)))
        j1 = int(min(np.floor(max(y0, y1, y2)), r1 - 1.0))
        mag = abs(area)
        tol = -1e-12 * mag
        wide = i1 - i0 > SPAN_COLUMNS
        for j in range(j0, j1 + 1):
            r = j - base
            a0, a1 = i0, i1
            if wide:  # only the columns the face reaches within this row (one more each side)
                lo, hi = strip_extent(y0, x0, y1, x1, y2, x2, float(j), j + 1.0)
                if lo <= hi:
                    a0 = int(max(np.floor(lo) - 1.0, float(i0)))
                    a1 = int(min(np.floor(hi) + 1.0, float(i1)))
            if a0 > a1:
                continue
            i = next_open(ahead, j - r0, a0)
            while i <= a1:
                settled = True
                for b in range(s):
                    for a in range(s):
                        k = b * s + a
                        if other[r, i, k] >= 0:
                            continue
                        px = i + off[a]
                        py = j + off[b]
                        w0 = ((x1 - px) * (y2 - py) - (y1 - py) * (x2 - px)) / area
                        w1 = ((x2 - px) * (y0 - py) - (y2 - py) * (x0 - px)) / area
                        w2 = 1.0 - w0 - w1
                        # Signed areas with the triangle's own orientation: inside when all three agree.
                        if w0 * mag >= tol and w1 * mag >= tol and w2 * mag >= tol:
                            inside = w0 > INSIDE and w1 > INSIDE and w2 > INSIDE
                            if face[r, i, k] < 0:  # the last face drawn over the sample
                                face[r, i, k] = f
                                if want_bary:
                                    bary[r, i, k, 0] = w0
                                    bary[r, i, k, 1] = w1
                                    bary[r, i, k, 2] = w2
                            elif inside and strict[r, i, k]:
                                other[r, i, k] = f
                            strict[r, i, k] = inside
                        settled = settled and other[r, i, k] >= 0
                if settled:
                    ahead[j - r0, i] = i + 1
                i = next_open(ahead, j - r0, i + 1)


def rasterize(UV: np.ndarray, FUV: np.ndarray, width: int, height: int, samples: int = 1, rows=None,
              corners: np.ndarray | None = None, barycentric: bool = True, reuse: Samples | None = None) -> Samples:
    """Find, for every texel sample, the face covering it and its barycentric point.

    Parameters
    ----------
    UV : (k, 2) float64
    FUV : (m, 3) int64
    width, height : int
    samples : int
        A square number of samples per texel (1, 4, 9, 16, ...).
    rows : (int, int), optional
        Only texel rows ``[r0, r1)`` (row 0 at the top): the arrays returned
        are (r1 - r0, width, samples); a bake goes band by band to bound memory.
    corners : (m, 3, 2) float64, optional
        ``UV[FUV]`` already gathered (reused across bands).
    barycentric : bool
        False when only the faces are wanted (a picture of the layout): no
        (h, w, s, 3) array is filled.
    reuse : Samples, optional
        A previous result with at least as many rows, drawn again in place
        (band after band, without fresh memory: 80 MB a band at 2048^2 x 4
        samples, whose page faults cost more than the drawing of some); its
        barycentrics of uncovered samples are then left as they were.
    """
    s = int(round(np.sqrt(samples)))
    if s * s != samples or s < 1:
        raise ValueError("samples must be a square number: 1, 4, 9, 16, ...")
    r0, r1 = rows if rows is not None else (0, height)
    shape = (r1 - r0, width, samples)
    fits = reuse is not None and reuse.other is not None and reuse.face.shape[1:] == shape[1:] \
        and len(reuse.face) >= shape[0] and (reuse.bary is not None) == barycentric
    if fits:
        face, other = reuse.face[:shape[0]], reuse.other[:shape[0]]
        face.fill(-1)
        other.fill(-1)
        bary = reuse.bary[:shape[0]] if barycentric else np.zeros((1, 1, 1, 3))
    else:
        face = np.full(shape, -1, dtype=np.int64)
        other = np.full(shape, -1, dtype=np.int64)
        bary = np.zeros((*shape, 3) if barycentric else (1, 1, 1, 3))
    strict = np.zeros(shape, dtype=np.bool_)
    T = corners if corners is not None else np.ascontiguousarray(UV[FUV], dtype=np.float64)
    faces = np.empty(len(T), np.int64)
    faces = faces[:_band_faces(T, float(height), r0, r1, faces)]
    # Runs of rows side by side (at least 16 rows a run: fewer cost more than they gain): runs share no
    # sample and each draws the faces in order, so the result is the same.
    over_rows(r1 - r0, lambda lo, hi: _raster(T, faces, width, height, s, r0 + lo, r0 + hi, r0, face, bary, other,
                                              strict, barycentric), least=16)
    return Samples(face, bary if barycentric else None, other)


def barycentric_at(UV: np.ndarray, FUV: np.ndarray, faces: np.ndarray, sample: np.ndarray, width: int, height: int,
                   samples: int, row0: int = 0) -> np.ndarray:
    """(n, 3) barycentric coordinates of samples in given faces.

    Parameters
    ----------
    UV, FUV : the layout :func:`rasterize` drew
    faces : (n,) int64
    sample : (n, 3) int64
        ``(j, i, k)`` indices of each sample (row, column, sample in the texel).
    row0 : int
        The texture row that row ``j = 0`` is (a band's first).
    """
    s = int(round(np.sqrt(samples)))
    j, i, k = sample.T
    j = j + row0
    px, py = i + (k % s + 0.5) / s, j + (k // s + 0.5) / s
    T = UV[FUV[faces]]
    x, y = T[..., 0] * width, (1.0 - T[..., 1]) * height
    area = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (y[:, 1] - y[:, 0]) * (x[:, 2] - x[:, 0])
    w0 = ((x[:, 1] - px) * (y[:, 2] - py) - (y[:, 1] - py) * (x[:, 2] - px)) / area
    w1 = ((x[:, 2] - px) * (y[:, 0] - py) - (y[:, 2] - py) * (x[:, 0] - px)) / area
    return np.column_stack([w0, w1, 1.0 - w0 - w1])


MAX_TILES = 64  # periods one face may span per axis


def tile_copies(UV: np.ndarray, FUV: np.ndarray, wrap=(REPEAT, REPEAT)) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Copies of the faces moved into the texture's period [0,1]^2, as a
    sampler with these wrap modes sees them.

    A face over periods ``i`` (along u) is copied once per period it touches,
    shifted by ``-i`` (REPEAT) or, in odd periods, mirrored (MIRRORED_REPEAT);
    along a CLAMP_TO_EDGE axis faces stay where they are (the part outside
    [0,1] samples the edge texels and cannot be baked).

    Parameters
    ----------
    UV : (k, 2) float64
    FUV : (m, 3) int64
    wrap : (int, int) glTF wrap modes for u and v

    Returns
    -------
    UVc : (3 c, 2) float64, FUVc : (c, 3) int64
        The copies (per-corner coordinates: ``FUVc`` is ``0 .. 3c - 1`` in rows of three,
        so ``UVc.reshape(-1, 3, 2)`` is ``UVc[FUVc]``).
    face : (c,) int64
        The face each copy comes from; barycentric points are the same.

    Raises
    ------
    MeshDataError
        If a face spans more than ``MAX_TILES`` periods along an axis, or has
        non-finite coordinates on a repeating or mirrored axis.
    """
    UV = np.ascontiguousarray(UV, dtype=np.float64)
    FUV = np.ascontiguousarray(FUV, dtype=np.int64)
    periodic = np.array([w != CLAMP_TO_EDGE for w in wrap])
    mirrored = np.array([w == MIRRORED_REPEAT for w in wrap])
    lo, count, widest = _periods(UV, FUV, periodic)
    if widest > MAX_TILES:
        raise MeshDataError(f"a face spans {widest:g} texture periods; scale the UVs or the transform down"
                            if np.isfinite(widest) else "a face has non-finite texture coordinates")
    total = int((count[:, 0] * count[:, 1]).sum())
    C, face = np.empty((total, 3, 2)), np.empty(total, np.int64)  # numpy's memory: huge pages, fewer faults
    _copies(UV, FUV, lo, count, mirrored, C, face)
    return C.reshape(-1, 2), np.arange(3 * len(face)).reshape(-1, 3), face


@numba.njit(cache=True, nogil=True)
def _periods(UV, FUV, periodic):  # pragma: no cover - numba
    """The first period ``lo`` (m, 2) float64 each face touches (a float: a face far out,
    1e20 after a transform, must not overflow the integers), the number of periods ``count``
    (m, 2) int64 along each axis (1 and period 0 along a clamped axis), and the widest span
    (infinite for non-finite UVs; ``lo``, ``count`` are unset where a span is over
    :data:`MAX_TILES`)."""
    m = FUV.shape[0]
    lo = np.zeros((m, 2))
    count = np.ones((m, 2), np.int64)
    widest = 1.0
    for f in range(m):
        for a in range(2):
            if not periodic[a]:
                continue
            x0, x1, x2 = UV[FUV[f, 0], a], UV[FUV[f, 1], a], UV[FUV[f, 2], a]
            if not (np.isfinite(x0) and np.isfinite(x1) and np.isfinite(x2)):  # (min and max pass over NaN)
                widest = np.inf
                continue
            first = np.floor(min(x0, x1, x2))
            span = max(np.ceil(max(x0, x1, x2)) - 1.0, first) - first + 1.0  # a face on a period's edge: one
            widest = max(widest, span)
            if span > MAX_TILES:
                continue
            lo[f, a] = first
            count[f, a] = int(span)
    return lo, count, widest


@numba.njit(cache=True, nogil=True)
def _copies(UV, FUV, lo, count, mirrored, C, face):  # pragma: no cover - numba
    """Fill ``C`` (c, 3, 2) with the corners of every face's copy in each period it touches,
    shifted into [0, 1]^2 (mirrored in odd periods along a ``mirrored`` axis), faces in order
    and each face's copies along u first, and ``face`` (c,) with the face each comes from."""
    c = 0
    for f in range(FUV.shape[0]):
        for k in range(count[f, 0] * count[f, 1]):
            t0, t1 = lo[f, 0] + k % count[f, 0], lo[f, 1] + k // count[f, 0]
            for j in range(3):
                u, v = UV[FUV[f, j], 0] - t0, UV[FUV[f, j], 1] - t1
                C[c, j, 0] = 1.0 - u if mirrored[0] and t0 % 2.0 == 1.0 else u
                C[c, j, 1] = 1.0 - v if mirrored[1] and t1 % 2.0 == 1.0 else v
            face[c] = f
            c += 1
