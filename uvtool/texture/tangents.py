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

Everything runs in numba, linear in the mesh: corner triples are matched
among the corners of each vertex and twin half-edges among those leaving each
triple (rows built by counting; a hub's long rows sorted), groups by
union-find (the numpy version's sorts and scipy graph took 7.5 s per call on
a 1.3M-face mesh). The passes over faces, vertices, half-edges and groups run
side by side on the threads (:func:`uvtool.threads.over_rows`; a group's corners
are summed in order by one thread, so the frames are the same on any number).
"""

from __future__ import annotations

import numba
import numpy as np

from ..csr import SHORT_ROW, by_key, sort_row
from ..threads import over_rows
from ..union_find import join, labelled

__all__ = ["vertex_normals", "mikktspace"]


@numba.njit(cache=True, nogil=True, inline="always")
def _unit3(x, y, z):  # pragma: no cover - numba
    """As :func:`uvtool.geometry.unit`: length 1, or zero for (near-)zero vectors."""
    r = np.sqrt(x * x + y * y + z * z)
    if r > 1e-300:
        return x / r, y / r, z / r
    return 0.0, 0.0, 0.0


@numba.njit(cache=True, nogil=True, inline="always")
def _angle(ax, ay, az, bx, by, bz):  # pragma: no cover - numba
    """The angle between two vectors (0 when either is zero)."""
    ax, ay, az = _unit3(ax, ay, az)
    bx, by, bz = _unit3(bx, by, bz)
    return np.arccos(min(1.0, max(-1.0, ax * bx + ay * by + az * bz)))


@numba.njit(cache=True, nogil=True)
def _vertex_normals(V, F, acc, lo, hi):  # pragma: no cover - numba
    """Rows ``lo..hi`` of ``acc`` (n, 3): the unit angle-weighted normal of vertices
    ``lo..hi`` (+Z where it is zero), their corners summed in face order (each thread passes
    over every face and takes its own vertices' corners: the same sums on any split)."""
    for f in range(F.shape[0]):
        a, b, c = F[f, 0], F[f, 1], F[f, 2]
        if not (lo <= a < hi or lo <= b < hi or lo <= c < hi):
            continue
        d1 = (V[b, 0] - V[a, 0], V[b, 1] - V[a, 1], V[b, 2] - V[a, 2])
        d2 = (V[c, 0] - V[a, 0], V[c, 1] - V[a, 1], V[c, 2] - V[a, 2])
        nx, ny, nz = _unit3(d1[1] * d2[2] - d1[2] * d2[1], d1[2] * d2[0] - d1[0] * d2[2], d1[0] * d2[1] - d1[1] * d2[0])
        for j in range(3):
            p, q, r = F[f, j], F[f, (j + 1) % 3], F[f, (j + 2) % 3]
            if p < lo or p >= hi:
                continue
            w = _angle(V[q, 0] - V[p, 0], V[q, 1] - V[p, 1], V[q, 2] - V[p, 2],
                       V[r, 0] - V[p, 0], V[r, 1] - V[p, 1], V[r, 2] - V[p, 2])
            acc[p, 0] += w * nx
            acc[p, 1] += w * ny
            acc[p, 2] += w * nz
    for v in range(lo, hi):
        x, y, z = _unit3(acc[v, 0], acc[v, 1], acc[v, 2])
        if x == 0.0 and y == 0.0 and z == 0.0:
            z = 1.0
        acc[v, 0], acc[v, 1], acc[v, 2] = x, y, z


def vertex_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(n, 3) unit angle-weighted vertex normals (Thürmer and Wüthrich);
    a vertex whose faces all have zero area gets +Z.

    Parameters
    ----------
    V : (n, 3) float64
    F : (m, 3) int64
    """
    V, F = np.ascontiguousarray(V, dtype=np.float64), np.ascontiguousarray(F, dtype=np.int64)
    acc = np.zeros((len(V), 3))
    over_rows(len(V), lambda lo, hi: _vertex_normals(V, F, acc, lo, hi), least=1 << 15)
    return acc


def _wedges(F: np.ndarray, FN: np.ndarray, FUV: np.ndarray) -> np.ndarray:
    """(3m,) id of each corner's (position, normal, UV) index triple, numbered in
    order of first occurrence: the corners of each vertex are compared with each other
    (vertices side by side on the threads)."""
    f, fn, fuv = F.ravel(), FN.ravel(), FUV.ravel()
    start, items = by_key(f, f.max() + 1 if len(f) else 0)
    rep = np.empty(len(f), np.int64)  # the first corner with the same triple
    span = fuv.max() + 1 if len(f) else 1
    over_rows(len(start) - 1, lambda lo, hi: _wedge_reps(fn, fuv, start, items, span, rep, lo, hi), least=1 << 16)
    return _first_occurrence(rep)


@numba.njit(cache=True, nogil=True)
def _wedge_reps(fn, fuv, start, items, span, rep, lo, hi):  # pragma: no cover - numba
    """``rep`` of the corners of vertices ``lo..hi``: the first corner of the vertex with the
    same normal and UV indices (rows ``items[start[v]:start[v + 1]]``, corners ascending)."""
    for v in range(lo, hi):
        row = items[start[v]:start[v + 1]]
        if len(row) <= SHORT_ROW:
            for i in range(len(row)):
                c = row[i]
                rep[c] = c
                for k in range(i):
                    if fn[row[k]] == fn[c] and fuv[row[k]] == fuv[c]:
                        rep[c] = rep[row[k]]
                        break
        else:
            key = fn[row] * span + fuv[row]
            order = np.argsort(key, kind="mergesort")  # stable: equal triples keep corner order
            for i in range(len(order)):
                c = row[order[i]]
                rep[c] = c if i == 0 or key[order[i]] != key[order[i - 1]] else rep[row[order[i - 1]]]


@numba.njit(cache=True, nogil=True)
def _first_occurrence(rep):  # pragma: no cover - numba
    """(r,) the representatives ``rep`` (each at or before its corner) numbered 0, 1, ...
    in order of first occurrence."""
    W = np.empty(len(rep), np.int64)
    count = 0
    for c in range(len(rep)):
        if rep[c] == c:
            W[c] = count
            count += 1
        else:
            W[c] = W[rep[c]]
    return W


def _twins(W: np.ndarray) -> np.ndarray:
    """(3m,) for every half-edge ``h = 3 f + j`` (from corner ``h`` to the next corner
    of face f), the first half-edge running the other way between the same wedges
    ``W`` (3m,), or -1 (boundaries, seams, orientation flips)."""
    nxt, start, items = _wedge_rows(W)
    twin = np.empty(len(W), np.int64)
    over_rows(len(W), lambda lo, hi: _find_twins(W, nxt, start, items, twin, lo, hi), least=1 << 16)
    return twin


@numba.njit(cache=True, nogil=True)
def _wedge_rows(W):  # pragma: no cover - numba
    """The wedge ``nxt`` (r,) each half-edge runs to, and the half-edges out of each wedge
    (:func:`~uvtool.csr.by_key` rows ``start``, ``items``), long rows sorted by target
    (stably: the first half-edge first)."""
    r = len(W)
    nxt = np.empty(r, np.int64)
    for h in range(r):
        nxt[h] = W[h - h % 3 + (h % 3 + 1) % 3]
    start, items = by_key(W, W.max() + 1 if r else 0)
    for w in range(len(start) - 1):
        if start[w + 1] - start[w] > SHORT_ROW:
            sort_row(items[start[w]:start[w + 1]], nxt)
    return nxt, start, items


@numba.njit(cache=True, nogil=True)
def _find_twins(W, nxt, start, items, twin, lo, hi):  # pragma: no cover - numba
    """``twin`` of half-edges ``lo..hi`` (see :func:`_twins`)."""
    for h in range(lo, hi):
        twin[h] = -1
        a, b = W[h], nxt[h]  # the twin runs b -> a
        s, e = start[b], start[b + 1]
        if e - s <= SHORT_ROW:
            for i in range(s, e):
                if nxt[items[i]] == a:
                    twin[h] = items[i]
                    break
        else:
            while s < e:  # leftmost target >= a
                mid = (s + e) // 2
                if nxt[items[mid]] < a:
                    s = mid + 1
                else:
                    e = mid
            if s < start[b + 1] and nxt[items[s]] == a:
                twin[h] = items[s]


@numba.njit(cache=True, nogil=True)
def _face_directions(V, F, UV, FUV, vos, orient, valid, lo, hi):  # pragma: no cover - numba
    """Faces ``lo..hi``: the unit ``dP/du`` with the orientation sign applied ``vos``,
    the orientation (UV area > 0) and whether the face has a tangent (``valid``)."""
    for f in range(lo, hi):
        a, b, c = F[f, 0], F[f, 1], F[f, 2]
        ta, tb, tc = FUV[f, 0], FUV[f, 1], FUV[f, 2]
        s1u, s1v = UV[tb, 0] - UV[ta, 0], UV[tb, 1] - UV[ta, 1]
        s2u, s2v = UV[tc, 0] - UV[ta, 0], UV[tc, 1] - UV[ta, 1]
        area2 = s1u * s2v - s1v * s2u
        orient[f] = area2 > 0
        # eq. 18: area2 * dP/du; times sign(area2) and normalised it is the unit dP/du.
        x, y, z = _unit3(s2v * (V[b, 0] - V[a, 0]) - s1v * (V[c, 0] - V[a, 0]),
                         s2v * (V[b, 1] - V[a, 1]) - s1v * (V[c, 1] - V[a, 1]),
                         s2v * (V[b, 2] - V[a, 2]) - s1v * (V[c, 2] - V[a, 2]))
        sign = 1.0 if orient[f] else -1.0
        vos[f, 0], vos[f, 1], vos[f, 2] = x * sign, y * sign, z * sign
        valid[f] = area2 != 0 and (x != 0 or y != 0 or z != 0)


def _groups(F: np.ndarray, twin: np.ndarray, orient: np.ndarray, valid: np.ndarray) -> tuple:
    """Faces without a tangent (zero UV area) take the orientation of a valid neighbour
    (returned as the new ``orient``); then the groups: corners of one wedge in faces of one
    orientation, connected through shared edges, numbered in order of their first corner
    (``count``, ``group`` (3m,)). Half-edge f:j -> j+1 and its twin g:k -> k+1 join corner
    (f, j) with (g, k + 1) and corner (f, j + 1) with (g, k): corners at one vertex, so the
    threads join the corners of their own vertices (union-find's smaller root wins, so the
    groups do not depend on the order)."""
    inherited = orient.copy()
    over_rows(len(orient), lambda lo, hi: _inherit(twin, orient, valid, inherited, lo, hi), least=1 << 15)
    vertex = F.ravel()
    parent = np.arange(len(vertex))
    over_rows(int(vertex.max()) + 1 if len(vertex) else 0,
              lambda lo, hi: _join_corners(twin, inherited, vertex, parent, lo, hi), least=1 << 15)
    count, group = labelled(parent)
    return inherited, count, group


@numba.njit(cache=True, nogil=True)
def _inherit(twin, orient, valid, inherited, lo, hi):  # pragma: no cover - numba
    """Faces ``lo..hi`` without a tangent: ``inherited`` the orientation of the last valid
    neighbour (half-edges in order)."""
    for h in range(3 * lo, 3 * hi):
        t = twin[h]
        if t >= 0 and not valid[h // 3] and valid[t // 3]:
            inherited[h // 3] = orient[t // 3]


@numba.njit(cache=True, nogil=True)
def _join_corners(twin, orient, vertex, parent, lo, hi):  # pragma: no cover - numba
    """The joins of :func:`_groups` between corners at vertices ``lo..hi``."""
    for h in range(len(twin)):
        t = twin[h]
        if t < 0 or orient[h // 3] != orient[t // 3]:
            continue
        h1, t1 = h - h % 3 + (h % 3 + 1) % 3, t - t % 3 + (t % 3 + 1) % 3
        if lo <= vertex[h] < hi:  # corner h and the corner after t: both at h's vertex
            join(parent, h, t1)
        if lo <= vertex[h1] < hi:
            join(parent, h1, t)


@numba.njit(cache=True, nogil=True)
def _group_sums(V, F, N, FN, vos, valid, group, first, acc, lo, hi):  # pragma: no cover - numba
    """Groups ``lo..hi``: their first corner ``first`` and the angle-weighted sum ``acc`` of
    their corners' directions projected on the normal's plane, corners in order (each
    thread passes over every corner and takes its own groups' ones: the same sums)."""
    for c in range(len(group)):
        g = group[c]
        if g < lo or g >= hi:
            continue
        f, j = c // 3, c % 3
        if first[g] < 0:
            first[g] = c
        nx, ny, nz = _unit3(N[FN[f, j], 0], N[FN[f, j], 1], N[FN[f, j], 2])
        vx, vy, vz = vos[f, 0], vos[f, 1], vos[f, 2]
        d = vx * nx + vy * ny + vz * nz
        px, py, pz = _unit3(vx - d * nx, vy - d * ny, vz - d * nz)
        if not valid[f]:
            px, py, pz = px * 0.0, py * 0.0, pz * 0.0
            w = 0.0
        else:  # the corner's angle between its edges projected on the normal's plane
            p, q, r = F[f, j], F[f, (j + 1) % 3], F[f, (j + 2) % 3]
            ex, ey, ez = V[q, 0] - V[p, 0], V[q, 1] - V[p, 1], V[q, 2] - V[p, 2]
            e = ex * nx + ey * ny + ez * nz
            gx, gy, gz = V[r, 0] - V[p, 0], V[r, 1] - V[p, 1], V[r, 2] - V[p, 2]
            k = gx * nx + gy * ny + gz * nz
            w = _angle(ex - e * nx, ey - e * ny, ez - e * nz, gx - k * nx, gy - k * ny, gz - k * nz)
        acc[g, 0] += px * w
        acc[g, 1] += py * w
        acc[g, 2] += pz * w


@numba.njit(cache=True, nogil=True)
def _group_tangents(N, FN, orient, first, acc, T, lo, hi):  # pragma: no cover - numba
    """``T`` of groups ``lo..hi``: the normalised sum and the orientation sign."""
    for g in range(lo, hi):
        x, y, z = _unit3(acc[g, 0], acc[g, 1], acc[g, 2])
        c = first[g]
        f, j = c // 3, c % 3
        if x == 0.0 and y == 0.0 and z == 0.0:  # no valid face: any unit vector perpendicular to the normal
            nx, ny, nz = _unit3(N[FN[f, j], 0], N[FN[f, j], 1], N[FN[f, j], 2])
            hx, hy = (1.0, 0.0) if abs(nx) < 0.9 else (0.0, 1.0)
            d = hx * nx + hy * ny
            x, y, z = _unit3(hx - d * nx, hy - d * ny, -d * nz)
        T[g, 0], T[g, 1], T[g, 2], T[g, 3] = x, y, z, 1.0 if orient[f] else -1.0


def _mikktspace(V, F, N, FN, UV, FUV) -> tuple[np.ndarray, np.ndarray]:
    """:func:`mikktspace` of contiguous float64 / int64 arrays: the per-face, per-vertex,
    per-half-edge and per-group passes side by side on the threads, the grouping in one."""
    m = len(F)
    vos, orient, valid = np.empty((m, 3)), np.empty(m, np.bool_), np.empty(m, np.bool_)
    over_rows(m, lambda lo, hi: _face_directions(V, F, UV, FUV, vos, orient, valid, lo, hi), least=1 << 15)
    orient, count, group = _groups(F, _twins(_wedges(F, FN, FUV)), orient, valid)
    first, acc = np.full(count, -1, np.int64), np.zeros((count, 3))
    over_rows(count, lambda lo, hi: _group_sums(V, F, N, FN, vos, valid, group, first, acc, lo, hi), least=1 << 15)
    T = np.empty((count, 4))
    over_rows(count, lambda lo, hi: _group_tangents(N, FN, orient, first, acc, T, lo, hi), least=1 << 15)
    return T, group.reshape(m, 3)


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
        Corner ``j`` of face ``i`` has tangent ``T[FT[i, j]]``; groups are
        numbered in order of their first corner. Corners with the same
        position, normal and UV indices but opposite orientation get
        different tangents, so writers must split vertices by ``FT`` too.
    """
    f64 = lambda a: np.ascontiguousarray(a, dtype=np.float64)  # noqa: E731
    i64 = lambda a: np.ascontiguousarray(a, dtype=np.int64)  # noqa: E731
    args = (f64(V), i64(F), f64(N), i64(FN), f64(UV), i64(FUV))
    last = _last[0]  # one read: another thread may replace it meanwhile
    if last is not None and all(a.shape == b.shape and np.array_equal(a, b) for a, b in zip(last[0], args)):
        return last[1]
    T, FT = _mikktspace(*args)
    for a in (T, FT):
        a.flags.writeable = False  # shared with the next caller that asks for the same frames
    _last[0] = (args, (T, FT))
    return T, FT


# The last call's (inputs, frames): a bake computes the frames of its normal map and the glTF writer
# asks for the same ones (equal arrays) to store as TANGENT; comparing costs ~10 ms per million faces,
# recomputing ~0.7 s.
_last: list = [None]
