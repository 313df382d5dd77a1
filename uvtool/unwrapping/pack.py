"""Packing charts into [0,1]^2 at a texture resolution.

1. Every chart is scaled to one texel density (its UV area equals its 3D
   area) and, with ``rotate``, turned to its minimal-area bounding rectangle
   (rotating calipers on the convex hull), lying landscape.
2. Charts are packed by their exact texel profiles (:mod:`.tetris`), at
   least ``padding`` texels apart and from the border, so no texel holds two
   charts, at the largest texel density found to fit
   (:func:`~uvtool.unwrapping.density_search.largest_fitting`).

With ``mip_safe=K`` the packing runs on the grid of mip level K (blocks of
2^K texels), with at least one free block between charts, so no texel of mip
level K holds two charts and bilinear filtering at level K does not reach
into a neighbour.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numba
import numpy as np

from ..errors import MeshDataError, UVToolWarning
from .boundary import boundary_half_edges
from .chart_shapes import _turned, _uv_area, concatenated, distinct, min_boxes
from .tetris import inset, tetris_pack

__all__ = ["PackResult", "pack_charts"]


@dataclass(frozen=True)
class PackResult:
    """UVs in [0,1]^2 and the packing's figures.

    Attributes
    ----------
    UV : (p, 2) float64
        Every chart's UVs, chart after chart (the rows of the charts given, in their order).
    offsets : (n + 1,) int64
        Where each chart's rows begin in ``UV``.
    texels_per_unit : float
        Texels per unit of surface length.
    """

    UV: np.ndarray
    offsets: np.ndarray
    texels_per_unit: float

    @property
    def uv(self) -> list:
        """(p_i, 2) views of ``UV``, one per chart."""
        return np.split(self.UV, self.offsets[1:-1])

    def fuv(self, faces: list, Fs: list, m: int) -> np.ndarray:
        """(m, 3) int64 corners of a mesh of ``m`` faces into ``UV``: chart ``k``'s local faces
        ``Fs[k]`` (q_k, 3) at its face ids ``faces[k]`` (q_k,), in one scatter (a face not in any
        chart keeps 0 0 0)."""
        FUV = np.zeros((m, 3), np.int64)
        if len(Fs):
            first_rows = np.repeat(self.offsets[:-1], [len(f) for f in Fs])  # each corner's chart's first UV row
            FUV[np.concatenate(faces)] = np.concatenate(Fs) + first_rows[:, None]
        return FUV


def pack_charts(
    charts: list,
    resolution: int = 1024,
    padding: int = 2,
    rotate: bool = True,
    mip_safe: int | None = None,
    one_to_one: bool = False,
) -> PackResult:
    """Pack charts into [0,1]^2.

    Parameters
    ----------
    charts : list of (UV, F, area_3d)
        Each chart's UVs (p, 2), local faces (q, 3) and total 3D area.
    resolution : int
        Texture size in texels.
    padding : int
        Free texels between charts and along the border.
    rotate : bool
        Turn charts to their minimal-area bounding rectangle.
    mip_safe : int, optional
        Make mip level ``mip_safe`` free of texels shared between charts.
    one_to_one : bool
        Every chart's map is one-to-one (no flipped or overlapping faces, as
        unwrap's charts are certified): then a chart's texel extent in every
        column and row is its outline's, and only its boundary edges are
        rasterised (1.3M faces in 60 charts: 9 trial packings 1.1 s -> 0.1 s). A chart of
        no UV area (degenerate faces) is rasterised by its faces all the same.

    Raises
    ------
    MeshDataError
        If the charts cannot fit at this resolution even at one texel each.
    """
    if resolution < 4 or padding < 0:
        raise MeshDataError("resolution must be at least 4 and padding non-negative")
    block = 1 << mip_safe if mip_safe else 1
    if resolution % block:
        raise MeshDataError(f"mip-safe level {mip_safe} needs a resolution divisible by {block}")
    # Mip-safe: pack on the level's coarser grid, at least one free block apart.
    grid = resolution // block
    gap = max(-(-padding // block), 1 if mip_safe else 0)
    if grid - 2 * inset(gap) < 1:  # the border inset takes the whole texture
        mip = f" and mip-safe level {mip_safe} ({block}-texel blocks)" if mip_safe else ""
        raise MeshDataError(f"padding {padding}{mip} leaves no room in a {resolution}x{resolution} texture (charts keep "
                            f"half the gap from the border); lower the padding{' or the level' if mip_safe else ''} or "
                            "raise the resolution")
    shapes = _shapes(charts, rotate, one_to_one)
    total = float(sum(float(area3d) for _, _, area3d in charts))
    # Upper bound on the density: utilization 1, and every chart within the texture.
    largest = float(shapes[4].max()) if len(charts) else 0.0
    bound = max(np.sqrt(total), largest)
    if not bound > 0:  # only degenerate charts: each becomes a point
        bound = 1.0
    packed = tetris_pack(*shapes, grid, gap, scale_hi=grid / bound)
    if packed is None:
        mip = f" and mip-safe level {mip_safe} (charts in their own {block}x{block} blocks)" if mip_safe else ""
        raise MeshDataError(
            f"{len(charts)} charts do not fit in a {resolution}x{resolution} texture with padding {padding}{mip}; "
            f"raise the resolution or lower the padding{' or the mip-safe level' if mip_safe else ''}"
        )
    uv, scale = packed
    _warn_if_gaps_dominate([float(a) for _, _, a in charts], scale, grid, gap, resolution, padding)
    return PackResult(uv, shapes[2], float(scale * block))


def _shapes(charts: list, rotate: bool, one_to_one: bool):
    """The charts (UV, F, area_3d) as :func:`~uvtool.unwrapping.tetris.tetris_pack` takes them:
    each moved to the origin, turned to its minimal rectangle (with ``rotate``), scaled to UV
    area = 3D area and, with ``one_to_one``, given as its boundary edges as triangles
    ``(a, b, b)`` (the extent of a segment), all charts in one array.

    One numba pass over every chart (17,857 charts of a kitbashed mesh cost 2.7 s of numpy
    calls a chart at a time) with the same arithmetic: the rectangles' angles from
    :func:`~.chart_shapes.min_boxes` (the rare line-like chart from :func:`~.chart_shapes.min_box`),
    their cosines and sines from numpy, the turn by the same BLAS product as
    :func:`~.chart_shapes.turned`, the areas summed as numpy
    sums (:func:`~uvtool.metrics.distortion.pairwise_sum`).

    Returns
    -------
    P : (p, 2) float64, F : (k, 3) int64 (local to each chart), p_off : (n + 1,) int64,
    f_off : (n + 1,) int64, sizes : (n, 2) float64 (each chart's extent)
    """
    UV, F, p_off, f_off = concatenated([UV for UV, _, _ in charts], [F for _, F, _ in charts])
    area3d = np.array([float(a) for _, _, a in charts], dtype=np.float64)
    angles = np.zeros(len(charts))
    if rotate:  # once per distinct UV array: a part's copies share their representative's
        first, inverse = distinct([UV for UV, _, _ in charts])
        UVd, _, pd_off, _ = concatenated([charts[k][0] for k in first], [charts[k][1] for k in first])
        angles = min_boxes(UVd, pd_off, to_origin=True)[0][inverse]
    return _shaped(UV, F, p_off, f_off, area3d, rotate, np.cos(angles), np.sin(angles), one_to_one)


@numba.njit(cache=True, inline="always")
def _room(F_out, used, more):  # pragma: no cover - numba
    """``F_out`` with room for ``more`` rows after its first ``used`` (doubled when it has none)."""
    if used + more <= len(F_out):
        return F_out
    grown = np.empty((max(2 * len(F_out), used + more), 3), np.int64)
    grown[:used] = F_out[:used]
    return grown


@numba.njit(cache=True, nogil=True)
def _shaped(UV, F, p_off, f_off, area3d, rotate, cos, sin, one_to_one):  # pragma: no cover - numba
    n = len(p_off) - 1
    P_out = np.empty_like(UV)
    # One-to-one charts give their boundary half-edges, a small share of 3 per face: room for some, grown
    # by doubling (sized for 3 a face it was 377 MB at 5M faces, the packing stage's peak).
    F_out = np.empty((min(3 * len(F), max(1024, len(F) // 8)) if one_to_one else len(F), 3), np.int64)
    out_off = np.zeros(n + 1, np.int64)
    sizes = np.empty((n, 2))
    for k in range(n):
        p0, p1, f0, f1 = p_off[k], p_off[k + 1], f_off[k], f_off[k + 1]
        P = np.empty((p1 - p0, 2))
        for c in range(2):
            P[:, c] = UV[p0:p1, c] - UV[p0:p1, c].min()
        if rotate:
            P = _turned(P, cos[k], sin[k])
        Fk = F[f0:f1]
        uv_area = _uv_area(P, Fk)
        density = np.sqrt(area3d[k] / uv_area) if uv_area > 0 and area3d[k] > 0 else 1.0
        for c in range(2):
            P_out[p0:p1, c] = (P[:, c] - P[:, c].min()) * density
            sizes[k, c] = P_out[p0:p1, c].max()
        j = out_off[k]
        # A chart of no UV area (degenerate faces, each its own chart: a segment or a point) may have no
        # boundary half-edges at all (a face folded onto itself): it gives its faces, as a non-injective one.
        outline = one_to_one and f1 > f0 and uv_area > 0
        if outline:
            out, ends = boundary_half_edges(Fk, Fk.max() + 1)
            outline = out[-1] > 0
        if outline:
            F_out = _room(F_out, j, out[-1])
            for v in range(len(out) - 1):
                for e in range(out[v], out[v + 1]):
                    F_out[j, 0], F_out[j, 1], F_out[j, 2] = v, ends[e], ends[e]
                    j += 1
        else:
            F_out = _room(F_out, j, f1 - f0)
            F_out[j:j + f1 - f0] = Fk
            j += f1 - f0
        out_off[k + 1] = j
    return P_out, F_out[:out_off[n]].copy(), p_off, out_off, sizes


GAPS_WARN_SHARE = 0.4  # warn when the gaps between charts take about this share of the texture, or more
GAPS_WARN_CHARTS = 100


def _warn_if_gaps_dominate(areas: list[float], scale: float, grid: int, gap: int, resolution: int,
                           padding: int) -> None:
    """Warn when most of the texture goes to the gaps between many small charts (3,000 CAD parts
    in 17,857 charts of a median 9 texels at 1024 with padding 2: utilization 0.35): each chart
    of ``a`` texels takes about ``(sqrt(a) + gap)^2`` of them."""
    if len(areas) < GAPS_WARN_CHARTS or gap <= 0:
        return
    texels = np.asarray(areas) * scale**2  # UV area = 3D area before scaling
    share = 1.0 - texels.sum() / ((np.sqrt(texels) + gap) ** 2).sum()
    if share >= GAPS_WARN_SHARE:
        warnings.warn(
            f"{len(areas)} charts of a median {float(np.median(texels)):.0f} texels at {resolution}x{resolution}: the "
            f"{padding}-texel gaps between them take about {share:.0%} of the texture; a higher --resolution or a lower "
            "--padding gives the surface more of it", UVToolWarning, stacklevel=3)
