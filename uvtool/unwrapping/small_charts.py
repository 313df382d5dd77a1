"""Small charts parametrised by auto's chain in one compiled call.

:func:`~uvtool.unwrapping.pipeline.parametrise_chart` with auto's methods
(:data:`AUTO_METHODS`: the in-cone projection when nearly isometric, SLIM from an
LSCM start, LSCM, the projection) is a few compiled kernels joined by Python: on a
chart of a few dozen faces the joining costs more than the kernels (about 80 µs a
chart, and a kitbashed or CAD mesh has tens of thousands of such charts, each tried
again in merge trials). For charts of at most :data:`SMALL_VERTICES` vertices every
step has a compiled form (the dense LSCM and SLIM solves, the checks: signed areas,
L2 stretch, areas, overlaps by every pair up to
:data:`~uvtool.metrics.overlap.FEW_FACES` faces and by the boundary certificate
above), so :func:`small_maps` runs the chain for all of them in one call: the same
kernels in the same order on the same arrays, so the same maps and the same choices,
bit for bit. A chart whose way needs anything else (a libigl solve or harmonic start,
the grid scan of overlaps, a split) is left undecided, and the Python chain decides it
from the start.
"""

from __future__ import annotations

import numba
import numpy as np

from ..geometry import DEGENERATE_AREA, UV_LIMIT
from ..metrics.distortion import _chart_l2
from ..metrics.injectivity import certified
from ..metrics.overlap import FEW_FACES, _few_free
from ..projection.frames import NEXT_AXIS
from . import lscm, slim
from .boundary import _longest_loop
from .chart_checks import MAX_COMPRESSION, _areas_ok, _edge_summary
from .param import (SLIM_SKIP_STRETCH, SLIM_SKIP_STRETCH_SMALL, SLIM_SMALL_FACES, SLIM_STEPS_BACK, _projected,
                    _signed_double_areas)

__all__ = ["AUTO_METHODS", "SMALL_VERTICES", "METHOD_NAMES", "small_maps"]

AUTO_METHODS = ("flat", "slim", "lscm", "planar")  # parametrise_chart's methods for auto's charts, chosen "slim"
SMALL_VERTICES = min(lscm.DENSE_VERTICES, slim.DENSE_VERTICES)  # both solves dense up to here
UNDECIDED, PLANAR, SLIM, LSCM = 0, 1, 2, 3
METHOD_NAMES = {PLANAR: "planar", SLIM: "slim", LSCM: "lscm"}
OVERLAP_EPS = 1e-12  # overlap_free's eps_rel
_STEPS_BACK = np.array(SLIM_STEPS_BACK, dtype=np.float64)


def small_maps(V: np.ndarray, F: np.ndarray, normals: np.ndarray, area: np.ndarray, p_off: np.ndarray,
               f_off: np.ndarray, min_area: float, max_stretch: float | None) -> tuple[np.ndarray, np.ndarray]:
    """Auto's chain on every chart of at most :data:`SMALL_VERTICES` vertices, without a
    smoothed start.

    Parameters
    ----------
    V : (p, 3) float64
        Every chart's positions, chart ``k``'s rows ``p_off[k]:p_off[k + 1]``.
    F : (q, 3) int64
        Every chart's faces over its own rows, chart ``k``'s ``f_off[k]:f_off[k + 1]``.
    normals : (n, 3) float64
        Each chart's cone normal.
    area : (q,) float64
        Every face's 3D area.
    p_off, f_off : (n + 1,) int64
    min_area, max_stretch : as :func:`~uvtool.unwrapping.pipeline.parametrise_chart`'s

    Returns
    -------
    UV : (p, 2) float64
        The map of every chart decided (rows as ``V``'s; others unset).
    status : (n,) int8
        0 undecided (the Python chain's to decide), else the key of the method chosen
        in :data:`METHOD_NAMES`.
    """
    UV = np.empty((len(V), 2))
    status = np.zeros(len(p_off) - 1, np.int8)
    _maps(np.ascontiguousarray(V, dtype=np.float64), np.ascontiguousarray(F, dtype=np.int64),
          np.ascontiguousarray(normals, dtype=np.float64), np.ascontiguousarray(area, dtype=np.float64),
          np.ascontiguousarray(p_off, dtype=np.int64), np.ascontiguousarray(f_off, dtype=np.int64), float(min_area),
          -1.0 if max_stretch is None else float(max_stretch), SMALL_VERTICES, NEXT_AXIS, _STEPS_BACK, UV, status)
    return UV, status


@numba.njit(cache=True, nogil=True)
def _maps(V, F, normals, area, p_off, f_off, min_area, max_stretch, small, next_axis, steps_back, UV,
          status):  # pragma: no cover - numba
    for k in range(len(p_off) - 1):
        p0, p1, f0, f1 = p_off[k], p_off[k + 1], f_off[k], f_off[k + 1]
        if p1 - p0 > small or f1 == f0:
            continue
        code, chart_uv = _chart(np.ascontiguousarray(V[p0:p1]), np.ascontiguousarray(F[f0:f1]),
                                np.ascontiguousarray(normals[k]), np.ascontiguousarray(area[f0:f1]), min_area,
                                max_stretch, next_axis, steps_back)
        status[k] = code
        if code != UNDECIDED:
            UV[p0:p1] = chart_uv


@numba.njit(cache=True, nogil=True)
def _finished(UV, F):  # pragma: no cover - numba
    """:func:`~uvtool.unwrapping.param._finish`: ``(UV, double areas, finite, flip_free)``,
    u mirrored when most of the area runs clockwise."""
    areas, total, finite, positive, negative = _signed_double_areas(UV, F)
    if finite and total < 0:
        out = np.empty_like(UV)
        for i in range(UV.shape[0]):
            out[i, 0] = UV[i, 0] * -1.0
            out[i, 1] = UV[i, 1] * 1.0
        return out, -areas, True, negative
    return UV, areas, finite, positive


@numba.njit(cache=True, nogil=True)
def _overlap_free(UV, F):  # pragma: no cover - numba
    """:func:`~uvtool.metrics.overlap.overlap_free`: 1 free, 0 not, -1 when only the grid
    scan could tell (the boundary certificate failed)."""
    if F.shape[0] <= FEW_FACES:
        return 1 if _few_free(UV, F, OVERLAP_EPS) else 0
    return 1 if certified(UV, F, np.empty(3 * F.shape[0], np.int32), OVERLAP_EPS) else -1


@numba.njit(cache=True, nogil=True, inline="always")
def _ok(degenerate, areas, UV, F, area_3d, min_area, over):  # pragma: no cover - numba
    """parametrise_chart's test of a candidate: 1 it passes (a chart of degenerate faces
    always; else :func:`~uvtool.unwrapping.chart_checks.chart_ok`), 0 not, -1 unknown.
    ``over`` is the map's :func:`_overlap_free` when already known, -2 when not (then asked
    only if the areas pass, as chart_ok asks it)."""
    if degenerate:
        return 1
    if not _areas_ok(areas, area_3d, min_area, MAX_COMPRESSION):
        return 0
    return over if over != -2 else _overlap_free(UV, F)


@numba.njit(cache=True, nogil=True, inline="always")
def _split(st, q, max_stretch):  # pragma: no cover - numba
    """Whether parametrise_chart splits a chart rather than keep a fallback (not SLIM) that
    passed, stretched to L2 ``st`` beyond ``max_stretch`` (negative: no bound)."""
    return max_stretch >= 0 and q > 1 and st > max_stretch


@numba.njit(cache=True, nogil=True, inline="always")
def _chart(V, F, normal, area_3d, min_area, max_stretch, next_axis, steps_back):  # pragma: no cover - numba
    """One chart through auto's chain (:func:`~uvtool.unwrapping.param.candidates` with
    ``flat, slim, lscm, planar`` and ``skip_isometric``, as parametrise_chart takes them):
    ``(code, UV)``."""
    none = np.empty((0, 2))
    q = F.shape[0]
    degenerate = True  # (area_3d <= DEGENERATE_AREA).all()
    for f in range(q):
        if not area_3d[f] <= DEGENERATE_AREA:
            degenerate = False
    # flat: the in-cone projection, when flip-free and within L2 SLIM_SKIP_STRETCH
    P = _projected(V, normal, next_axis)
    pUV, pA, p_finite, p_free = _finished(P, F)
    p_st = np.nan
    if p_finite and p_free:
        p_st = _chart_l2(V, F, pUV, DEGENERATE_AREA, UV_LIMIT)
        if p_st <= SLIM_SKIP_STRETCH:
            ok = _ok(degenerate, pA, pUV, F, area_3d, min_area, -2)
            if ok < 0:
                return UNDECIDED, none
            if ok == 1:
                return (UNDECIDED, none) if _split(p_st, q, max_stretch) else (PLANAR, pUV)
    # slim: from the LSCM map (a harmonic or planar start would be libigl's or the Python chain's)
    manifold = _edge_summary(F)[0]
    if not manifold:
        return UNDECIDED, none
    loop = _longest_loop(F)
    if len(loop) < 2:
        return UNDECIDED, none
    b = lscm.principal_pins(P, loop)
    if b[0] == b[1]:
        return UNDECIDED, none
    pinned = np.empty((2, 2))
    for i in range(2):
        pinned[i, 0], pinned[i, 1] = P[b[i], 0], P[b[i], 1]
    found, raw = lscm._dense_lscm_found(V, F, b, pinned)
    if not found:
        return UNDECIDED, none
    lUV, lA, l_finite, l_free = _finished(raw, F)
    if not (l_finite and l_free):
        return UNDECIDED, none
    l_over = _overlap_free(lUV, F)
    if l_over < 0:
        return UNDECIDED, none
    l_st = _chart_l2(V, F, lUV, DEGENERATE_AREA, UV_LIMIT)
    if l_over == 1:
        skip = SLIM_SKIP_STRETCH_SMALL if q <= SLIM_SMALL_FACES else SLIM_SKIP_STRETCH
        if l_st <= skip:  # nearly isometric already: offered as SLIM's
            if _ok(degenerate, lA, lUV, F, area_3d, min_area, 1) == 1:
                return SLIM, lUV
        else:
            code, cUV, cA, c_over = _slim_candidate(V, F, lUV, steps_back)
            if code < 0:
                return UNDECIDED, none
            if code == 1:
                ok = _ok(degenerate, cA, cUV, F, area_3d, min_area, c_over)
                if ok < 0:
                    return UNDECIDED, none
                if ok == 1:
                    return SLIM, cUV
    # lscm
    if _ok(degenerate, lA, lUV, F, area_3d, min_area, l_over) == 1:
        return (UNDECIDED, none) if _split(l_st, q, max_stretch) else (LSCM, lUV)
    # planar
    if p_finite:
        ok = _ok(degenerate, pA, pUV, F, area_3d, min_area, -2)
        if ok < 0:
            return UNDECIDED, none
        if ok == 1:
            if np.isnan(p_st):
                p_st = _chart_l2(V, F, pUV, DEGENERATE_AREA, UV_LIMIT)
            return (UNDECIDED, none) if _split(p_st, q, max_stretch) else (PLANAR, pUV)
    return UNDECIDED, none


@numba.njit(cache=True, nogil=True, inline="always")
def _slim_candidate(V, F, start, steps_back):  # pragma: no cover - numba
    """SLIM's candidate from the flip-free, overlap-free map ``start``
    (:func:`~uvtool.unwrapping.param._relaxed_part` of its dense iteration): ``(code, UV,
    areas, overlap)``, code -1 undecided (libigl's iteration), 0 no candidate (non-finite),
    1 one; overlap 1 free, 0 not, -2 not computed."""
    none = np.empty((0, 2))
    found, raw = slim._dense_step_found(V, F, start)
    if not found:
        return -1, none, np.empty(0), -2
    sUV, sA, s_finite, s_free = _finished(raw, F)
    if not s_finite:
        return 0, none, np.empty(0), -2
    s_over = -2
    for i in range(len(steps_back) + 1):  # SLIM's map, then back along the way from the start
        if i == 0:
            UV, areas, free = sUV, sA, s_free
        else:
            UV, areas, finite, free = _finished(start + steps_back[i - 1] * (sUV - start), F)
            if not finite:
                return -1, none, np.empty(0), -2
        if free:
            over = _overlap_free(UV, F)
            if over < 0:
                return -1, none, np.empty(0), -2
            if over == 1:
                return 1, UV, areas, 1
            if i == 0:
                s_over = over
    return 1, sUV, sA, s_over

