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
a 1.3M-face mesh).
"""

from __future__ import annotations

import numba
import numpy as np

from ..csr import SHORT_ROW, by_key, sort_row
from ..union_find import components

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
def _vertex_normals(V, F, n):  # pragma: no cover - numba
    acc = np.zeros((n, 3))
    for f in range(F.shape[0]):
        a, b, c = F[f, 0], F[f, 1], F[f, 2]
        d1 = (V[b, 0] - V[a, 0], V[b, 1] - V[a, 1], V[b, 2] - V[a, 2])
        d2 = (V[c, 0] - V[a, 0], V[c, 1] - V[a, 1], V[c, 2] - V[a, 2])
        nx, ny, nz = _unit3(d1[1] * d2[2] - d1[2] * d2[1], d1[2] * d2[0] - d1[0] * d2[2], d1[0] * d2[1] - d1[1] * d2[0])
        for j in range(3):
            p, q, r = F[f, j], F[f, (j + 1) % 3], F[f, (j + 2) % 3]
            w = _angle(V[q, 0] - V[p, 0], V[q, 1] - V[p, 1], V[q, 2] - V[p, 2],
                       V[r, 0] - V[p, 0], V[r, 1] - V[p, 1], V[r, 2] - V[p, 2])
            acc[p, 0] += w * nx
            acc[p, 1] += w * ny
            acc[p, 2] += w * nz
    for v in range(n):
        x, y, z = _unit3(acc[v, 0], acc[v, 1], acc[v, 2])
        if x == 0.0 and y == 0.0 and z == 0.0:
            z = 1.0
        acc[v, 0], acc[v, 1], acc[v, 2] = x, y, z
    return acc


def vertex_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(n, 3) unit angle-weighted vertex normals (Thürmer and Wüthrich);
    a vertex whose faces all have zero area gets +Z.

    Parameters
    ----------
    V : (n, 3) float64
    F : (m, 3) int64
    """
    return _vertex_normals(np.ascontiguousarray(V, dtype=np.float64), np.ascontiguousarray(F, dtype=np.int64), len(V))


@numba.njit(cache=True, nogil=True)
def _wedges(F, FN, FUV):  # pragma: no cover - numba
    """(3m,) id of each corner's (position, normal, UV) index triple, numbered in
    order of first occurrence: the corners of each vertex are compared with each other."""
    f, fn, fuv = F.ravel(), FN.ravel(), FUV.ravel()
    start, items = by_key(f, f.max() + 1 if len(f) else 0)
    rep = np.empty(len(f), np.int64)  # the first corner with the same triple
    span = fuv.max() + 1 if len(f) else 1
    for v in range(len(start) - 1):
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
    W = np.empty(len(f), np.int64)
    count = 0
    for c in range(len(f)):
        if rep[c] == c:
            W[c] = count
            count += 1
        else:
            W[c] = W[rep[c]]
    return W


@numba.njit(cache=True, nogil=True)
def _twins(W):  # pragma: no cover - numba
    """(3m,) for every half-edge ``h = 3 f + j`` (from corner ``h`` to the next corner
    of face f), the first half-edge running the other way between the same wedges
    ``W`` (3m,), or -1 (boundaries, seams, orientation flips)."""
    r = len(W)
    nxt = np.empty(r, np.int64)  # the wedge each half-edge runs to
    for h in range(r):
        nxt[h] = W[h - h % 3 + (h % 3 + 1) % 3]
    start, items = by_key(W, W.max() + 1 if r else 0)
    for w in range(len(start) - 1):  # long rows sorted by target (stable: first half-edge first)
        if start[w + 1] - start[w] > SHORT_ROW:
            sort_row(items[start[w]:start[w + 1]], nxt)
    twin = np.full(r, -1, np.int64)
    for h in range(r):
        a, b = W[h], nxt[h]  # the twin runs b -> a
        lo, hi = start[b], start[b + 1]
        if hi - lo <= SHORT_ROW:
            for i in range(lo, hi):
                if nxt[items[i]] == a:
                    twin[h] = items[i]
                    break
        else:
            while lo < hi:  # leftmost target >= a
                mid = (lo + hi) // 2
                if nxt[items[mid]] < a:
                    lo = mid + 1
                else:
                    hi = mid
            if lo < start[b + 1] and nxt[items[lo]] == a:
                twin[h] = items[lo]
    return twin


@numba.njit(cache=True, nogil=True)
def _mikktspace(V, F, N, FN, UV, FUV):  # pragma: no cover - numba
    m = F.shape[0]
    vos = np.zeros((m, 3))
    orient = np.zeros(m, np.bool_)
    valid = np.zeros(m, np.bool_)
    for f in range(m):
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
    twin = _twins(_wedges(F, FN, FUV))
    # Faces without a tangent (zero UV area) take the orientation of a valid neighbour.
    inherited = orient.copy()
    for h in range(3 * m):
        t = twin[h]
        if t >= 0 and not valid[h // 3] and valid[t // 3]:
            inherited[h // 3] = orient[t // 3]
    orient = inherited
    # Groups: corners of one wedge in faces of one orientation, connected through shared edges. Half-edge
    # f:j -> j+1 and its twin g:k -> k+1 join corner (f, j) with (g, k + 1) and corner (f, j + 1) with (g, k).
    joins = 0
    for h in range(3 * m):
        t = twin[h]
        joins += t >= 0 and orient[h // 3] == orient[t // 3]
    a = np.empty(2 * joins, np.int64)
    b = np.empty(2 * joins, np.int64)
    k = 0
    for h in range(3 * m):
        t = twin[h]
        if t >= 0 and orient[h // 3] == orient[t // 3]:
            a[k], b[k] = h, t - t % 3 + (t % 3 + 1) % 3
            a[k + 1], b[k + 1] = h - h % 3 + (h % 3 + 1) % 3, t
            k += 2
    count, group = components(3 * m, a, b)  # numbered in order of each group's first corner
    first = np.full(count, -1, np.int64)
    acc = np.zeros((count, 3))
    for c in range(3 * m):
        f, j = c // 3, c % 3
        g = group[c]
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
    T = np.empty((count, 4))
    for g in range(count):
        x, y, z = _unit3(acc[g, 0], acc[g, 1], acc[g, 2])
        c = first[g]
        f, j = c // 3, c % 3
        if x == 0.0 and y == 0.0 and z == 0.0:  # no valid face: any unit vector perpendicular to the normal
            nx, ny, nz = _unit3(N[FN[f, j], 0], N[FN[f, j], 1], N[FN[f, j], 2])
            hx, hy = (1.0, 0.0) if abs(nx) < 0.9 else (0.0, 1.0)
            d = hx * nx + hy * ny
            x, y, z = _unit3(hx - d * nx, hy - d * ny, -d * nz)
        T[g, 0], T[g, 1], T[g, 2], T[g, 3] = x, y, z, 1.0 if orient[f] else -1.0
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
