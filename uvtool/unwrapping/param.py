"""Parametrising one chart: planar (in its normal cone), and libigl's LSCM,
harmonic, ARAP and SLIM, with the checks that decide whether a chart passes.

All functions take a chart as ``V`` (p, 3), ``F`` (q, 3) local arrays and
return ``UV`` (p, 2) float64, or raise :class:`ChartFailed` when the method
cannot handle the chart (not a disk, solver breakdown); the caller splits
the chart and tries again.
"""

from __future__ import annotations

import igl
import numpy as np

from ..projection.frames import frame
from ..metrics.distortion import face_distortion
from ..metrics.injectivity import simple_boundary_loop
from ..metrics.overlap import find_overlaps
from ..connectivity import topology
from ..geometry import double_areas, stretch_l2

__all__ = ["METHODS", "ChartFailed", "parametrize", "chart_ok", "is_disk"]

METHODS = ("lscm", "harmonic", "arap", "slim", "planar")


class ChartFailed(Exception):
    """This method cannot parametrise this chart as it is (internal: the chart gets split)."""


def is_disk(V: np.ndarray, F: np.ndarray) -> bool:
    """True for a connected manifold chart with one boundary loop and Euler characteristic 1."""
    t = topology(V, F).counts
    return (
        t.components == 1
        and t.boundary_loops == 1
        and t.euler_characteristic == 1
        and t.non_manifold_edges == 0
        and t.non_manifold_vertices == 0
        and t.orientation_conflicts == 0
    )


def planar_chart(V: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Orthographic projection onto the plane perpendicular to ``normal``."""
    e1, e2 = frame(np.asarray(normal, dtype=np.float64))
    return np.column_stack([V @ e1, V @ e2])


def _orient(UV: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Mirror u if most of the UV area is clockwise (a mirrored but valid map)."""
    if double_areas(UV, F).sum() < 0:
        UV = UV * [-1.0, 1.0]
    return UV


def _lscm(V, F, normal):
    bnd = igl.boundary_loop(F)
    if len(bnd) < 2:
        raise ChartFailed("no boundary")
    P = planar_chart(V, normal)
    # Pin the two boundary vertices farthest apart along the chart's main direction.
    d = P[bnd] - P[bnd].mean(axis=0)
    _, _, vt = np.linalg.svd(d, full_matrices=False)
    t = d @ vt[0]
    b = np.array([bnd[np.argmin(t)], bnd[np.argmax(t)]], dtype=np.int64)
    if b[0] == b[1]:
        raise ChartFailed("degenerate boundary")
    UV, _ = igl.lscm(V, F, b, P[b])
    return UV[:, :2]


def _harmonic(V, F):
    if not is_disk(V, F):
        raise ChartFailed("not a disk")
    bnd = igl.boundary_loop(F)
    bc = igl.map_vertices_to_circle(np.asfortranarray(V), bnd.astype(np.int32))
    UV = igl.harmonic(V, F, bnd, bc, 1)
    return UV[:, :2]


def _arap(V, F):
    UV0 = _orient(_harmonic(V, F), F)
    data = igl.ARAPData()
    data.max_iter = 50
    data.with_dynamics = True  # regularises the unconstrained system, as libigl's tutorial 503 does
    try:
        igl.arap_precomputation(V, F, 2, np.zeros(0, dtype=np.int32), data)
    except RuntimeError:
        raise ChartFailed("ARAP precomputation failed") from None
    return igl.arap_solve(np.zeros((0, 2)), data, UV0)[:, :2]


def _slim(V, F, UV0, iterations=2):
    """SLIM on the symmetric Dirichlet energy from the flip-free start ``UV0``."""
    data = igl.slim_precompute(
        np.asfortranarray(V), np.asfortranarray(F.astype(np.int32)), np.asfortranarray(UV0),
        igl.MappingEnergyType.SYMMETRIC_DIRICHLET, np.zeros(0, dtype=np.int32), np.zeros((0, 2), order="F"), 0.0,
    )
    return np.asarray(igl.slim_solve(data, iterations))[:, :2]


SLIM_SKIP_STRETCH = 1.01
SLIM_SKIP_STRETCH_SMALL = 1.002  # charts of at most SLIM_SMALL_FACES faces: SLIM is cheap there
SLIM_SMALL_FACES = 1000


def chart_stretch(V: np.ndarray, F: np.ndarray, UV: np.ndarray) -> float:
    """L2 stretch of one chart (normalised within the chart; 1 for an isometry up to scale)."""
    fd = face_distortion(V, F, UV, F)
    w = fd.area_3d[fd.measured]
    if not w.sum() > 0:
        return 1.0
    return stretch_l2(fd.s1[fd.measured], fd.s2[fd.measured], w)


def _flip_free(UV, F) -> bool:
    return bool(np.isfinite(UV).all() and (double_areas(UV, F) > 0).all())


def candidates(V: np.ndarray, F: np.ndarray, methods, normal: np.ndarray, skip_isometric: bool = False):
    """Yield ``(method, UV)`` for ``methods`` in order, each computed at most once.

    ``flat`` is the in-cone projection, offered only when it is already within
    L2 1.01 of an isometry (small, nearly flat charts; single faces exactly).
    ``slim`` starts from the first flip-free map among LSCM, harmonic and the
    in-cone projection, and is skipped when that start already overlaps itself
    (SLIM keeps no boundary apart, so it would only overlap more); its start is
    reused when ``lscm`` or ``planar`` come later. With ``skip_isometric``, a
    start already within L2 1.01 of an isometry (1.002 for charts of at most
    1000 faces, where SLIM is cheap) is offered as is, without SLIM.
    """
    cache: dict[str, np.ndarray | None] = {}

    def get(m):
        if m not in cache:
            try:
                cache[m] = _finish(_BASIC[m](V, F, normal), F)
            except (ChartFailed, RuntimeError):  # libigl raises RuntimeError when a solve breaks down
                cache[m] = None
        return cache[m]

    for m in methods:
        if m == "flat":  # the in-cone projection, only where it is already nearly isometric
            UV = get("planar")
            if UV is not None and _flip_free(UV, F) and chart_stretch(V, F, UV) <= SLIM_SKIP_STRETCH:
                yield "planar", UV
            continue
        if m == "slim":
            starts = (get(name) for name in ("lscm", "harmonic", "planar"))  # lazily, in order
            start = next((UV for UV in starts if UV is not None and _flip_free(UV, F)), None)
            if start is None or find_overlaps(start[F], np.ones(len(F), dtype=bool)).pairs:
                continue
            skip = SLIM_SKIP_STRETCH_SMALL if len(F) <= SLIM_SMALL_FACES else SLIM_SKIP_STRETCH
            if skip_isometric and chart_stretch(V, F, start) <= skip:
                yield m, start  # already nearly isometric: SLIM would change next to nothing
                continue
            try:
                UV = _finish(_slim(V, F, start), F)
            except (ChartFailed, RuntimeError):
                continue
        else:
            UV = get(m)
        if UV is not None:
            yield m, UV


def _finish(UV, F):
    UV = np.asarray(UV, dtype=np.float64)
    if not np.isfinite(UV).all():
        raise ChartFailed("solver produced non-finite UVs")
    return _orient(UV, F)


_BASIC = {
    "planar": lambda V, F, normal: planar_chart(V, normal),
    "lscm": _lscm,
    "harmonic": lambda V, F, normal: _harmonic(V, F),
    "arap": lambda V, F, normal: _arap(V, F),
}


def parametrize(V: np.ndarray, F: np.ndarray, method: str, normal: np.ndarray) -> np.ndarray:
    """UVs of one chart by ``method`` (one of :data:`METHODS`), counter-clockwise.

    Raises
    ------
    ChartFailed
        If the method cannot handle this chart.
    """
    if method not in METHODS:
        raise ValueError(f"unknown chart method {method!r}")
    for _, UV in candidates(V, F, [method], normal):
        return UV
    raise ChartFailed(f"{method} cannot parametrise this chart")


MAX_COMPRESSION = 1e4


def chart_ok(UV: np.ndarray, F: np.ndarray, area_3d: np.ndarray, min_area: float = 0.0) -> bool:
    """A chart passes when no face with 3D area is flipped, or compressed more
    than :data:`MAX_COMPRESSION` times below the chart's mean UV/3D area ratio,
    or smaller than ``min_area`` once the chart is scaled to UV area = 3D area
    (packing would collapse it), and no two of its faces overlap (certified by
    its one simple boundary loop when it has one, else by the all-pairs test)."""
    a = double_areas(UV, F) / 2
    real = area_3d > 0
    if (a[real] <= 0).any():
        return False
    mean_ratio = a[real].sum() / area_3d[real].sum()
    if (a[real] < area_3d[real] * mean_ratio / MAX_COMPRESSION).any():
        return False
    if (a[real] / mean_ratio < min_area).any():
        return False
    if (a > 0).all() and simple_boundary_loop(UV, F):
        return True  # every face counter-clockwise inside one simple boundary loop: injective
    return find_overlaps(UV[F], np.ones(len(F), dtype=bool)).pairs == 0
