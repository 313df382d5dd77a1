"""A merge trial: a union of two neighbouring charts mapped, checked and measured, as
:func:`~uvtool.unwrapping.merging.merge_charts` asks of every pair it tries (on the caller
or a worker: a pure function of its arguments).

The map is the union's LSCM map, or SLIM's from it where that is lower and valid, kept
within :data:`MERGE_STRETCH` when it passes
:func:`~uvtool.unwrapping.chart_checks.chart_ok`; the answer carries how much of its minimal
rectangle it fills (:func:`fill`). Small unions run the same kernels in one compiled call
(:func:`small_trial`), the rest the Python chain (:func:`merged_map`).
"""

from __future__ import annotations

import numba
import numpy as np

from ..geometry import DEGENERATE_AREA, UV_LIMIT
from ..metrics.distortion import _chart_l2
from ..projection.frames import NEXT_AXIS
from . import lscm
from .boundary import _longest_loop
from .chart_checks import _edge_summary, chart_ok
from .charts import ChartMesh
from .chart_shapes import _min_box, _uv_area, concatenated, min_box, min_boxes, uv_areas
from .param import SLIM_SKIP_STRETCH_SMALL, Chart, _projected, candidates
from .small_charts import _STEPS_BACK, SMALL_VERTICES, _finished, _ok, _overlap_free, _slim_candidate

__all__ = ["trial", "trials", "merged_map", "fill", "fills", "MERGE_STRETCH"]

MERGE_STRETCH = 1.005  # a merged chart must flatten within this L2 stretch
MERGE_TRY_SLIM = 1.03  # ... SLIM is tried from an LSCM map up to this L2 (further off it does not come back)
MERGE_SLIM_FACES = 5000  # SLIM is tried on unions up to this size (beyond, its cost is most of a trial's)


def merged_map(chart: Chart, method: str):
    """The union's map, or None: its LSCM map, or for SLIM and unions of at most
    :data:`MERGE_SLIM_FACES` faces SLIM's from it when that is lower and valid (LSCM
    beyond L2 1.002 and within :data:`MERGE_TRY_SLIM`; further off, SLIM does not come
    back), kept when within :data:`MERGE_STRETCH`."""
    slim = method == "slim" and len(chart.F) <= MERGE_SLIM_FACES
    maps = candidates(chart, ("lscm", "slim") if slim else ("lscm",))
    c = next(maps, None)
    if c is None or c.method != "lscm" or c.stretch > MERGE_TRY_SLIM:
        return None
    if slim and c.stretch > SLIM_SKIP_STRETCH_SMALL:
        s = next(maps, None)
        if s is not None and s.stretch < c.stretch and s.flip_free and s.overlap_free:
            c = s
    return c if c.stretch <= MERGE_STRETCH else None


def fill(UV: np.ndarray, areas: np.ndarray) -> float:
    """The share of its minimal bounding rectangle a chart's UV triangles cover
    (``areas``: their :func:`~uvtool.geometry.double_areas`)."""
    box = min_box(UV)[1]
    return float(np.abs(areas).sum()) / 2 / box if box > 0 else 1.0


def fills(charts: list[tuple[ChartMesh, np.ndarray]]) -> np.ndarray:
    """(n,) :func:`fill` of every chart ``(mesh, UV)``, the same values, from one batched
    pass (:func:`~uvtool.unwrapping.chart_shapes.min_boxes`, :func:`~uvtool.unwrapping.chart_shapes.uv_areas`)
    instead of a call a chart (27 µs each; 9k of them on a 3,000-part mesh)."""
    if not charts:
        return np.zeros(0)
    UV, F, p_off, f_off = concatenated([UV for _, UV in charts], [c.F for c, _ in charts])
    box = min_boxes(UV, p_off)[1]
    area = uv_areas(UV, F, p_off, f_off)
    return np.where(box > 0, area / np.where(box > 0, box, 1.0), 1.0)


def trial(V: np.ndarray, F: np.ndarray, normal: np.ndarray, area_3d: np.ndarray, start_V: np.ndarray | None,
           method: str, min_area: float) -> tuple[np.ndarray, float] | None:
    """A union's UVs (p, 2) and how much of its rectangle they fill (:func:`fill`) when its
    map (:func:`merged_map`) passes :func:`~uvtool.unwrapping.chart_checks.chart_ok`, else None.
    A pure function of its arguments, so it may run on a worker. A union of at most
    :data:`~uvtool.unwrapping.small_charts.SMALL_VERTICES` vertices without a smoothed start is
    tried in one compiled call (:func:`small_trial`) unless that leaves it undecided."""
    if start_V is None and len(V) <= SMALL_VERTICES and len(F):
        f64 = lambda a: np.ascontiguousarray(a, dtype=np.float64)  # noqa: E731
        code, UV, share = small_trial(f64(V), np.ascontiguousarray(F, dtype=np.int64), f64(normal), f64(area_3d),
                                      float(min_area), method == "slim" and len(F) <= MERGE_SLIM_FACES, NEXT_AXIS,
                                      _STEPS_BACK)
        if code == MERGED:
            return UV, share
        if code == REJECTED:
            return None
    c = merged_map(Chart(V, F, normal, area_3d, start_V), method)
    if c is not None and chart_ok(c, min_area=min_area):
        return c.UV, fill(c.UV, c.double_areas)
    return None


UNDECIDED, MERGED, REJECTED = 0, 1, 2  # small_trial's answers


@numba.njit(cache=True, nogil=True)
def small_trial(V, F, normal, area_3d, min_area, slim, next_axis, steps_back):  # pragma: no cover - numba
    """:func:`trial` of a small union without a smoothed start, by the kernels the Python chain
    calls, in its order (:func:`merged_map`: the LSCM map, SLIM's from it when LSCM is beyond L2
    1.002 and within MERGE_TRY_SLIM and SLIM is lower and valid, kept within MERGE_STRETCH; then
    chart_ok and the fill): ``(code, UV, fill)``, code :data:`MERGED`, :data:`REJECTED`, or
    :data:`UNDECIDED` where the chain would need more (libigl's LSCM or harmonic map, the grid
    scan of overlaps) and decides from the start (the same maps and answers: the same kernels on
    the same arrays, as :func:`~uvtool.unwrapping.small_charts.small_maps` does for charts)."""
    none = np.empty((0, 2))
    manifold = _edge_summary(F)[0]
    if not manifold:
        return UNDECIDED, none, 0.0
    loop = _longest_loop(F)
    if len(loop) < 2:
        return UNDECIDED, none, 0.0
    P = _projected(V, normal, next_axis)
    b = lscm.principal_pins(P, loop)
    if b[0] == b[1]:
        return UNDECIDED, none, 0.0
    pinned = np.empty((2, 2))
    for i in range(2):
        pinned[i, 0], pinned[i, 1] = P[b[i], 0], P[b[i], 1]
    found, raw = lscm._dense_lscm_found(V, F, b, pinned)
    if not found:
        return UNDECIDED, none, 0.0
    UV, A, finite, free = _finished(raw, F)
    if not finite:
        return UNDECIDED, none, 0.0
    st = _chart_l2(V, F, UV, DEGENERATE_AREA, UV_LIMIT)
    if st > MERGE_TRY_SLIM:
        return REJECTED, none, 0.0
    over = -2  # the chosen map's overlap test: -2 not run yet
    if slim and st > SLIM_SKIP_STRETCH_SMALL:
        if not free:  # SLIM would start from the harmonic map
            return UNDECIDED, none, 0.0
        over = _overlap_free(UV, F)
        if over < 0:
            return UNDECIDED, none, 0.0
        if over == 1:  # SLIM starts only from a map without overlaps
            code, sUV, sA, s_over = _slim_candidate(V, F, UV, steps_back)
            if code < 0:
                return UNDECIDED, none, 0.0
            if code == 1 and s_over == 1:  # flip- and overlap-free (a -2 or 0 is neither)
                s_st = _chart_l2(V, F, sUV, DEGENERATE_AREA, UV_LIMIT)
                if s_st < st:
                    UV, A, st, over = sUV, sA, s_st, 1
    if st > MERGE_STRETCH:
        return REJECTED, none, 0.0
    ok = _ok(False, A, UV, F, area_3d, min_area, over)
    if ok < 0:
        return UNDECIDED, none, 0.0
    if ok == 0:
        return REJECTED, none, 0.0
    box = 0.0
    if UV.shape[0] >= 3:
        box = _min_box(UV)[1]  # -1: fewer than three hull points, min_box's area 0
    return MERGED, UV, (_uv_area(UV, F) / box if box > 0 else 1.0)


def trials(jobs: list[tuple]) -> list:
    """:func:`trial` of each of ``jobs`` (its arguments), in order: a worker's call."""
    return [trial(*args) for args in jobs]
