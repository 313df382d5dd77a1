"""Displacement: tessellate a mesh and move its vertices along their normals by a map.

``displace(mesh, map, height)``:

1. midpoint subdivision, ``subdivisions`` times (or until no edge is longer
   than ``max_edge``): each triangle becomes four; a new vertex per edge of
   ``F`` and a new corner value per edge of every per-corner index array
   (UVs, ``FUV``), so a UV seam stays a seam and the surface stays connected;
2. the height ``h`` of each vertex: a solid texture at its position (as
   :mod:`uvtool.texture.sources` evaluates them: positions centred on the
   bounding box and divided by its diagonal; the RGB mean), or an image
   sampled bilinearly at its UVs (the RGB mean, linear, with the wrap modes)
   and averaged over the vertex's corners, so the two sides of a seam move
   together;
3. ``V' = V + height * (h - midlevel) * n``, ``n`` the angle-weighted normal
   of the subdivided, undisplaced mesh; the output's normals are recomputed
   (angle-weighted) from the displaced surface.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import MeshDataError
from ..geometry import bbox_diagonal, bounds
from ..mesh import REPEAT, Mesh, UVSet
from .sources import SOLID, solid
from .tangents import vertex_normals
from .transfer import sample_bilinear

__all__ = ["MAX_FACES", "subdivide", "displace", "Displaced"]

MAX_FACES = 50_000_000  # subdivision beyond this is refused (each level multiplies faces by 4)


@dataclass(frozen=True)
class Displaced:
    """The result of :func:`displace`: the displaced mesh and a JSON-ready report."""

    mesh: Mesh
    report: dict


def subdivide(V: np.ndarray, F: np.ndarray, *corner_sets: tuple[np.ndarray, np.ndarray]):
    """One level of midpoint subdivision.

    Parameters
    ----------
    V : (n, 3) float64
    F : (m, 3) int64
    *corner_sets : (X, FX) pairs
        Per-corner attributes: values (k, d) and their (m, 3) indices.

    Returns
    -------
    V2 : (n + e, 3) float64
        The old vertices, then one midpoint per edge.
    F2 : (4 m, 3) int64
        Face ``f`` becomes faces ``4f .. 4f+3`` (its three corners, then the middle).
    sets : list of (X2, FX2)
        Each corner set subdivided the same way.
    """

    def split(X: np.ndarray, FX: np.ndarray):
        a, b = FX, np.roll(FX, -1, axis=1)  # edge j of a face runs corner j -> j+1
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        keys = lo.astype(np.int64) * len(X) + hi
        unique, inverse = np.unique(keys.ravel(), return_inverse=True)
        mids = (X[unique // len(X)] + X[unique % len(X)]) / 2.0
        m = len(X) + inverse.reshape(FX.shape)  # m[:, j]: the midpoint of edge j
        c0, c1, c2 = FX[:, 0], FX[:, 1], FX[:, 2]
        m01, m12, m20 = m[:, 0], m[:, 1], m[:, 2]
        F2 = np.stack([np.stack([c0, m01, m20], 1), np.stack([m01, c1, m12], 1), np.stack([m20, m12, c2], 1),
                       np.stack([m01, m12, m20], 1)], axis=1).reshape(-1, 3)
        return np.vstack([X, mids]), F2

    V2, F2 = split(V, F)
    return V2, F2, [split(X, FX) for X, FX in corner_sets]


def displace(mesh: Mesh, source: str, height: float, *, subdivisions: int | None = None, max_edge: float | None = None,
             uv_set: int = 0, midlevel: float = 0.0, image: np.ndarray | None = None, wrap=(REPEAT, REPEAT),
             params: dict | None = None, input_name: str | None = None) -> Displaced:
    """Displace ``mesh`` by a height map (see the module docstring).

    Parameters
    ----------
    mesh : Mesh
    source : str
        A solid texture name (:data:`uvtool.texture.sources.SOLID`) or ``image``
        (then ``image`` holds the pixels).
    height : float
        Displacement of height 1, in mesh units.
    subdivisions, max_edge : int or float, optional
        Levels of midpoint subdivision, or the longest edge allowed after it
        (the levels that take to it); default none.
    uv_set : int
        The UVs an image is sampled with.
    midlevel : float
        The height that does not move.
    image : (h, w, c) uint8, optional
    wrap : (int, int)
        The image's wrap modes.
    params : dict, optional
        Solid texture parameters (frequency, seed, octaves).

    Raises
    ------
    MeshDataError
        If the subdivision would exceed :data:`MAX_FACES`, or an image map
        is asked for a mesh without UVs.
    """
    if source not in SOLID and source != "image":
        raise MeshDataError(f"a height map is a solid texture ({', '.join(SOLID)}) or image:PATH, not {source!r}")
    if source == "image" and image is None:
        raise MeshDataError("an image height map needs its pixels")
    levels = _levels(mesh, subdivisions, max_edge)
    V, F = mesh.V, mesh.F
    sets = [(s.UV, s.FUV) for s in mesh.uv_sets]
    FM = mesh.FM
    for _ in range(levels):
        V, F, sets = subdivide(V, F, *sets)
        FM = np.repeat(FM, 4) if FM is not None else None
    uv_sets = tuple(UVSet(X, FX) for X, FX in sets)
    h = _heights(V, F, uv_sets, source, uv_set, image, wrap, dict(params or {}), mesh.V)
    n = vertex_normals(V, F)
    moved = V + (height * (h - midlevel))[:, None] * n
    out = Mesh(moved, F, uv_sets, vertex_normals(moved, F), F, mesh.materials, FM, name=mesh.name, source=mesh.source)
    report = {"input": input_name or mesh.source or mesh.name, "map": source, "height": float(height),
              "midlevel": float(midlevel), "subdivisions": levels, "faces": int(len(F)), "vertices": int(len(V)),
              "height_range": [float(h.min()), float(h.max())] if len(h) else [0.0, 0.0],
              "max_displacement": float(np.abs(height * (h - midlevel)).max()) if len(h) else 0.0}
    return Displaced(out, report)


def _levels(mesh: Mesh, subdivisions: int | None, max_edge: float | None) -> int:
    if subdivisions is not None and max_edge is not None:
        raise MeshDataError("give the subdivision levels or the longest edge, not both")
    levels = int(subdivisions or 0)
    if max_edge is not None:
        if max_edge <= 0:
            raise MeshDataError("the longest edge must be positive")
        P = mesh.V[mesh.F]
        longest = float(np.linalg.norm(P - np.roll(P, -1, axis=1), axis=2).max()) if len(P) else 0.0
        levels = max(0, math.ceil(math.log2(longest / max_edge))) if longest > max_edge else 0
    if levels < 0:
        raise MeshDataError("subdivision levels must be non-negative")
    faces = len(mesh.F) * 4**levels
    if faces > MAX_FACES:
        raise MeshDataError(f"{levels} subdivision level(s) would make {faces:,} faces, over the limit of "
                            f"{MAX_FACES:,}; subdivide less or allow a longer edge")
    return levels


def _heights(V, F, uv_sets, source, uv_set, image, wrap, params, V0) -> np.ndarray:
    """(n,) height of every vertex."""
    if source in SOLID:
        lo, hi = bounds(V0)
        P = (V - (lo + hi) / 2) / (bbox_diagonal(V0) or 1.0)
        return solid(source, P, params).mean(axis=1)
    if not uv_sets:
        raise MeshDataError("an image height map is sampled at the mesh's UVs, and it has none: "
                            "`uvtool unwrap` or `uvtool project` first")
    if uv_set >= len(uv_sets):
        raise MeshDataError(f"the mesh has {len(uv_sets)} UV set(s); there is no UV set {uv_set}")
    uv = uv_sets[uv_set]
    corner_h = sample_bilinear(image, uv.UV, wrap, srgb=False)[:, :3].mean(axis=1)[uv.FUV]  # (m, 3)
    total = np.bincount(F.ravel(), weights=corner_h.ravel(), minlength=len(V))
    count = np.bincount(F.ravel(), minlength=len(V))
    return np.divide(total, np.maximum(count, 1))

