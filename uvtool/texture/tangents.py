"""Vertex normals and MikkTSpace tangent frames.

``mikktspace`` follows Morten Mikkelsen's algorithm (the one Blender, glTF
viewers and bakers share, so a normal map baked with these tangents shades
the same everywhere):

1. per face, the unit direction of increasing ``u`` on the surface,
   ``dP/du`` (MikkTSpace eq. 18 with the orientation sign applied), and the
   orientation sign ``sign(area of the face in UV)``;
2. per vertex *group* -- the corners sharing position, normal and UV, of
   faces with the same orientation connected around the vertex -- the angle-weighted sum of those directions
   projected onto the vertex normal's tangent plane, normalised;
3. ``w = +1`` for orientation-preserving groups, ``-1`` for mirrored ones;
   the bitangent is ``w * cross(normal, tangent)`` (glTF 2.0, 3.7.2.1).

UVs are uvtool's (origin bottom-left), which is what MikkTSpace expects; a
viewer that feeds it glTF's top-left UVs negates ``w`` to match (three.js
``computeMikkTSpaceTangents(negateSign=true)``).

Groups are connected through edges, as in the reference: two fans of one
vertex that touch only at that vertex get separate frames. Faces with zero UV
area contribute nothing and take the orientation of a neighbour (as there);
a group with no valid face gets an arbitrary unit tangent perpendicular to its
normal (the reference copies one from another corner of the vertex). Corners
are identified by their (position, normal, UV) indices, where the reference
welds equal values.
"""

from __future__ import annotations

import numpy as np

from ..geometry import unit
from ..grouping import unique_rows

__all__ = ["vertex_normals", "mikktspace"]


def _corner_angles(V: np.ndarray, F: np.ndarray, N: np.ndarray | None = None) -> np.ndarray:
    """(m, 3) interior angle at each corner; with per-corner normals ``N`` (m, 3, 3),
    the angle between the edges projected onto the tangent plane of ``N``."""
    P = V[F]
    e_next = P[:, [1, 2, 0]] - P
    e_prev = P[:, [2, 0, 1]] - P
    if N is not None:
        e_next = e_next - np.sum(e_next * N, axis=2, keepdims=True) * N
        e_prev = e_prev - np.sum(e_prev * N, axis=2, keepdims=True) * N
    cos = np.sum(unit(e_next) * unit(e_prev), axis=2)
    return np.arccos(np.clip(cos, -1.0, 1.0))


def vertex_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(n, 3) unit angle-weighted vertex normals (Thürmer and Wüthrich);
    a vertex whose faces all have zero area gets +Z.

    Parameters
    ----------
    V : (n, 3) float64
    F : (m, 3) int64
    """
    P = V[F]
    fn = unit(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]))
    w = _corner_angles(V, F)
    weighted = (w[:, :, None] * fn[:, None, :]).reshape(-1, 3)  # (3m, 3) per corner
    out = unit(np.column_stack([np.bincount(F.ravel(), weights=weighted[:, d], minlength=len(V)) for d in range(3)]))
    out[~np.any(out != 0, axis=1)] = (0.0, 0.0, 1.0)
    return out


def mikktspace(V: np.ndarray, F: np.ndarray, N: np.ndarray, FN: np.ndarray, UV: np.ndarray,
               FUV: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """MikkTSpace tangents.

    Parameters
    ----------
    V : (n, 3) float64
    F : (m, 3) int64
    N, FN : (p, 3) float64 normals and (m, 3) int64 corner indices into them
    UV, FUV : (k, 2) float64 UVs and (m, 3) int64 corner indices into them

    Returns
    -------
    T : (t, 4) float64
        Unit tangent (perpendicular to its normal) and sign ``w`` in {-1, +1}.
    FT : (m, 3) int64
        Corner ``j`` of face ``i`` has tangent ``T[FT[i, j]]``. Corners with
        the same position, normal and UV indices but opposite orientation get
        different tangents, so writers must split vertices by ``FT`` too.
    """
    P = V[F]
    T2 = UV[FUV]
    d1, d2 = P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]
    s1, s2 = T2[:, 1] - T2[:, 0], T2[:, 2] - T2[:, 0]
    area2 = s1[:, 0] * s2[:, 1] - s1[:, 1] * s2[:, 0]
    orient = area2 > 0
    # eq. 18: area2 * dP/du; times sign(area2) and normalised it is the unit dP/du.
    vos = unit(s2[:, 1, None] * d1 - s1[:, 1, None] * d2) * np.where(orient, 1.0, -1.0)[:, None]
    valid = (area2 != 0) & np.any(vos != 0, axis=1)

    orient = _inherit_orientation(orient, valid, wedges := _wedges(F, FN, FUV))
    Nc = unit(N[FN])  # (m, 3, 3) per-corner unit normals
    proj = unit(vos[:, None, :] - np.sum(vos[:, None, :] * Nc, axis=2, keepdims=True) * Nc)
    weight = _corner_angles(V, F, Nc) * valid[:, None]

    groups, first = _corner_groups(wedges, orient)
    acc = np.zeros((len(first), 3))
    contrib = (proj * weight[..., None]).reshape(-1, 3)
    for k in range(3):
        acc[:, k] = np.bincount(groups, weights=contrib[:, k], minlength=len(first))
    tangent = unit(acc)
    # Groups with no valid face: any unit vector perpendicular to the normal.
    missing = ~np.any(tangent != 0, axis=1)
    if missing.any():
        n = Nc.reshape(-1, 3)[first[missing]]
        helper = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        tangent[missing] = unit(helper - np.sum(helper * n, axis=1, keepdims=True) * n)
    w = np.where(np.repeat(orient, 3)[first], 1.0, -1.0)
    return np.column_stack([tangent, w]), groups.reshape(F.shape)


def _wedges(F: np.ndarray, FN: np.ndarray, FUV: np.ndarray) -> np.ndarray:
    """(m, 3) id of each corner's (position, normal, UV) index triple."""
    _, inverse = unique_rows(np.stack([F.ravel(), FN.ravel(), FUV.ravel()], axis=1))
    return inverse.reshape(F.shape)


def _twins(wedges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Half-edges (face f, edge j from corner j to j + 1) and a twin half-edge running
    the other way between the same wedges, as flat indices ``3 f + j``; unmatched
    half-edges are left out (boundaries, seams, orientation flips)."""
    a, b = wedges.ravel(), wedges[:, [1, 2, 0]].ravel()
    W = int(wedges.max()) + 1 if wedges.size else 1
    key, twin_key = a * W + b, b * W + a
    order = np.argsort(key, kind="stable")
    pos = np.searchsorted(key[order], twin_key)
    pos = np.minimum(pos, len(key) - 1)
    found = key[order][pos] == twin_key
    return np.flatnonzero(found), order[pos[found]]


def _inherit_orientation(orient: np.ndarray, valid: np.ndarray, wedges: np.ndarray) -> np.ndarray:
    """Faces without a tangent (zero UV area) take the orientation of a valid
    neighbour, as MikkTSpace lets them join the first group that reaches them."""
    if valid.all():
        return orient
    h, t = _twins(wedges)
    f, g = h // 3, t // 3
    take = ~valid[f] & valid[g]
    out = orient.copy()
    out[f[take]] = orient[g[take]]
    return out


def _corner_groups(wedges: np.ndarray, orient: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """MikkTSpace's vertex groups: corners of one wedge in faces of the same
    orientation that are connected around the wedge through shared edges.

    Returns the group of every corner (3 m,) and one corner per group.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    h, t = _twins(wedges)
    f, g = h // 3, t // 3
    same = orient[f] == orient[g]
    h, t = h[same], t[same]
    # Half-edge f:j -> j+1 and its twin g:k -> k+1 join corner (f, j) with (g, k + 1)
    # and corner (f, j + 1) with (g, k).
    nxt = lambda c: c - c % 3 + (c % 3 + 1) % 3  # noqa: E731
    rows = np.concatenate([h, nxt(h)])
    cols = np.concatenate([nxt(t), t])
    n = wedges.size
    graph = coo_matrix((np.ones(len(rows), np.int8), (rows, cols)), shape=(n, n))
    count, labels = connected_components(graph, directed=False)
    first = np.full(count, n, np.int64)
    np.minimum.at(first, labels, np.arange(n))
    return labels.astype(np.int64), first
