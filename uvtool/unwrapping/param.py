"""Parametrising one chart: planar (in its normal cone), and libigl's LSCM,
harmonic, ARAP and SLIM (the checks that decide whether a map passes are
:mod:`~uvtool.unwrapping.chart_checks`).

A chart is a :class:`Chart` (local ``V`` (p, 3), ``F`` (q, 3), its cone's
normal and face areas, with its projection and boundary loop computed once);
every method returns ``UV`` (p, 2) float64 or raises :class:`ChartFailed` when
it cannot handle the chart (not a disk, solver breakdown), and the caller
splits the chart and tries again. :func:`candidates` wraps each map in a
:class:`Candidate` whose checks (signed areas, flips, stretch, overlaps) are
computed once however many decisions read them.
"""

from __future__ import annotations

from dataclasses import dataclass

import igl
import numba
import numpy as np

from ..projection.frames import NEXT_AXIS
from ..metrics.overlap import overlap_free
from ..geometry import double_areas, face_areas
from ..metrics.distortion import pairwise_sum, chart_l2
from . import slim
from .boundary import boundary_loop
from .chart_checks import is_disk, is_manifold
from .lscm import lscm, principal_pins

__all__ = ["METHODS", "ChartFailed", "Chart", "Candidate", "candidates", "parametrize", "chart_stretch"]

METHODS = ("lscm", "harmonic", "arap", "slim", "planar")


class ChartFailed(Exception):
    """This method cannot parametrise this chart as it is (internal: the chart gets split)."""


class cached_property:  # noqa: N801 (a drop-in for functools.cached_property)
    """``functools.cached_property`` without its lock: computed on first access and kept in
    the instance's ``__dict__``, which then shadows it (Python 3.12 dropped the lock for the
    same reason). Python 3.11's takes one shared RLock per first access: 160k of them, one
    per chart and candidate check, cost the 3,000-part mesh's chart jobs 0.75 s of a 10 s
    profile. Charts and candidates live on one thread, so no access races another."""

    def __init__(self, fn):
        self.fn, self.__doc__, self.name = fn, fn.__doc__, fn.__name__

    def __set_name__(self, owner, name) -> None:
        self.name = name

    def __get__(self, obj, owner=None):
        if obj is None:
            return self
        value = obj.__dict__[self.name] = self.fn(obj)
        return value


def planar_chart(V: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Orthographic projection (p, 2) of ``V`` (p, 3) onto the plane perpendicular to the
    unit ``normal``, on the axes of :func:`~uvtool.projection.frames.frame`."""
    return _projected(np.ascontiguousarray(V, dtype=np.float64), np.ascontiguousarray(normal, dtype=np.float64),
                      NEXT_AXIS)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _projected(V, axis, next_axis):  # pragma: no cover - numba
    """:func:`planar_chart` in one call (the frame and the two products in numpy cost 17 µs a
    chart, 1.7 here; every chart and merge trial is projected): the frame's rule restated
    (e1 the coordinate axis after the dominant one, made perpendicular to ``axis``; e2 =
    axis x e1), with the same BLAS dot products, so the same bits (a test compares them)."""
    k = 0
    for i in range(1, 3):
        if abs(axis[i]) > abs(axis[k]):
            k = i
    ref = next_axis[k].copy()
    e1 = ref - axis * np.dot(ref, axis)
    e1 = e1 / np.sqrt(np.dot(e1, e1))
    e2 = np.array([axis[1] * e1[2] - axis[2] * e1[1], axis[2] * e1[0] - axis[0] * e1[2],
                   axis[0] * e1[1] - axis[1] * e1[0]])
    out = np.empty((V.shape[0], 2))
    if V.shape[0] == 1:  # numpy's product of one row is a plain sum, not BLAS's
        out[0, 0] = V[0, 0] * e1[0] + V[0, 1] * e1[1] + V[0, 2] * e1[2]
        out[0, 1] = V[0, 0] * e2[0] + V[0, 1] * e2[1] + V[0, 2] * e2[2]
        return out
    out[:, 0] = np.dot(V, e1)
    out[:, 1] = np.dot(V, e2)
    return out


def _orient(UV: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Mirror u if most of the UV area is clockwise (a mirrored but valid map)."""
    if double_areas(UV, F).sum() < 0:
        UV = UV * [-1.0, 1.0]
    return UV


def _lscm(chart: "Chart") -> np.ndarray:
    if not chart.manifold:
        raise ChartFailed("not a manifold chart")
    bnd = chart.loop
    if len(bnd) < 2:
        raise ChartFailed("no boundary")
    P = chart.projection
    b = principal_pins(P, np.ascontiguousarray(bnd, dtype=np.int64))  # farthest apart along the main direction
    if b[0] == b[1]:
        raise ChartFailed("degenerate boundary")
    return lscm(chart.flat_V, chart.F, b, P[b], P, bnd)


def _harmonic(V, F):
    if not is_disk(V, F):
        raise ChartFailed("not a disk")
    bnd = boundary_loop(F)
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


def _slim(V, F, UV0, iterations=1):
    """SLIM on the symmetric Dirichlet energy from the flip-free start ``UV0`` (the chart
    manifold: :attr:`Chart.manifold`). One iteration of libigl's: a second moved the L2
    stretch of the benchmark meshes, the torus knot, tubes and noisy spheres by at most
    1e-4 and cost 5-20% of their unwrap (the precomputation is about half of one call).
    Charts over :data:`~uvtool.unwrapping.slim.LARGE_FACES` faces take
    :func:`uvtool.unwrapping.slim.slim` (libigl's factors its system exactly: 4-6x the cost
    there, and more than linear in the chart); charts of at most
    :data:`~uvtool.unwrapping.slim.DENSE_VERTICES` vertices
    :func:`uvtool.unwrapping.slim.dense_slim` (the same iteration solved densely in one
    numba call: on the 10,203 SLIM charts of the 3,000-part benchmark 2.6 -> 0.5 s, mean L2
    1.003424 -> 1.003441 from 1.008455, 99% of the charts within 8e-5 of libigl's)."""
    if len(V) <= slim.DENSE_VERTICES:
        UV = slim.dense_slim(V, F, UV0)
        for _ in range(iterations - 1):
            UV = UV if UV is None else slim.dense_slim(V, F, UV)
        if UV is not None:
            return UV
    if len(F) > slim.LARGE_FACES:
        return slim.slim(V, F, UV0)
    data = igl.slim_precompute(
        np.asfortranarray(V), np.asfortranarray(F.astype(np.int32)), np.asfortranarray(UV0),
        igl.MappingEnergyType.SYMMETRIC_DIRICHLET, np.zeros(0, dtype=np.int32), np.zeros((0, 2), order="F"), 0.0,
    )
    return np.asarray(igl.slim_solve(data, iterations))[:, :2]


SLIM_SKIP_STRETCH = 1.01
SLIM_SKIP_STRETCH_SMALL = 1.002  # charts of at most SLIM_SMALL_FACES faces: SLIM is cheap there
SLIM_SMALL_FACES = 1000


@dataclass(eq=False)
class Chart:
    """One chart's geometry and what every candidate map of it reuses.

    Attributes
    ----------
    V : (p, 3) float64
    F : (q, 3) int64
    normal : (3,) float64
        Unit normal of the chart's cone (the in-cone projection's direction).
    area_3d : (q,) float64
        Surface area of every face.
    start_V : (p, 3) float64, optional
        Smoothed positions for the starting maps (see :attr:`flat_V`).
    """

    V: np.ndarray
    F: np.ndarray
    normal: np.ndarray
    area_3d: np.ndarray
    start_V: np.ndarray | None = None

    @property
    def flat_V(self) -> np.ndarray:
        """Positions the starting maps (projection, LSCM, harmonic) are computed on:
        ``start_V`` (the smoothed surface of a rough mesh) when given, else ``V``.
        SLIM and every measure use ``V``."""
        return self.V if self.start_V is None else self.start_V

    @cached_property
    def projection(self) -> np.ndarray:
        """(p, 2) orthographic projection of :attr:`flat_V` along ``normal``."""
        return planar_chart(self.flat_V, self.normal)

    @cached_property
    def manifold(self) -> bool:
        """:func:`is_manifold` of ``F``: what LSCM and SLIM need."""
        return is_manifold(self.F)

    @cached_property
    def loop(self) -> np.ndarray:
        """The (longest) boundary loop, vertex ids (:func:`~uvtool.unwrapping.boundary.boundary_loop`)."""
        return boundary_loop(self.F)


@dataclass(eq=False)
class Candidate:
    """A map ``UV`` (p, 2) of ``chart`` by ``method``, counter-clockwise by
    majority of area, with its checks computed once."""

    method: str
    UV: np.ndarray
    chart: Chart

    @cached_property
    def double_areas(self) -> np.ndarray:
        """(q,) twice the signed UV area of every face."""
        return double_areas(self.UV, self.chart.F)

    @cached_property
    def flip_free(self) -> bool:
        return bool(np.isfinite(self.UV).all() and (self.double_areas > 0).all())

    @cached_property
    def stretch(self) -> float:
        """L2 stretch (normalised within the chart; 1 for an isometry up to scale)."""
        return chart_stretch(self.chart.V, self.chart.F, self.UV)

    @cached_property
    def overlap_free(self) -> bool:
        """No two faces overlap (certified from the chart's boundary when it can be,
        else by the pairwise test)."""
        return overlap_free(self.UV, self.chart.F)


def chart_stretch(V: np.ndarray, F: np.ndarray, UV: np.ndarray) -> float:
    """L2 stretch of one chart (normalised within the chart; 1 for an isometry up to scale):
    :func:`~uvtool.metrics.distortion.chart_l2`."""
    return chart_l2(V, F, UV)


def candidates(chart: Chart, methods, skip_isometric: bool = False):
    """Yield a :class:`Candidate` for each of ``methods`` in order, each map computed at most once.

    ``flat`` is the in-cone projection, offered only when it is already within
    L2 1.01 of an isometry (small, nearly flat charts; single faces exactly).
    ``slim`` starts from the first flip-free map among LSCM, harmonic and the
    in-cone projection, and is skipped when that start already overlaps itself
    (SLIM keeps no boundary apart, so it would only overlap more); its start is
    reused when ``lscm`` or ``planar`` come later. With ``skip_isometric``, a
    start already within L2 1.01 of an isometry (1.002 for charts of at most
    1000 faces, where SLIM is cheap) is offered as is, without SLIM.
    """
    cache: dict[str, Candidate | None] = {}

    def get(m):
        if m not in cache:
            try:
                cache[m] = _finish(m, _BASIC[m](chart), chart)
            except (ChartFailed, RuntimeError):  # libigl raises RuntimeError when a solve breaks down
                cache[m] = None
        return cache[m]

    for m in methods:
        if m == "flat":  # the in-cone projection, only where it is already nearly isometric
            c = get("planar")
            if c is not None and c.flip_free and c.stretch <= SLIM_SKIP_STRETCH:
                yield c
            continue
        if m == "slim":
            starts = (get(name) for name in ("lscm", "harmonic", "planar"))  # lazily, in order
            start = next((c for c in starts if c is not None and c.flip_free), None)
            if start is None or not start.overlap_free or not chart.manifold:
                continue
            skip = SLIM_SKIP_STRETCH_SMALL if len(chart.F) <= SLIM_SMALL_FACES else SLIM_SKIP_STRETCH
            if skip_isometric and start.stretch <= skip:
                yield Candidate(m, start.UV, chart)  # already nearly isometric: SLIM would change next to nothing
                continue
            try:
                c = _finish(m, _slim(chart.V, chart.F, start.UV), chart)
            except (ChartFailed, RuntimeError):
                continue
            c = _relaxed_part(c, start)
        else:
            c = get(m)
        if c is not None:
            yield c


SLIM_STEPS_BACK = (0.5, 0.25)


def _relaxed_part(c: Candidate, start: Candidate) -> Candidate:
    """SLIM's map, or, when it folds or overlaps (its energy keeps faces from
    flipping but not the boundary from crossing itself, which it does on rough
    charts), the furthest of :data:`SLIM_STEPS_BACK` along the way from the
    valid start that is still valid; SLIM's own map if none is (it fails the
    checks and the chart is split)."""
    if c.flip_free and c.overlap_free:
        return c
    for t in SLIM_STEPS_BACK:
        part = _finish(c.method, start.UV + t * (c.UV - start.UV), c.chart)
        if part.flip_free and part.overlap_free:
            return part
    return c


def _finish(method: str, UV: np.ndarray, chart: Chart) -> Candidate:
    UV = np.ascontiguousarray(UV, dtype=np.float64)
    areas, total, finite, positive, negative = _signed_double_areas(UV, np.ascontiguousarray(chart.F, dtype=np.int64))
    if not finite:
        raise ChartFailed("solver produced non-finite UVs")
    if total < 0:  # mirrored but valid: mirror u back
        UV, areas, positive = UV * [-1.0, 1.0], -areas, negative
    c = Candidate(method, UV, chart)
    c.double_areas, c.flip_free = areas, positive
    return c


@numba.njit(cache=True, nogil=True)
def _signed_double_areas(UV, F):  # pragma: no cover - numba
    """:func:`~uvtool.geometry.double_areas` of ``UV`` (p, 2) on ``F`` (q, 3) (the same
    bits), their sum as numpy sums them (:func:`~uvtool.metrics.distortion.pairwise_sum`),
    whether every UV is finite, and whether every area is positive, and every one negative:
    a candidate's set-up and flip test in one call (the numpy steps cost 50 µs a chart, and a
    3,000-part unwrap finishes 50k candidate maps)."""
    finite = True
    for i in range(UV.shape[0]):
        finite &= np.isfinite(UV[i, 0]) and np.isfinite(UV[i, 1])
    q = F.shape[0]
    areas = np.empty(q)
    positive = negative = True
    for f in range(q):
        a, b, c = F[f, 0], F[f, 1], F[f, 2]
        areas[f] = (UV[b, 0] - UV[a, 0]) * (UV[c, 1] - UV[a, 1]) - (UV[b, 1] - UV[a, 1]) * (UV[c, 0] - UV[a, 0])
        positive &= areas[f] > 0
        negative &= areas[f] < 0
    return areas, pairwise_sum(areas, 0, q), finite, positive, negative


_BASIC = {
    "planar": lambda chart: chart.projection,
    "lscm": _lscm,
    "harmonic": lambda chart: _harmonic(chart.flat_V, chart.F),
    "arap": lambda chart: _arap(chart.V, chart.F),
}


def parametrize(V: np.ndarray, F: np.ndarray, method: str, normal: np.ndarray) -> np.ndarray:
    """UVs (p, 2) of one chart ``V`` (p, 3), ``F`` (q, 3) by ``method`` (one
    of :data:`METHODS`), counter-clockwise.

    Raises
    ------
    ChartFailed
        If the method cannot handle this chart.
    """
    if method not in METHODS:
        raise ValueError(f"unknown chart method {method!r}")
    for c in candidates(Chart(V, F, np.asarray(normal, dtype=np.float64), face_areas(V, F)), [method]):
        return c.UV
    raise ChartFailed(f"{method} cannot parametrise this chart")
