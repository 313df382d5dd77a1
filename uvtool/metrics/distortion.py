"""Per-face distortion of a UV map, from the singular values of its Jacobian.

For face ``f`` let ``J`` be the Jacobian of the affine map from UV to the
surface (3 x 2). Its singular values ``s1 >= s2`` say how much a unit step in
UV stretches on the surface, at most and at least. They are normalised by
``sqrt(sum A_uv / sum A_3d)`` over the measured faces, so a map that is an
isometry up to one global scale has ``s1 = s2 = 1`` everywhere.

Closed form, no per-face SVD: in the face's own 2D frame the Jacobian is the
2 x 2 matrix ``M = X U^-1`` (``X``: 3D edges, ``U``: UV edges); writing
``M = [[a, b], [c, d]]``, ``s1 = hypot((a+d)/2, (c-b)/2) + hypot((a-d)/2, (c+b)/2)``
and ``s2 = |det M| / s1``, which stays accurate when ``s1`` is close to ``s2``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from ..geometry import DEGENERATE_AREA, UV_LIMIT, bbox_diagonal, stretch_l2, usable_uvs

__all__ = ["FaceDistortion", "face_distortion", "chart_l2", "pairwise_sum", "weighted_quantile", "distortion_summary"]


@dataclass(frozen=True)
class FaceDistortion:
    """Per-face quantities, all (m,) float64 (0 where ``measured`` is False).

    Attributes
    ----------
    area_3d : surface area of each face
    area_uv : signed UV area (counter-clockwise positive)
    s1, s2 : normalised singular values of the UV -> surface Jacobian
    measured : bool; faces with positive 3D area and positive |UV area|, finite UVs
    """

    area_3d: np.ndarray
    area_uv: np.ndarray
    s1: np.ndarray
    s2: np.ndarray
    measured: np.ndarray

    @property
    def conformal(self) -> np.ndarray:
        """s1 / s2 (1 ideal)."""
        return np.divide(self.s1, self.s2, out=np.zeros_like(self.s1), where=self.measured)

    @property
    def area_log(self) -> np.ndarray:
        """|log((A_uv / sum A_uv) / (A_3d / sum A_3d))| = |log(s1 s2)| (0 ideal)."""
        prod = np.where(self.measured, self.s1 * self.s2, 1.0)
        return np.abs(np.log(prod))

    @property
    def symmetric_dirichlet(self) -> np.ndarray:
        """s1^2 + s2^2 + s1^-2 + s2^-2 (4 ideal)."""
        s1 = np.where(self.measured, self.s1, 1.0)
        s2 = np.where(self.measured, self.s2, 1.0)
        return np.where(self.measured, s1**2 + s2**2 + s1**-2 + s2**-2, 0.0)

    @property
    def isometric(self) -> np.ndarray:
        """max(s1, 1/s2) (1 ideal)."""
        s2 = np.where(self.measured, self.s2, 1.0)
        return np.where(self.measured, np.maximum(self.s1, 1.0 / s2), 0.0)


def face_distortion(
    V: np.ndarray, F: np.ndarray, UV: np.ndarray, FUV: np.ndarray, rel_tol: float = DEGENERATE_AREA
) -> FaceDistortion:
    """Singular values of every face's UV -> surface Jacobian.

    Parameters
    ----------
    V : (n, 3) float64
    F : (m, 3) int64
    UV : (k, 2) float64
    FUV : (m, 3) int64
    rel_tol : float
        A face is not measured if its 3D area is at most ``rel_tol * diag3^2``
        or its UV area at most ``rel_tol * diag_uv^2`` (bounding-box
        diagonals), or a UV is not finite.

    Returns
    -------
    FaceDistortion
    """
    finite_uv = usable_uvs(UV)
    finite = finite_uv[FUV[:, 0]] & finite_uv[FUV[:, 1]] & finite_uv[FUV[:, 2]]
    area_3d, area_uv, s1, s2 = _jacobians(np.ascontiguousarray(V, dtype=np.float64), np.ascontiguousarray(F),
                                          np.ascontiguousarray(UV, dtype=np.float64), np.ascontiguousarray(FUV),
                                          finite)
    used = np.zeros(len(UV), dtype=bool)
    used[FUV.ravel() if finite.all() else FUV[finite].ravel()] = True  # no (m, 3) copy in the usual case
    diag_uv = bbox_diagonal(UV[used])
    measured = finite & (area_3d > rel_tol * bbox_diagonal(V) ** 2) & (np.abs(area_uv) > rel_tol * diag_uv**2)
    total3 = area_3d[measured].sum()
    total_uv = np.abs(area_uv[measured]).sum()
    scale = np.sqrt(total_uv / total3) if total3 > 0 and total_uv > 0 else 1.0
    s1 = np.where(measured, s1 * scale, 0.0)
    s2 = np.where(measured, s2 * scale, 0.0)
    return FaceDistortion(area_3d, area_uv, s1, s2, measured)


@numba.njit(cache=True, nogil=True)
def _jacobians(V, F, UV, FUV, finite):
    """Per face: 3D area, signed UV area and the unscaled singular values
    (0 for faces with non-finite UVs or a degenerate edge or UV triangle).

    In the face's own frame (x along b - a, y in the plane) the 3D edges are
    ``X = [[|e1|, e2.x], [0, 2 A_3d / |e1|]]`` and ``J = X U^-1`` with
    ``U = [u1 u2]``; its singular values in closed form are
    ``s1 = |rotation part| + |reflection part|`` and ``s2 = |det J| / s1``.
    """
    m = len(F)
    area_3d = np.empty(m)
    area_uv = np.zeros(m)
    s1 = np.zeros(m)
    s2 = np.zeros(m)
    for f in range(m):
        a, b, c = F[f, 0], F[f, 1], F[f, 2]
        e1x, e1y, e1z = V[b, 0] - V[a, 0], V[b, 1] - V[a, 1], V[b, 2] - V[a, 2]
        e2x, e2y, e2z = V[c, 0] - V[a, 0], V[c, 1] - V[a, 1], V[c, 2] - V[a, 2]
        nx, ny, nz = e1y * e2z - e1z * e2y, e1z * e2x - e1x * e2z, e1x * e2y - e1y * e2x
        area = 0.5 * np.sqrt(nx * nx + ny * ny + nz * nz)
        area_3d[f] = area
        if not finite[f]:
            continue
        p, q, r = FUV[f, 0], FUV[f, 1], FUV[f, 2]
        u1x, u1y = UV[q, 0] - UV[p, 0], UV[q, 1] - UV[p, 1]
        u2x, u2y = UV[r, 0] - UV[p, 0], UV[r, 1] - UV[p, 1]
        det = u1x * u2y - u1y * u2x
        area_uv[f] = 0.5 * det
        len1 = np.sqrt(e1x * e1x + e1y * e1y + e1z * e1z)
        if det == 0.0 or len1 == 0.0:
            continue
        x2 = (e1x * e2x + e1y * e2y + e1z * e2z) / len1
        y2 = 2.0 * area / len1
        inv = 1.0 / det
        m00 = (len1 * u2y - x2 * u1y) * inv
        m01 = (x2 * u1x - len1 * u2x) * inv
        m10 = -y2 * u1y * inv
        m11 = y2 * u1x * inv
        big = np.hypot((m00 + m11) / 2, (m10 - m01) / 2) + np.hypot((m00 - m11) / 2, (m10 + m01) / 2)
        s1[f] = big
        if big > 0:
            s2[f] = abs(m00 * m11 - m01 * m10) / big
    return area_3d, area_uv, s1, s2


def chart_l2(V: np.ndarray, F: np.ndarray, UV: np.ndarray) -> float:
    """L2 stretch of one chart, normalised within it (1 for an isometry up to scale):
    ``stretch_l2`` of :func:`face_distortion`'s measured faces, 1 when none is measured.

    One compiled call with numpy's own summation order (:func:`pairwise_sum`), so the same
    value as the numpy steps (a chart is measured for every candidate map and merge trial:
    those steps cost 160 µs a call, 4.6 s of a 3,000-part unwrap). The bounding-box
    diagonals behind the degeneracy thresholds are summed directly rather than by BLAS,
    which could differ in the last bit, deciding only for a face whose area lies within a
    rounding of the threshold.
    """
    return float(_chart_l2(np.ascontiguousarray(V, dtype=np.float64), np.ascontiguousarray(F, dtype=np.int64),
                           np.ascontiguousarray(UV, dtype=np.float64), DEGENERATE_AREA, UV_LIMIT))


@numba.njit(cache=True, nogil=True)
def pairwise_sum(a, lo, n):  # pragma: no cover - numba
    """numpy's pairwise sum of ``a[lo:lo + n]`` (its ``pairwise_sum``: blocks of at most 128
    values summed by :func:`_block`, split in halves at multiples of 8 beyond, the halves'
    sums added): the same bits as ``sum()``. The halving runs on an explicit stack (a
    recursive function in numba's on-disk cache crashed the process on loading)."""
    if n <= 128:
        return _block(a, lo, n)
    frames = np.empty((64, 3), np.int64)  # (start, count, stage); depth is log2(n / 128) + 1
    sums = np.empty(64)
    depth, top = 1, 0
    frames[0, 0], frames[0, 1], frames[0, 2] = lo, n, 0
    while depth:
        start, count, stage = frames[depth - 1, 0], frames[depth - 1, 1], frames[depth - 1, 2]
        if count <= 128:
            depth -= 1
            sums[top] = _block(a, start, count)
            top += 1
            continue
        half = count // 2
        half -= half % 8
        if stage == 0:  # the first half
            frames[depth - 1, 2] = 1
            frames[depth, 0], frames[depth, 1], frames[depth, 2] = start, half, 0
            depth += 1
        elif stage == 1:  # then the second
            frames[depth - 1, 2] = 2
            frames[depth, 0], frames[depth, 1], frames[depth, 2] = start + half, count - half, 0
            depth += 1
        else:  # both summed: their sum replaces them
            depth -= 1
            top -= 1
            sums[top - 1] = sums[top - 1] + sums[top]
    return sums[0]


@numba.njit(cache=True, nogil=True)
def _block(a, lo, n):  # pragma: no cover - numba
    """numpy's sum of at most 128 values: plain below 8, else eight accumulators."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    while i < n - (n % 8):
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@numba.njit(cache=True, nogil=True)
def _diagonal(X, rows):  # pragma: no cover - numba
    """Bounding-box diagonal of the rows of ``X`` marked in ``rows``; 0 when none is."""
    d = X.shape[1]
    lo = np.full(d, np.inf)
    hi = np.full(d, -np.inf)
    any_row = False
    for i in range(len(X)):
        if rows[i]:
            any_row = True
            for c in range(d):
                lo[c] = min(lo[c], X[i, c])
                hi[c] = max(hi[c], X[i, c])
    if not any_row:
        return 0.0
    total = 0.0
    for c in range(d):
        total += (hi[c] - lo[c]) * (hi[c] - lo[c])
    return np.sqrt(total)


@numba.njit(cache=True, nogil=True)
def _chart_l2(V, F, UV, rel_tol, uv_limit):  # pragma: no cover - numba
    m, k = len(F), len(UV)
    ok = np.empty(k, np.bool_)
    for i in range(k):
        ok[i] = abs(UV[i, 0]) <= uv_limit and abs(UV[i, 1]) <= uv_limit
    finite = np.empty(m, np.bool_)
    used = np.zeros(k, np.bool_)
    for f in range(m):
        finite[f] = ok[F[f, 0]] and ok[F[f, 1]] and ok[F[f, 2]]
        if finite[f]:
            used[F[f, 0]] = used[F[f, 1]] = used[F[f, 2]] = True
    area_3d, area_uv, s1, s2 = _jacobians(V, F, UV, F, finite)
    t3 = rel_tol * _diagonal(V, np.ones(len(V), np.bool_)) ** 2
    tuv = rel_tol * _diagonal(UV, used) ** 2
    w = np.empty(m)
    a = np.empty(m)
    n = 0
    for f in range(m):
        if finite[f] and area_3d[f] > t3 and abs(area_uv[f]) > tuv:
            w[n], a[n] = area_3d[f], abs(area_uv[f])
            s1[n], s2[n] = s1[f], s2[f]  # compacted in place: n <= f
            n += 1
    total3, total_uv = pairwise_sum(w, 0, n), pairwise_sum(a, 0, n)
    if not total3 > 0:
        return 1.0
    scale = np.sqrt(total_uv / total3) if total_uv > 0 else 1.0
    for i in range(n):
        x, y = s1[i] * scale, s2[i] * scale
        a[i] = w[i] * (x * x + y * y) / 2
    return np.sqrt(pairwise_sum(a, 0, n) / total3)


def weighted_quantile(x: np.ndarray, w: np.ndarray, q):
    """Lower weighted quantile(s): the smallest ``x[i]`` such that the weight of
    values ``<= x[i]`` is at least ``q`` of the total.

    Parameters
    ----------
    x, w : (k,) float64, ``w >= 0`` with a positive sum
    q : float in [0, 1], or a sequence of them

    Returns
    -------
    float, or a list of floats for a sequence ``q``.

    Notes
    -----
    Past :data:`_SORT_ALL` values, a strided sample of about 4096 of them
    brackets each quantile; the bracket is checked against the exact weights
    below and within it, and only the values inside it are sorted (a few linear
    passes instead of an argsort of everything). A bracket that fails the check
    or holds more than a quarter of the values falls back to the full sort.
    """
    x = np.asarray(x, dtype=np.float64)
    w = np.asarray(w, dtype=np.float64)
    qs = np.atleast_1d(np.asarray(q, dtype=np.float64))
    values = None if len(x) <= _SORT_ALL else _bracketed_quantiles(x, w, qs)
    if values is None:
        values = _sorted_quantiles(x, w, qs)
    return values if np.ndim(q) else values[0]


_SORT_ALL = 1 << 16  # up to this many values, one argsort serves every quantile


def _sorted_quantiles(x: np.ndarray, w: np.ndarray, qs: np.ndarray, below: float = 0.0,
                      total: float | None = None) -> list[float]:
    """The quantiles by sorting ``x``; ``below`` is weight lying under all of ``x``
    and ``total`` the whole weight (default: ``below`` plus ``w``'s)."""
    order = np.argsort(x)
    cw = below + np.cumsum(w[order])
    total = cw[-1] if total is None else total
    k = np.minimum(np.searchsorted(cw, qs * total, side="left"), len(x) - 1)
    return [float(v) for v in x[order][k]]


def _bracketed_quantiles(x: np.ndarray, w: np.ndarray, qs: np.ndarray) -> list[float] | None:
    step = max(1, len(x) // 4096)
    sample_x, sample_w = x[::step], w[::step]
    order = np.argsort(sample_x)
    sx, cw = sample_x[order], np.cumsum(sample_w[order])
    if not cw[-1] > 0:
        return None
    k = np.searchsorted(cw / cw[-1], np.concatenate([np.maximum(qs - 0.02, 0.0), np.minimum(qs + 0.02, 1.0)]))
    lo = sx[np.maximum(k[:len(qs)] - 1, 0)]
    hi = sx[np.minimum(k[len(qs):] + 1, len(sx) - 1)]
    # One pass puts every value in a slot between the bracket ends: slot 2i + 1 holds
    # lo_i <= x <= hi_i; the weight of each slot says what lies below each bracket.
    edges = np.unique(np.concatenate([lo, np.nextafter(hi, np.inf)]))
    slot = np.searchsorted(edges, x, side="right")
    weight = np.bincount(slot, weights=w, minlength=len(edges) + 1)
    below_slot = np.concatenate([[0.0], np.cumsum(weight)])
    total = float(below_slot[-1])
    out = []
    for q, a, b in zip(qs, lo, hi):
        s0 = int(np.searchsorted(edges, a, side="right"))  # the slot of values >= a
        s1 = int(np.searchsorted(edges, np.nextafter(b, np.inf), side="right"))  # first slot past b
        below, upto = float(below_slot[s0]), float(below_slot[s1])
        inside = (slot >= s0) & (slot < s1)
        if not (below < q * total <= upto) or np.count_nonzero(inside) > len(x) // 4:
            return None
        out.append(_sorted_quantiles(x[inside], w[inside], np.array([q]), below, total)[0])
    return out


def _stats(x: np.ndarray, w: np.ndarray, quantiles=(0.5, 0.9, 0.99)) -> dict:
    out = {"mean": float(np.sum(x * w) / np.sum(w)), "max": float(x.max())}
    for q, v in zip(quantiles, weighted_quantile(x, w, list(quantiles)), strict=True):
        out[f"p{int(round(q * 100))}"] = v
    return out


def distortion_summary(fd: FaceDistortion) -> dict:
    """The ``distortion`` section of the report (None where no face is measured).

    Means and quantiles are weighted by 3D area.
    """
    m = fd.measured
    if not m.any():
        none = None
        return {
            "faces_measured": 0,
            "stretch_l2": none,
            "stretch_linf": none,
            "conformal": {"mean": none, "max": none, "p50": none, "p90": none, "p99": none},
            "area": {"log_mean_abs": none, "p90": none, "p99": none},
            "symmetric_dirichlet": {"mean": none, "max": none},
            "isometric": {"mean": none, "max": none},
        }
    w = fd.area_3d[m]
    s1, s2 = fd.s1[m], fd.s2[m]
    conformal = _stats(fd.conformal[m], w)
    area = _stats(fd.area_log[m], w, (0.9, 0.99))
    sd = fd.symmetric_dirichlet[m]
    iso = fd.isometric[m]
    return {
        "faces_measured": int(m.sum()),
        "stretch_l2": stretch_l2(s1, s2, w),
        "stretch_linf": float(s1.max()),
        "conformal": conformal,
        "area": {"log_mean_abs": area["mean"], "p90": area["p90"], "p99": area["p99"]},
        "symmetric_dirichlet": {"mean": float(np.sum(w * sd) / np.sum(w)), "max": float(sd.max())},
        "isometric": {"mean": float(np.sum(w * iso) / np.sum(w)), "max": float(iso.max())},
    }
