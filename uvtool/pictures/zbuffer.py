"""Z-buffered rasterisation of triangles given in clip coordinates.

For every pixel centre the nearest triangle covering it (depth ``z/w``
interpolated linearly in screen space, smaller is nearer), its barycentric
point and the derivatives of that point with respect to the pixel position.

* **Perspective-correct** (default): ``u/w``, ``v/w`` and ``1/w`` are affine in
  screen space, so a barycentric point is ``b = (Σ λ_i B_i / w_i) / (Σ λ_i / w_i)``
  with ``λ`` the screen-space barycentrics; its derivatives follow from the
  quotient rule, ``∂b/∂x = (∂n/∂x − b ∂q/∂x) / q`` with ``n = Σ λ_i B_i / w_i``
  and ``q = Σ λ_i / w_i``: exact, not finite differences over 2 x 2 quads.
* **Affine** (``perspective=False``): ``b = Σ λ_i B_i``, the naive
  interpolation early hardware used, wrong under perspective; kept to show it.

Triangles crossing the near plane (``w = near``) are clipped against it
(Sutherland–Hodgman), so a sub-triangle's corners carry barycentric points
``B_i`` of the original triangle. Coverage follows a top-left-style tie rule:
a pixel centre on an edge shared by two triangles belongs to exactly one. A
triangle wider than :data:`~uvtool.strips.SPAN_COLUMNS` pixels tests only the
columns it reaches on each row (a fan of 40k slivers from one vertex, a CAD cap,
took 16 s to render at 1024 x 768 when each tested its bounding box). No
face is culled (glTF's single-sided faces are seen from the front anyway on
closed meshes; open ones show both sides).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from ..strips import SPAN_COLUMNS, row_span

__all__ = ["Fragments", "rasterize_clip"]


@dataclass(frozen=True)
class Fragments:
    """The visible surface at every pixel.

    Attributes
    ----------
    face : (h, w) int32, -1 where no triangle covers the pixel centre
    depth : (h, w) float64, ``z/w`` of the visible point (+inf: none)
    bary : (h, w, 3) float32 barycentric point in ``face``
    dbdx, dbdy : (h, w, 3) float32 its derivatives per pixel to the right / down
    """

    face: np.ndarray
    depth: np.ndarray
    bary: np.ndarray
    dbdx: np.ndarray
    dbdy: np.ndarray

    @property
    def covered(self) -> np.ndarray:
        """(h, w) bool."""
        return self.face >= 0

    def interpolate(self, X: np.ndarray, FX: np.ndarray, mask: np.ndarray | None = None,
                    derivatives: bool = True):
        """Per-corner values ``X[FX]`` at the covered pixels (row-major), with their
        screen derivatives.

        Returns
        -------
        value, ddx, ddy : (n, d) float64 each (ddx, ddy None without ``derivatives``)
        """
        mask = self.covered if mask is None else mask
        f = self.face[mask]
        corners = np.asarray(X, dtype=np.float64)[np.asarray(FX)[f]]  # (n, 3, d)
        out = []
        for b in (self.bary, self.dbdx, self.dbdy) if derivatives else (self.bary,):
            w = b[mask].astype(np.float64)
            out.append(np.einsum("nk,nkd->nd", w, corners))
        return tuple(out) if derivatives else (out[0], None, None)


_CLIP_MAX = 8  # vertices of a triangle clipped by one plane: at most 4


@numba.njit(cache=True)
def _clip_near(c, near, out_c, out_b):
    """Clip a triangle (3, 4) against w >= near; writes the polygon's clip coords and
    barycentric points, returns its vertex count."""
    n = 0
    for k in range(3):
        a, b = k, (k + 1) % 3
        wa, wb = c[a, 3], c[b, 3]
        if wa >= near:
            out_c[n, :] = c[a, :]
            out_b[n, :] = 0.0
            out_b[n, a] = 1.0
            n += 1
        if (wa >= near) != (wb >= near):
            t = (near - wa) / (wb - wa)
            out_c[n, :] = c[a, :] + t * (c[b, :] - c[a, :])
            out_b[n, :] = 0.0
            out_b[n, a] = 1.0 - t
            out_b[n, b] = t
            n += 1
    return n


@numba.njit(cache=True)
def _owns_edge(dx, dy):
    # Tie rule for pixel centres exactly on an edge (counter-clockwise in a y-down frame after
    # normalising the orientation): exactly one of an edge and its reverse owns it.
    return dy > 0 or (dy == 0 and dx < 0)


@numba.njit(cache=True)
def _raster(C, F, W, H, near, perspective, face, depth, bary, dbdx, dbdy):
    pc = np.empty((_CLIP_MAX, 4))
    pb = np.empty((_CLIP_MAX, 3))
    tri = np.empty((3, 4))
    xs, ys, zs, qs = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    A, B, Cc = np.empty(3), np.empty(3), np.empty(3)
    dlx, dly = np.empty(3), np.empty(3)
    own = np.empty(3, dtype=np.bool_)
    for f in range(F.shape[0]):
        for k in range(3):
            tri[k, :] = C[F[f, k], :]
        if tri[0, 3] < near and tri[1, 3] < near and tri[2, 3] < near:
            continue
        nv = _clip_near(tri, near, pc, pb)
        for s in range(1, nv - 1):
            ids = (0, s, s + 1)
            for k in range(3):
                v = ids[k]
                w = pc[v, 3]
                xs[k] = (pc[v, 0] / w * 0.5 + 0.5) * W
                ys[k] = (0.5 - pc[v, 1] / w * 0.5) * H
                zs[k] = pc[v, 2] / w
                qs[k] = 1.0 / w
            area = (xs[1] - xs[0]) * (ys[2] - ys[0]) - (ys[1] - ys[0]) * (xs[2] - xs[0])
            if not (abs(area) > 1e-12) or not np.isfinite(area):
                continue
            sgn = 1.0 if area > 0 else -1.0
            # Screen barycentric k is (A_k x + B_k y + C_k) / area, from the edge opposite corner k.
            for k in range(3):
                a, b = (k + 1) % 3, (k + 2) % 3
                A[k] = ys[a] - ys[b]
                B[k] = xs[b] - xs[a]
                Cc[k] = xs[a] * ys[b] - xs[b] * ys[a]
                own[k] = _owns_edge(sgn * (xs[b] - xs[a]), sgn * (ys[b] - ys[a]))
                dlx[k] = A[k] / area
                dly[k] = B[k] / area
            i0 = int(max(np.floor(min(xs[0], xs[1], xs[2])), 0.0))
            i1 = int(min(np.ceil(max(xs[0], xs[1], xs[2])), W - 1.0))
            j0 = int(max(np.floor(min(ys[0], ys[1], ys[2])), 0.0))
            j1 = int(min(np.ceil(max(ys[0], ys[1], ys[2])), H - 1.0))
            wide = i1 - i0 > SPAN_COLUMNS
            for j in range(j0, j1 + 1):
                py = j + 0.5
                a0, a1 = row_span(xs[0], ys[0], xs[1], ys[1], xs[2], ys[2], py, i0, i1) if wide else (i0, i1)
                for i in range(a0, a1 + 1):
                    px = i + 0.5
                    e0 = sgn * (A[0] * px + B[0] * py + Cc[0])
                    e1 = sgn * (A[1] * px + B[1] * py + Cc[1])
                    e2 = sgn * (A[2] * px + B[2] * py + Cc[2])
                    if e0 < 0 or e1 < 0 or e2 < 0:
                        continue
                    if (e0 == 0 and not own[0]) or (e1 == 0 and not own[1]) or (e2 == 0 and not own[2]):
                        continue
                    l0, l1, l2 = sgn * e0 / area, sgn * e1 / area, sgn * e2 / area
                    z = l0 * zs[0] + l1 * zs[1] + l2 * zs[2]
                    if not z < depth[j, i]:
                        continue
                    depth[j, i] = z
                    face[j, i] = f
                    if perspective:
                        q = l0 * qs[0] + l1 * qs[1] + l2 * qs[2]
                        qx = dlx[0] * qs[0] + dlx[1] * qs[1] + dlx[2] * qs[2]
                        qy = dly[0] * qs[0] + dly[1] * qs[1] + dly[2] * qs[2]
                        for c in range(3):
                            n = l0 * qs[0] * pb[ids[0], c] + l1 * qs[1] * pb[ids[1], c] + l2 * qs[2] * pb[ids[2], c]
                            nx = (dlx[0] * qs[0] * pb[ids[0], c] + dlx[1] * qs[1] * pb[ids[1], c]
                                  + dlx[2] * qs[2] * pb[ids[2], c])
                            ny = (dly[0] * qs[0] * pb[ids[0], c] + dly[1] * qs[1] * pb[ids[1], c]
                                  + dly[2] * qs[2] * pb[ids[2], c])
                            b = n / q
                            bary[j, i, c] = b
                            dbdx[j, i, c] = (nx - b * qx) / q
                            dbdy[j, i, c] = (ny - b * qy) / q
                    else:
                        for c in range(3):
                            bary[j, i, c] = l0 * pb[ids[0], c] + l1 * pb[ids[1], c] + l2 * pb[ids[2], c]
                            dbdx[j, i, c] = dlx[0] * pb[ids[0], c] + dlx[1] * pb[ids[1], c] + dlx[2] * pb[ids[2], c]
                            dbdy[j, i, c] = dly[0] * pb[ids[0], c] + dly[1] * pb[ids[1], c] + dly[2] * pb[ids[2], c]


def rasterize_clip(C: np.ndarray, F: np.ndarray, width: int, height: int, near: float = 0.0,
                   perspective: bool = True) -> Fragments:
    """Rasterise triangles given by clip coordinates.

    Parameters
    ----------
    C : (n, 4) float64
        Clip coordinates of the vertices (``w`` > 0 in front of the eye).
    F : (m, 3) int64
    width, height : int
    near : float
        Triangles are clipped against ``w >= near`` (0 for an orthographic
        projection, whose ``w`` is 1).
    perspective : bool
        Perspective-correct interpolation (False: affine in screen space).
    """
    face = np.full((height, width), -1, dtype=np.int32)
    depth = np.full((height, width), np.inf)
    bary = np.zeros((height, width, 3), dtype=np.float32)
    dbdx = np.zeros((height, width, 3), dtype=np.float32)
    dbdy = np.zeros((height, width, 3), dtype=np.float32)
    near = max(float(near), 1e-300)
    _raster(np.ascontiguousarray(C, dtype=np.float64), np.ascontiguousarray(F, dtype=np.int64), width, height,
            near, perspective, face, depth, bary, dbdx, dbdy)
    return Fragments(face, depth, bary, dbdx, dbdy)
