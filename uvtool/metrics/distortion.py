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

import numpy as np

from ..geometry import DEGENERATE_AREA, bbox_diagonal, face_areas, stretch_l2, usable_uvs

__all__ = ["FaceDistortion", "face_distortion", "weighted_quantile", "distortion_summary"]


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
    area_3d = face_areas(V, F)
    finite_uv = usable_uvs(UV)
    finite = finite_uv[FUV[:, 0]] & finite_uv[FUV[:, 1]] & finite_uv[FUV[:, 2]]
    UVf = np.where(finite_uv[:, None], UV, 0.0)
    p0 = UVf[FUV[:, 0]]
    u1, u2 = UVf[FUV[:, 1]] - p0, UVf[FUV[:, 2]] - p0
    det = u1[:, 0] * u2[:, 1] - u1[:, 1] * u2[:, 0]
    area_uv = 0.5 * det
    diag3 = bbox_diagonal(V)
    used = np.zeros(len(UV), dtype=bool)
    used[FUV[finite].ravel()] = True
    fin_uv = UV[used]
    diag_uv = bbox_diagonal(fin_uv)
    measured = finite & (area_3d > rel_tol * diag3**2) & (np.abs(area_uv) > rel_tol * diag_uv**2)

    # In the face's own frame (x along b - a, y in the plane) the 3D edges are
    # X = [[|e1|, e2.x], [0, 2 A_3d / |e1|]] and J = X U^-1 with U = [u1 u2].
    e1 = V[F[:, 1]] - V[F[:, 0]]
    e2 = V[F[:, 2]] - V[F[:, 0]]
    len1 = np.sqrt(np.einsum("ij,ij->i", e1, e1))
    safe_len = np.where(measured, len1, 1.0)
    e2x = np.einsum("ij,ij->i", e1, e2) / safe_len
    e2y = 2.0 * area_3d / safe_len
    inv = 1.0 / np.where(measured, det, 1.0)
    m00 = (len1 * u2[:, 1] - e2x * u1[:, 1]) * inv
    m01 = (e2x * u1[:, 0] - len1 * u2[:, 0]) * inv
    m10 = -e2y * u1[:, 1] * inv
    m11 = e2y * u1[:, 0] * inv
    # Stable 2x2 singular values: s1 = |rotation part| + |reflection part|, s2 = |det| / s1.
    q = np.hypot((m00 + m11) / 2, (m10 - m01) / 2)
    r = np.hypot((m00 - m11) / 2, (m10 + m01) / 2)
    s1 = q + r
    s2 = np.divide(np.abs(m00 * m11 - m01 * m10), s1, out=np.zeros_like(s1), where=s1 > 0)
    total3 = area_3d[measured].sum()
    total_uv = np.abs(area_uv[measured]).sum()
    scale = np.sqrt(total_uv / total3) if total3 > 0 and total_uv > 0 else 1.0
    s1 = np.where(measured, s1 * scale, 0.0)
    s2 = np.where(measured, s2 * scale, 0.0)
    return FaceDistortion(area_3d, area_uv, s1, s2, measured)


def weighted_quantile(x: np.ndarray, w: np.ndarray, q):
    """Lower weighted quantile(s): the smallest ``x[i]`` such that the weight of
    values ``<= x[i]`` is at least ``q`` of the total.

    Parameters
    ----------
    x, w : (k,) float64, ``w >= 0`` with a positive sum
    q : float in [0, 1], or a sequence of them (one sort serves all)

    Returns
    -------
    float, or a list of floats for a sequence ``q``.
    """
    order = np.argsort(x)
    cw = np.cumsum(w[order])
    qs = np.atleast_1d(np.asarray(q, dtype=np.float64))
    k = np.minimum(np.searchsorted(cw, qs * cw[-1], side="left"), len(x) - 1)
    values = [float(v) for v in x[order][k]]
    return values if np.ndim(q) else values[0]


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
