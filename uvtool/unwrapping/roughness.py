"""Rough surfaces: how rough each connected part is, and the smoothed normals
and positions a rough part's charts grow and are first mapped on.

On a rough surface of at least 2000 faces (:func:`roughness` above 7
degrees: scans, noise; every corpus mesh measures at most 5.3; judged for
each connected part, so a scan beside modelled parts is rough) the face
normals say little about the shape, and growing on them gives thousands of
tiny charts (22,837 on an 82k-face icosphere with 2% radial noise, 140 s,
utilization 0.24); charts then grow on normals smoothed by 20 rounds of
averaging with the edge neighbours, and every chart is first mapped on the
smooth shape under the noise (positions smoothed by as many rounds,
:func:`smoothed_positions`), where LSCM does not fold, then relaxed by SLIM
on the real positions from that flip-free start. There: 130 charts, L2 1.23,
11.7 s, utilization 0.69 (mapping the rough positions directly made LSCM
fold and split the charts down to 508: L2 1.39, 18.8 s).

Each connected part is judged on its own: a scan beside modelled parts
(boxes, a base) is rough however much area the modelled parts have, and they
keep their own normals.
"""

from __future__ import annotations

import numba
import numpy as np

from ..csr import both_ways
from ..geometry import bbox_diagonal
from ..radix import stable_argsort
from ..threads import over_rows

__all__ = ["roughness", "part_roughness", "growth_normals", "smoothed_normals", "smoothed_positions", "smooth_start"]

ROUGH_DEGREES = 7.0
ROUGH_MIN_FACES = 2000  # below this a mesh is modelled, not scanned: its normals mean what they say
SMOOTHING_ITERATIONS = 20
CREASE_DEGREES = 60.0  # neighbours further apart than this are across a crease, not noise


def _neighbour_mean(start, nbr, x, weights, cos_near, out) -> None:
    """:func:`_neighbour_mean_rows` of every face, rows side by side on the threads."""
    over_rows(len(start) - 1, lambda lo, hi: _neighbour_mean_rows(start, nbr, x, weights, cos_near, out, lo, hi),
              least=1 << 15)


@numba.njit(cache=True, nogil=True)
def _neighbour_mean_rows(start, nbr, x, weights, cos_near, out, lo, hi):  # pragma: no cover - numba
    """out[f] = unit(w_f x_f + sum of w_g x_g over the edge neighbours g of f) for faces
    ``lo..hi``, ``x`` (m, 3), ``weights`` (m,); with ``cos_near`` > -1 only the neighbours
    whose ``x`` lies within that cosine of f's (the same side of a crease). Zero where the
    sum cancels."""
    for f in range(lo, hi):
        tx, ty, tz = weights[f] * x[f, 0], weights[f] * x[f, 1], weights[f] * x[f, 2]
        for k in range(start[f], start[f + 1]):
            g = nbr[k]
            if cos_near > -1.0 and x[f, 0] * x[g, 0] + x[f, 1] * x[g, 1] + x[f, 2] * x[g, 2] < cos_near:
                continue
            tx += weights[g] * x[g, 0]
            ty += weights[g] * x[g, 1]
            tz += weights[g] * x[g, 2]
        norm = np.sqrt(tx * tx + ty * ty + tz * tz)
        if norm > 0.0:
            out[f, 0], out[f, 1], out[f, 2] = tx / norm, ty / norm, tz / norm
        else:
            out[f, 0], out[f, 1], out[f, 2] = 0.0, 0.0, 0.0


def roughness(start: np.ndarray, nbr: np.ndarray, unit: np.ndarray, areas: np.ndarray) -> float:
    """Area-weighted median angle, in degrees, between each face's normal and
    the area-weighted mean normal of itself and its edge neighbours on the
    same side of any crease (within :data:`CREASE_DEGREES`).

    ``start``, ``nbr``: the face adjacency (:func:`~uvtool.unwrapping.charts.face_adjacency`); ``unit``
    (m, 3) unit normals; ``areas`` (m,). Measured here: 0 on flat and boxy
    meshes, 0.04-0.15 on smooth icospheres, 0-5.3 on every corpus mesh (pizza
    the highest), 2.8-10 with 0.2% radial noise, 7-12 with 0.5%, 10-12 with 2%
    (heavy noise saturates: its neighbours fall beyond the crease angle).
    """
    return float(part_roughness(start, nbr, unit, areas, np.zeros(len(areas), np.int64), 1)[0])


def part_roughness(start: np.ndarray, nbr: np.ndarray, unit: np.ndarray, areas: np.ndarray, part: np.ndarray,
                   count: int) -> np.ndarray:
    """(count,) :func:`roughness` of each part: the area-weighted median over
    the faces with ``part`` (m,) == k (0 for a part of no area). A scan beside
    boxes is rough however much area the boxes have."""
    ok = areas > 0
    out = np.zeros(count)
    if not ok.any():
        return out
    mean = np.empty_like(unit)
    _neighbour_mean(start, nbr, unit, areas, np.cos(np.radians(CREASE_DEGREES)), mean)
    cosine = np.einsum("ij,ij->i", unit, mean)
    del mean  # (m, 3): 126 MB at 5M faces, not kept through the sort below
    angle = np.degrees(np.arccos(np.clip(cosine[ok], -1.0, 1.0)))
    del cosine
    group = part[ok]
    order = stable_argsort(group * 256.0 + angle)  # by part, then angle (angles lie in [0, 180])
    group, angle, cum = group[order], angle[order], np.cumsum(areas[ok][order])
    first = np.searchsorted(group, np.arange(count))
    last = np.searchsorted(group, np.arange(count), side="right") - 1
    has = last >= first
    before = np.where(first > 0, cum[np.maximum(first - 1, 0)], 0.0)[has]
    half = before + (cum[last[has]] - before) / 2  # the median's place in the running total
    out[has] = angle[np.clip(np.searchsorted(cum, half), first[has], last[has])]
    return out


def smoothed_normals(start: np.ndarray, nbr: np.ndarray, unit: np.ndarray, areas: np.ndarray,
                     iterations: int) -> np.ndarray:
    """(m, 3) unit face normals after ``iterations`` rounds of averaging with
    the edge neighbours, area-weighted: what charts grow on when the surface
    is rough. Creases do not stop it (on heavy noise most neighbours lie
    beyond :data:`CREASE_DEGREES`, and the noise would stay)."""
    x, y = np.array(unit, dtype=np.float64), np.empty_like(unit, dtype=np.float64)  # a copy: both are written
    for _ in range(iterations):
        _neighbour_mean(start, nbr, x, areas, -2.0, y)
        x, y = y, x
    return x


def smoothed_positions(Vw: np.ndarray, edges: np.ndarray, iterations: int) -> np.ndarray:
    """(n, 3) welded positions after ``iterations`` rounds of moving every vertex
    halfway to the mean of its edge neighbours (uniform Laplacian, λ = 1/2).

    On a rough surface this is the smooth shape under the noise: charts are
    first mapped on it, where LSCM does not fold, and that flip-free map is
    SLIM's start on the real positions (a UV layout's flips depend on the UVs
    alone, so the start stays valid whatever the real surface is)."""
    n = len(Vw)
    # Larger end first: with the edges sorted, each vertex then lists its neighbours in edge order.
    start, nbr, _ = both_ways(np.ascontiguousarray(edges[:, 1], dtype=np.int64),
                              np.ascontiguousarray(edges[:, 0], dtype=np.int64), n)
    X, Y = np.array(Vw, dtype=np.float64), np.empty((n, 3))
    for _ in range(iterations):  # each round's rows side by side on the threads
        over_rows(n, lambda lo, hi: _halfway_to_mean(start, nbr, X, Y, lo, hi), least=1 << 15)
        X, Y = Y, X
    return X


@numba.njit(cache=True, nogil=True)
def _halfway_to_mean(start, nbr, X, out, lo, hi):  # pragma: no cover - numba
    """out[v] = (X[v] + mean of X over v's neighbours) / 2 for vertices ``lo..hi``; X[v] for a
    vertex on no edge."""
    for v in range(lo, hi):
        k = start[v + 1] - start[v]
        if k == 0:
            out[v, 0], out[v, 1], out[v, 2] = X[v, 0], X[v, 1], X[v, 2]
            continue
        tx, ty, tz = 0.0, 0.0, 0.0
        for i in range(start[v], start[v + 1]):
            g = nbr[i]
            tx += X[g, 0]
            ty += X[g, 1]
            tz += X[g, 2]
        out[v, 0], out[v, 1], out[v, 2] = 0.5 * (X[v, 0] + tx / k), 0.5 * (X[v, 1] + ty / k), 0.5 * (X[v, 2] + tz / k)


def growth_normals(start: np.ndarray, nbr: np.ndarray, unit: np.ndarray, areas: np.ndarray,
                   parts: tuple[int, np.ndarray]) -> tuple[np.ndarray, np.ndarray, int, float]:
    """The normals charts grow on: each connected part of at least
    :data:`ROUGH_MIN_FACES` faces rougher than :data:`ROUGH_DEGREES` on its
    smoothed normals, every other face on its own ``unit`` normal (m, 3).
    ``parts``: the mesh's connected parts, ``(count, labels)`` (:attr:`~uvtool.connectivity.Topology.parts`).

    Returns
    -------
    grow_on : (m, 3) unit normals
    rough_faces : (m,) bool, the faces of the rough parts
    smoothing : int, rounds of smoothing (0 when no part is rough)
    roughness : float, degrees: the roughest large part's (the roughest part's when none is large)
    """
    parts, part = parts
    rough_part = part_roughness(start, nbr, unit, areas, part, parts)
    large = np.bincount(part, minlength=parts) >= ROUGH_MIN_FACES
    rough_faces = ((rough_part > ROUGH_DEGREES) & large)[part]
    smoothing = SMOOTHING_ITERATIONS if rough_faces.any() else 0
    grow_on = unit
    if smoothing:  # the smoothed normals on the rough faces, the others' own: written in place (no (m, 3) copy)
        grow_on = smoothed_normals(start, nbr, unit, areas, smoothing)
        grow_on[~rough_faces] = unit[~rough_faces]
    rough = float(rough_part[large].max()) if large.any() else float(rough_part.max(initial=0.0))
    return grow_on, rough_faces, smoothing, rough


SMOOTH_EXTENT = 0.5  # smoothed positions are a chart's starting shape only while they keep this share of its size


def smooth_start(smooth: np.ndarray | None, vertices: np.ndarray, V: np.ndarray) -> np.ndarray | None:
    """The smoothed positions of a chart's vertices as its starting shape, or None (start on ``V``, the real ones).

    ``smooth`` (n, 3) holds the welded vertices' smoothed positions, NaN
    outside the rough parts (a chart lies in one part: all NaN or none).

    Smoothing irons out noise, but it also shrinks whatever is small beside the
    rough part (a box of 8 vertices collapses in 20 rounds), and a chart mapped
    on a collapsed shape comes back torn (L2 5-20, utilization 0.02, measured
    on a noisy sphere beside 60 small boxes): a chart whose smoothed bounding
    box keeps under :data:`SMOOTH_EXTENT` of its diagonal starts on its real
    shape. (Noise adds area, not extent: area would misjudge rough charts.)
    """
    if smooth is None or np.isnan(smooth[vertices[0], 0]):
        return None
    P = smooth[vertices]
    return P if bbox_diagonal(P) >= SMOOTH_EXTENT * bbox_diagonal(V) else None
