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

from ..frames import frame
from ..metrics.overlap import find_overlaps
from ..topology import double_areas, topology

__all__ = ["METHODS", "ChartFailed", "parametrize", "chart_ok", "is_disk"]

METHODS = ("lscm", "harmonic", "arap", "slim", "planar")


class ChartFailed(Exception):
    """This method cannot parametrise this chart as it is (internal: the chart gets split)."""


def is_disk(V: np.ndarray, F: np.ndarray) -> bool:
    """True for a connected manifold chart with one boundary loop and Euler characteristic 1."""
    t = topology(V, F)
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
    igl.arap_precomputation(V, F, 2, np.zeros(0, dtype=np.int32), data)
    return igl.arap_solve(np.zeros((0, 2)), data, UV0)[:, :2]


def _slim(V, F, normal, iterations=3):
    """SLIM on the symmetric Dirichlet energy from the first flip-free start among
    LSCM, harmonic (disks) and the in-cone projection."""
    UV0 = None
    for start in (lambda: _lscm(V, F, normal), lambda: _harmonic(V, F), lambda: planar_chart(V, normal)):
        try:
            candidate = _orient(np.asarray(start(), dtype=np.float64), F)
        except ChartFailed:
            continue
        if np.isfinite(candidate).all() and (double_areas(candidate, F) > 0).all():
            UV0 = candidate
            break
    if UV0 is None:
        raise ChartFailed("no flip-free start")
    data = igl.slim_precompute(
        np.asfortranarray(V), np.asfortranarray(F.astype(np.int32)), np.asfortranarray(UV0),
        igl.MappingEnergyType.SYMMETRIC_DIRICHLET, np.zeros(0, dtype=np.int32), np.zeros((0, 2), order="F"), 0.0,
    )
    return np.asarray(igl.slim_solve(data, iterations))[:, :2]


def parametrize(V: np.ndarray, F: np.ndarray, method: str, normal: np.ndarray) -> np.ndarray:
    """UVs of one chart by ``method`` (one of :data:`METHODS`), counter-clockwise.

    Raises
    ------
    ChartFailed
        If the method cannot handle this chart.
    """
    if method == "planar":
        UV = planar_chart(V, normal)
    elif method == "lscm":
        UV = _lscm(V, F, normal)
    elif method == "harmonic":
        UV = _harmonic(V, F)
    elif method == "arap":
        UV = _arap(V, F)
    elif method == "slim":
        UV = _slim(V, F, normal)
    else:
        raise ValueError(f"unknown chart method {method!r}")
    UV = np.asarray(UV, dtype=np.float64)
    if not np.isfinite(UV).all():
        raise ChartFailed("solver produced non-finite UVs")
    return _orient(UV, F)


def chart_ok(UV: np.ndarray, F: np.ndarray, area_3d: np.ndarray) -> bool:
    """A chart passes when no face with 3D area is flipped or collapsed in UV and
    no two of its faces overlap."""
    a = double_areas(UV, F)
    scale = float(np.ptp(UV, axis=0).max()) or 1.0
    real = area_3d > 0
    if (a[real] <= 1e-12 * scale**2).any():
        return False
    T = UV[F]
    return find_overlaps(T, np.ones(len(F), dtype=bool)).pairs == 0
