"""Merging neighbouring charts whose union still flattens (``--merge-effort``):
shorter seams at the price of one union parametrised per trial."""

from __future__ import annotations

import numba
import numpy as np

from ..connectivity import Topology
from ..csr import by_key
from ..progress import Progress
from . import merge_trials
from .charts import ChartMesh
from .roughness import smooth_start
from .workers import ChartWorkers

__all__ = ["merge_charts", "chart_borders"]

MERGE_SHARE = 0.15  # a pair is tried when the seam it removes is at least this share of the smaller chart's border
MERGE_FILL = 0.9  # a union whose trial passes is kept when it fills its rectangle this share as well as the
# emptier of the two did
MERGE_ROUNDS = 3  # rounds of trials; each chart merges at most once a round


@numba.njit(cache=True, inline="always")
def _edge_length(Vn, first, edges, e):  # pragma: no cover - numba
    """Edge ``e``'s 3D length (numpy's einsum("ij,ij->i") order, which this replaced), computed where a
    border needs it: the chart borders are a small share of the edges, and an (e,) array of all of them
    is 63 MB at 5M faces."""
    a, b = first[edges[e, 0]], first[edges[e, 1]]
    d0, d1, d2 = Vn[b, 0] - Vn[a, 0], Vn[b, 1] - Vn[a, 1], Vn[b, 2] - Vn[a, 2]
    return np.sqrt((d0 * d0 + d2 * d2) + d1 * d1)


@numba.njit(cache=True, inline="always")
def _face_normal(Vn, first, Fw, f):  # pragma: no cover - numba
    """Face ``f``'s :func:`~uvtool.geometry.cross_normals` (the same bits), computed where needed: an
    (m, 3) array of them is 126 MB at 5M faces."""
    a, b, c = first[Fw[f, 0]], first[Fw[f, 1]], first[Fw[f, 2]]
    x1, y1, z1 = Vn[b, 0] - Vn[a, 0], Vn[b, 1] - Vn[a, 1], Vn[b, 2] - Vn[a, 2]
    x2, y2, z2 = Vn[c, 0] - Vn[a, 0], Vn[c, 1] - Vn[a, 1], Vn[c, 2] - Vn[a, 2]
    return y1 * z2 - z1 * y2, z1 * x2 - x1 * z2, x1 * y2 - y1 * x2


def chart_borders(topo: Topology, Vn: np.ndarray, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The seams between charts and every chart's border length (positions ``Vn``).

    Returns
    -------
    pairs : (k, 2) int64 charts ``a < b`` that share manifold edges
    shared : (k,) float64 the 3D length they share
    border : (count,) float64 each chart's border length (seams and mesh boundary)
    """
    et = topo.edges
    count = int(labels.max()) + 1
    border = np.zeros(count)
    keys, seam = _borders(et.he_edge, et.he_order, et.start, et.count, labels, count,
                          np.ascontiguousarray(Vn, dtype=np.float64), topo.weld_first, et.edges, border)
    key, inv = np.unique(keys, return_inverse=True)
    shared = np.bincount(inv, weights=seam, minlength=len(key))
    return np.stack([key // count, key % count], axis=1), shared, border


@numba.njit(cache=True, nogil=True)
def _borders(he_edge, he_order, start, count, labels, n, Vn, first, edges, border):  # pragma: no cover - numba
    """One pass over the half-edges in order: ``border[c]`` sums the lengths of chart c's
    half-edges but those of edges with two faces of c; every manifold edge between two
    charts gives its key ``a * n + b`` (a < b) and length, once (from its later half-edge)."""
    keys = np.empty(max(1024, len(he_edge) // 64), np.int64)  # grown as needed: seams are a small share
    seam = np.empty(len(keys))
    k = 0
    for h in range(len(he_edge)):
        e = he_edge[h]
        a = labels[h // 3]
        if count[e] == 2:
            h0, h1 = he_order[start[e]], he_order[start[e] + 1]
            b = labels[(h1 if h == h0 else h0) // 3]
            if a == b:
                continue  # inside the chart
            length = _edge_length(Vn, first, edges, e)
            if h != min(h0, h1):
                if k == len(keys):
                    keys, seam = _grown(keys, k), _grown(seam, k)
                keys[k] = min(a, b) * n + max(a, b)
                seam[k] = length
                k += 1
        else:
            length = _edge_length(Vn, first, edges, e)
        border[a] += length
    return keys[:k].copy(), seam[:k].copy()


@numba.njit(cache=True, nogil=True)
def _grown(a, k):  # pragma: no cover - numba
    """``a``'s first ``k`` entries in an array twice as long."""
    out = np.empty(2 * len(a), a.dtype)
    out[:k] = a[:k]
    return out


def _outside_the_cone(pairs: np.ndarray, labels: np.ndarray, count: int, Vn: np.ndarray, first: np.ndarray,
                      Fw: np.ndarray, cos_cone: float) -> np.ndarray:
    """(k,) bool: True for the pairs (k, 2) of charts whose union surely fails the cone test
    (:func:`merge_charts`: every face's unit normal (:func:`_unit`) within ``arccos(cos_cone)`` of the
    area-weighted mean of the face normals, :func:`_face_normal` of positions ``Vn[first]`` and faces
    ``Fw``), found without numpy's per-pair sums: the mean from the two
    charts' normal sums, a face beyond the cone by more than that mean's rounding can be off
    rules the pair out (numpy's test would rule it out too), and the faces are visited only
    until one does. The rest are tested exactly, as before."""
    start, faces = by_key(labels, count)
    return _outside(pairs, start, faces, Vn, first, Fw, cos_cone)


@numba.njit(cache=True, inline="always")
def _unit(nx, ny, nz):  # pragma: no cover - numba
    """A face normal made unit as numpy's ``n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True),
    1e-300)`` makes it, bit for bit: computed where needed, not kept (126 MB at 5M faces)."""
    d = max(np.sqrt((nx * nx + ny * ny) + nz * nz), 1e-300)
    return nx / d, ny / d, nz / d


@numba.njit(cache=True, nogil=True)
def _outside(pairs, start, faces, Vn, first, Fw, cos_cone):  # pragma: no cover - numba
    count = len(start) - 1
    N = np.zeros((count, 3))
    S = np.zeros(count)  # each chart's sum of |n|, the scale of its sum's rounding
    for c in range(count):
        for f in faces[start[c]:start[c + 1]]:
            nx, ny, nz = _face_normal(Vn, first, Fw, f)
            N[c, 0] += nx
            N[c, 1] += ny
            N[c, 2] += nz
            S[c] += np.sqrt(nx ** 2 + ny ** 2 + nz ** 2)
    out = np.zeros(len(pairs), np.bool_)
    for k in range(len(pairs)):
        a, b = pairs[k, 0], pairs[k, 1]
        mx, my, mz = N[a, 0] + N[b, 0], N[a, 1] + N[b, 1], N[a, 2] + N[b, 2]
        norm = np.sqrt(mx * mx + my * my + mz * mz)
        slack = 4e-9 * (S[a] + S[b])  # bounds how far either sum's direction may be off, times norm
        if not norm > slack:
            continue  # the direction is anyone's guess: left to the exact test
        mx, my, mz = mx / norm, my / norm, mz / norm
        bound = cos_cone - slack / norm
        for c in (a, b):
            for f in faces[start[c]:start[c + 1]]:
                nx, ny, nz = _face_normal(Vn, first, Fw, f)
                ux, uy, uz = _unit(nx, ny, nz)
                if ux * mx + uy * my + uz * mz < bound:
                    out[k] = True
                    break
            if out[k]:
                break
    return out


@numba.njit(cache=True, nogil=True)
def _union(fa, fb, Fw, Vn, first, cos_cone):  # pragma: no cover - numba
    """The union of two charts' faces ``fa``, ``fb`` and whether all of them lie within the
    cone (unit normals, :func:`_unit`, within ``arccos(cos_cone)`` of the area-weighted mean of the face
    normals, :func:`_face_normal` of positions ``Vn[first]``),
    as a small mesh: ``(within, faces, vertices, local faces, unit mean normal)``. One call
    (its numpy steps cost 170 µs a trial) with numpy's arithmetic: the mean summed face by
    face as numpy sums along axis 0, its norm and the cone test by the same BLAS products,
    the vertices as ``np.unique`` numbers them (by marking them when the union has many corners
    for the ``len(first)`` vertices there are)."""
    faces = np.concatenate((fa, fb))
    n = np.empty((len(faces), 3))  # the union's face normals (:func:`_face_normal`)
    for i in range(len(faces)):
        n[i, 0], n[i, 1], n[i, 2] = _face_normal(Vn, first, Fw, faces[i])
    mean = n[0].copy()  # numpy's axis-0 sum: the first row, then each next one added
    for i in range(1, len(faces)):
        for c in range(3):
            mean[c] += n[i, c]
    norm = np.sqrt(np.dot(mean, mean))
    empty = np.zeros(0, np.int64)
    if not norm > 0:
        return False, faces, empty, np.zeros((0, 3), np.int64), mean
    U = np.empty((len(faces), 3))
    for i in range(len(faces)):
        U[i, 0], U[i, 1], U[i, 2] = _unit(n[i, 0], n[i, 1], n[i, 2])
    dots = np.dot(U, mean)
    bound = cos_cone * norm
    for i in range(len(faces)):
        if not dots[i] >= bound:
            return False, faces, empty, np.zeros((0, 3), np.int64), mean
    corners = np.empty(3 * len(faces), np.int64)
    for i in range(len(faces)):
        for c in range(3):
            corners[3 * i + c] = Fw[faces[i], c]
    w = len(first)
    if 48 * len(faces) < w:  # few corners for the vertices there are: sort them
        verts = np.unique(corners)
        local = np.searchsorted(verts, corners).reshape(len(faces), 3)
        return True, faces, verts, local, mean / norm
    used = np.zeros(w, np.bool_)  # else mark them and number the marks in order: linear (a big union at 5M
    for v in corners:  # faces sorted 3M corners, 0.25 s), the same numbers
        used[v] = True
    rank = np.empty(w, np.int64)
    verts = np.empty(len(corners), np.int64)
    k = 0
    for v in range(w):
        if used[v]:
            rank[v] = k
            verts[k] = v
            k += 1
    verts = verts[:k].copy()
    local = np.empty((len(faces), 3), np.int64)
    for i in range(len(faces)):
        for c in range(3):
            local[i, c] = rank[corners[3 * i + c]]
    return True, faces, verts, local, mean / norm


SPECULATE_FACES = 5000  # unions this large may be tried on a worker ahead of their turn, one a call
TRIAL_BATCH_FACES = 2000  # smaller ones go in calls of about this many faces (one a call costs its transfer)
CALLER_TRIAL_FACES = 500  # before each such call, this many faces of small unions are left to the caller, which
# tries them meanwhile (3,000-part kitbash: the caller tries 4.7k of 10k unions, merging 1.78 -> 1.3 s; when it
# was left a whole call's worth, 6.8k and 1.44 s)


def merge_charts(done: list[tuple[ChartMesh, np.ndarray]], topo: Topology, Vn: np.ndarray, area: np.ndarray,
                  method: str, effort: float, min_area: float, smooth: np.ndarray | None, cone_degrees: float,
                  progress: Progress, workers: ChartWorkers | None = None, weight: np.ndarray | None = None
                  ) -> tuple[list[tuple[ChartMesh, np.ndarray]], int]:
    """Merge neighbouring charts whose union still flattens well: shorter seams.

    Pairs whose shared seam is at least :data:`MERGE_SHARE` of the smaller
    chart's border (a strip beside a face of a CAD part, two halves of a limb)
    are tried in order of seam removed per face parametrised; a union whose
    faces do not all lie within ``cone_degrees`` of its mean normal is not
    tried (every chart keeps a flip-free in-cone projection, and a union that
    curved would not flatten within the bound anyway); the union is
    mapped (:func:`~uvtool.unwrapping.merge_trials.trial`) and kept when it passes
    :func:`~uvtool.unwrapping.chart_checks.chart_ok` within L2
    :data:`~uvtool.unwrapping.merge_trials.MERGE_STRETCH`
    and fills its rectangle at least :data:`MERGE_FILL` as well as the emptier
    chart did (so packing keeps its density). Each chart merges at most once a
    round, for :data:`MERGE_ROUNDS` rounds, and the trials parametrise at most
    ``effort`` times the mesh's faces in all: a cost bounded in advance and
    the same on every machine (results do not depend on timing).

    With ``workers`` (:class:`~uvtool.unwrapping.workers.ChartWorkers`), later
    pairs that no trial in flight touches are tried on the other cores while the
    caller tries the pair whose turn it is: a union of :data:`SPECULATE_FACES` or more
    alone, smaller ones in calls of about :data:`TRIAL_BATCH_FACES` faces, each after
    :data:`CALLER_TRIAL_FACES` left to the caller. Decisions are still taken in order,
    each from the same trial, so the charts are the same as without workers
    (a speculative trial whose pair is passed over is dropped).

    ``weight`` (m,) int64, optional: how many parts each face stands for (a representative of
    repeated parts, :mod:`~uvtool.unwrapping.repeats`, its class's size): a trial then costs its
    faces times its part's weight, out of ``effort`` times the weighted faces, as it would cost
    on the whole mesh where every copy is tried.

    Returns
    -------
    charts : the charts, merged
    merges : int
    """
    budget = effort * (int(weight.sum()) if weight is not None else len(topo.Fw))  # faces the trials may parametrise

    def cost(u: tuple) -> int:
        return len(u[0].F) * (int(weight[u[0].faces[0]]) if weight is not None else 1)

    if budget <= 0 or len(done) < 2:
        return done, 0
    first, Fw = topo.weld_first, np.ascontiguousarray(topo.Fw, dtype=np.int64)
    Vn = np.ascontiguousarray(Vn, dtype=np.float64)
    cos_cone = np.cos(np.radians(cone_degrees))
    merges = 0
    fills: dict[int, tuple[ChartMesh, float]] = {}  # by id of a chart's ChartMesh, kept so the id stays its own

    def fill(k: int) -> float:
        return fills[id(done[k][0])][1]

    for _ in range(MERGE_ROUNDS):
        labels = np.empty(len(topo.Fw), np.int64)
        for k, (chart, _) in enumerate(done):
            labels[chart.faces] = k
        pairs, shared, border = chart_borders(topo, Vn, labels)
        worth = shared >= MERGE_SHARE * np.minimum(border[pairs[:, 0]], border[pairs[:, 1]])
        size = np.array([len(c.faces) for c, _ in done])
        gain = shared / (size[pairs[:, 0]] + size[pairs[:, 1]])  # seam removed per face parametrised
        tries = pairs[np.flatnonzero(worth)[np.argsort(-gain[worth], kind="stable")]]
        tries = tries[~_outside_the_cone(tries, labels, len(done), Vn, first, Fw, cos_cone)]
        new = [k for k in np.unique(tries) if id(done[k][0]) not in fills]  # the charts a trial may compare with
        tries = tries.tolist()  # (a, b) pairs of Python ints: cheaper to index by and to hash than numpy's
        shares = merge_trials.fills([done[k] for k in new]).tolist()
        fills.update((id(done[k][0]), (done[k][0], f)) for k, f in zip(new, shares))
        taken = np.zeros(len(done), bool)
        merged: list[tuple[ChartMesh, np.ndarray]] = []
        unions: dict[int, tuple | None] = {}  # by position in ``tries``: the trial's arguments, None outside the cone

        def union(i: int) -> tuple | None:
            if i not in unions:
                a, b = tries[i]
                within, faces, verts, local, normal = _union(done[a][0].faces, done[b][0].faces, Fw, Vn, first,
                                                             cos_cone)
                unions[i] = None
                if within:
                    mesh = ChartMesh(Vn[first[verts]], local, faces, verts)
                    unions[i] = mesh, (mesh.V, mesh.F, normal, area[faces], smooth_start(smooth, verts, mesh.V),
                                       method, min_area)
            return unions[i]

        job_of: dict[int, tuple] = {}  # pair -> the worker call (a tuple of pairs) trying it
        live: dict[tuple, int] = {}  # a call's pairs whose turn has not come
        results: dict[int, tuple | None] = {}  # the trials of collected calls, by pair
        ahead = 0  # tries[:ahead] have been considered for a worker

        def speculate(i: int, left: float) -> None:
            """Hand idle workers later pairs that no trial in flight touches, within the budget ``left``:
            a large union alone, small ones in batches, each after some left to the caller."""
            nonlocal ahead
            if not workers.idle():
                return
            flight = [j for key in workers.pending.values() for j in key if j > i]
            busy = set(tries[i]).union(*(tries[j] for j in flight))
            left -= sum(cost(unions[j]) for j in flight)
            ahead = max(ahead, i + 1)
            while workers.idle() and ahead < len(tries) and left > 0:
                batch, faces, kept = [], 0, 0
                while ahead < len(tries) and left > 0:
                    j, ahead = ahead, ahead + 1
                    a, b = tries[j]
                    if taken[a] or taken[b] or a in busy or b in busy:
                        continue
                    busy.update((a, b))
                    big = size[a] + size[b] >= SPECULATE_FACES
                    if not big and kept < CALLER_TRIAL_FACES:  # the caller's, while it waits for the batch
                        kept += size[a] + size[b]
                        continue
                    if (u := union(j)) is not None:
                        batch.append(j)
                        faces += len(u[0].F)
                        left -= cost(u)
                    if big or faces >= TRIAL_BATCH_FACES:
                        break
                if batch:
                    key = tuple(batch)
                    workers.submit(key, merge_trials.trials, [unions[j][1] for j in key])
                    live[key] = len(key)
                    job_of.update((j, key) for j in key)

        def passed(i: int) -> None:
            """Pair ``i``'s turn is over. Its union is kept while a worker call holding it is pending (the
            call may yet be run here); a call none of whose pairs is still to come is dropped."""
            key = job_of.get(i)
            if key in live:
                live[key] -= 1
                if live[key]:
                    return
                del live[key]
                workers.drop(key)
                for j in key:
                    unions.pop(j, None)
            results.pop(i, None)
            unions.pop(i, None)

        def trial(i: int, u: tuple) -> tuple | None:
            """Pair ``i``'s trial: from its worker call (waited for, or run here if no worker started
            it), else run here."""
            key = job_of.get(i)
            if key in live:
                results.update(zip(key, workers.collect(key, merge_trials.trials, [unions[j][1] for j in key])))
                live.pop(key)
                for j in key:
                    if j < i:  # passed while the call was out
                        results.pop(j)
                        unions.pop(j, None)
            return results[i] if key is not None else merge_trials.trial(*u[1])

        for i, (a, b) in enumerate(tries):
            progress("merging charts", i, len(tries))
            if budget <= 0:
                break
            if taken[a] or taken[b] or (u := union(i)) is None:
                passed(i)
                continue
            budget -= cost(u)
            if workers is not None:
                speculate(i, budget)
            mapped = trial(i, u)
            passed(i)
            if mapped is not None and mapped[1] >= MERGE_FILL * min(fill(a), fill(b)):
                merged.append((u[0], mapped[0]))
                taken[a] = taken[b] = True
                merges += 1
        for key in list(workers.pending.values()) if workers is not None else ():
            workers.drop(key)  # passed over: the budget ran out
        done = [d for k, d in enumerate(done) if not taken[k]] + merged
        if not taken.any() or budget <= 0:
            break
    return done, merges
