"""Repeated parts: connected parts of a mesh that are copies of one another (kitbashed and CAD
assets repeat their bolts, panels and rivets), found so that ``auto`` charts and flattens one
of each and gives the others the same charts and UVs.

Two parts are copies when

* they have the same faces over the same vertices, in the same order: numbered by first
  appearance in the part's faces, their corners are the same arrays (a part copied, pasted
  or instanced and then merged into one mesh keeps its order; reordered faces are not
  recognised, and such a part is unwrapped on its own);
* their positions agree up to a similarity (turn, mirror, uniform scale and move): after
  the best such fit (Procrustes, on positions centred and scaled to unit RMS radius) no
  vertex lies more than :data:`TOLERANCE` of the RMS radius from its counterpart;
* the same of their faces are degenerate (zero 3D area).

Every step of ``auto`` on one part depends only on that part's shape up to a similarity:
charts grow on normals, roughness is judged per part, parametrisations and their checks are
scale-free, and a map's flips and overlaps are properties of the UVs alone (a mirrored copy
keeps its corners' order, so its UV triangles keep their orientation). So a copy's charts are
the representative's, with the same UVs at its corresponding vertices (packing then scales
every chart to its 3D area). The representative is the smallest copy: the one check that is
not scale-free (a face's area at the packed density, ``min_area``) then holds for the larger
ones too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

__all__ = ["Repeats", "TOLERANCE", "find_repeats"]

TOLERANCE = 1e-4  # of a part's RMS radius: copies stored as float32 far from the origin differ by ~1e-5
MIN_RADIUS = 1e-5  # parts smaller than this (normalised units: the mesh's diagonal is 1) are never matched
MIN_FACES = 8  # smaller parts (a soup's single faces, quads) cost less to chart than to match
SHAPES = 32  # at most this many shapes are told apart among the parts of one connectivity


@dataclass(frozen=True)
class Repeats:
    """Classes of parts that are copies of one another.

    Attributes
    ----------
    faces : list of (c, q) int64
        Per class, the face ids of its ``c`` parts, one row a part, columns
        corresponding, the smallest part first (row 0: the representative).
    vertices : list of (c, p) int64
        Per class, the welded vertex ids of its parts, columns corresponding.
    """

    faces: list
    vertices: list

    @property
    def copies(self) -> int:
        """Parts that take their charts from a representative."""
        return sum(len(f) - 1 for f in self.faces)


def find_repeats(Fw: np.ndarray, parts: tuple[int, np.ndarray], Vw: np.ndarray,
                 degenerate: np.ndarray) -> Repeats | None:
    """The parts of a mesh that are copies of another (module docstring), or None.

    Parameters
    ----------
    Fw : (m, 3) int64
        Faces over welded vertices.
    parts : (count, (m,) int64)
        Connected parts of the faces (:attr:`~uvtool.connectivity.Topology.parts`).
    Vw : (w, 3) float64
        Welded positions.
    degenerate : (m,) bool
        Faces of zero 3D area.

    Returns
    -------
    Repeats or None
        None when no part has a copy.
    """
    count, part = parts
    if count < 2:
        return None
    nf = np.bincount(part, minlength=count)
    candidate = np.zeros(count, bool)  # only parts whose face count another part shares can have a copy
    for group in _groups(nf):
        candidate[group] = True
    candidate &= nf >= MIN_FACES
    if not candidate.any():
        return None
    faces = np.flatnonzero(candidate[part])
    faces = faces[np.argsort(part[faces], kind="stable")]  # grouped by part, each part's faces in order
    parts_in = np.flatnonzero(candidate)
    k = nf[parts_in]
    fstart = np.concatenate([[0], np.cumsum(k)])  # where each candidate part's faces begin in ``faces``
    local, welded, vstart = _local_corners(Fw, faces, fstart, len(Vw))
    nv = np.diff(vstart)
    out_faces, out_vertices = [], []
    shape = k * (np.int64(nv.max()) + 1) + nv
    for members in _groups(shape):
        q, p = int(k[members[0]]), int(nv[members[0]])
        corners = local[(3 * fstart[members])[:, None] + np.arange(3 * q)]
        for group in _equal_rows(corners):
            group = members[group]
            F = faces[fstart[group][:, None] + np.arange(q)]
            V = welded[vstart[group][:, None] + np.arange(p)]
            for rows in _similar(Vw[V], degenerate[F]):
                out_faces.append(F[rows])
                out_vertices.append(V[rows])
    return Repeats(out_faces, out_vertices) if out_faces else None


@numba.njit(cache=True)
def _local_corners(Fw, faces, fstart, w):  # pragma: no cover - numba
    """Every part's vertices numbered by first appearance in its corners (part ``j``'s faces are
    ``faces[fstart[j]:fstart[j + 1]]``): the corners' local numbers (3 len(faces),), the parts'
    welded vertices in that order one part after another, and where each part's begin."""
    owner = np.full(w, -1, np.int64)  # the last part that numbered each vertex
    number = np.empty(w, np.int64)
    local = np.empty(3 * len(faces), np.int64)
    welded = np.empty(3 * len(faces), np.int64)
    vstart = np.empty(len(fstart), np.int64)
    n = 0
    for j in range(len(fstart) - 1):
        vstart[j] = n
        for i in range(fstart[j], fstart[j + 1]):
            for c in range(3):
                v = Fw[faces[i], c]
                if owner[v] != j:
                    owner[v] = j
                    number[v] = n - vstart[j]
                    welded[n] = v
                    n += 1
                local[3 * i + c] = number[v]
    vstart[-1] = n
    return local, welded[:n], vstart


def _equal_rows(rows: np.ndarray) -> list[np.ndarray]:
    """The classes of at least two equal rows of ``rows`` (c, k) int64, as row indices: rows are
    grouped by a random linear hash (wrapping int64) and each kept only if equal to its group's first.
    (:func:`~uvtool.grouping.unique_rows` would lexsort 3q columns for a part of q faces: rows here
    are as wide as a part, and a 100k-face part repeated twice would be 300k passes.)"""
    weights = np.random.default_rng(0).integers(1, 1 << 62, rows.shape[1], dtype=np.int64)
    with np.errstate(over="ignore"):
        key = (rows * weights).sum(axis=1)
    classes = []
    for group in _groups(key):
        group = group[(rows[group] == rows[group[0]]).all(axis=1)]
        if len(group) > 1:
            classes.append(group)
    return classes


def _groups(values: np.ndarray) -> list[np.ndarray]:
    """The indices of each value of ``values`` (n,) that occurs more than once, ascending."""
    order = np.argsort(values, kind="stable")
    v = values[order]
    starts = np.flatnonzero(np.concatenate([[True], v[1:] != v[:-1]]))
    ends = np.append(starts[1:], len(v))
    return [order[a:b] for a, b in zip(starts.tolist(), ends.tolist()) if b - a > 1]


def _similar(P: np.ndarray, degenerate: np.ndarray) -> list[np.ndarray]:
    """Classes of at least two parts among ``P`` (c, p, 3) (corresponding vertices) equal up to a
    similarity within :data:`TOLERANCE` and with the same degenerate faces ``degenerate`` (c, q);
    each class's rows, its smallest part first. At most :data:`SHAPES` representatives are
    tried; parts matching none of them are left out."""
    centred = P - P.mean(axis=1, keepdims=True)
    radius = np.sqrt((centred**2).sum(axis=2).mean(axis=1))
    usable = np.flatnonzero(radius > MIN_RADIUS)
    unit = centred[usable] / radius[usable, None, None]
    classes = []
    left = np.argsort(radius[usable], kind="stable")  # the smallest first: each class's representative
    # Distances a fit keeps: each vertex's from the centre and from the part's first vertex (a box's
    # corners are all as far from its centre, however it is stretched).
    reach = np.concatenate([np.sqrt((unit**2).sum(axis=2)), np.sqrt(((unit - unit[:, :1]) ** 2).sum(axis=2))], axis=1)
    for _ in range(SHAPES):
        if len(left) < 2:
            break
        rep = left[0]
        # Worth a fit: those distances as the representative's (a match moves a vertex by at most
        # sqrt(3) TOLERANCE, a distance between two by twice that), the same faces degenerate.
        near = np.flatnonzero((np.abs(reach[left] - reach[rep]).max(axis=1) <= 4 * TOLERANCE)
                              & (degenerate[usable[left]] == degenerate[usable[rep]]).all(axis=1))
        match = np.zeros(len(left), bool)
        match[0] = True
        near = near[near > 0]
        if len(near):
            # Best orthogonal R (mirrors allowed) with unit[i] @ R ~ unit[rep]: U V^T of the SVD of unit[i]^T unit[rep].
            U, _, Vt = np.linalg.svd(np.einsum("cpi,pj->cij", unit[left[near]], unit[rep]))
            fitted = np.einsum("cpi,cij->cpj", unit[left[near]], U @ Vt)
            match[near[np.abs(fitted - unit[rep]).max(axis=(1, 2)) <= TOLERANCE]] = True
        if match.sum() > 1:
            classes.append(usable[left[match]])
        left = left[~match]
    return classes
