"""Straighter chart borders: each border between two charts redrawn along the
shortest cut through a band of faces around it (a minimum s-t cut).

Charts grown face by face have saw-tooth borders: a face joins whichever chart
reaches it first, and on meshes of long thin triangles the teeth are several
faces deep, beyond what moving single faces (:func:`.charts.segment`'s border
smoothing) can fix. For every pair of neighbouring charts ``a`` and ``b``,
the faces of either within :data:`RINGS` hops of their common border form a
band; a band face may go to either chart whose mean normal it lies within
the given cone of (:func:`.charts.relaxed_limit`, under 90 degrees, so each
chart's in-cone projection stays flip-free). Edges between two band faces
cost their 3D length when their faces end in different charts; a band face
next to a face of ``a`` (or ``b``) outside the band pays that edge's length
if it goes to ``b`` (or ``a``). The cheapest labelling of the band is a
minimum cut of that graph (Dinic's maximum flow, in numba), so the border
becomes the shortest curve the band and the cones allow; a chart lying
wholly inside its neighbour's band and cone is absorbed. Edges to third
charts and to the mesh boundary cost the same either way and are left out.
The border is redrawn only when the cut is shorter than the current one.
A chart a cut leaves in pieces (a face the other cone refused, kept apart) is
split into its parts afterwards, so every chart stays edge-connected;
:data:`ROUNDS` passes over all borders.

The pairs are redrawn in order, each on the labels the ones before left; with two
cores, pairs that share no chart run side by side. A pair reads and writes only the
faces of its two charts (another pair's moves change a third chart's face to a fourth
one, never to either of them), so the pairs of a wave (:func:`_waves`: each one after
the last earlier pair sharing a chart with it) are independent, and running the waves
in turn gives the labels the sequential order gives, bit for bit.

On the unwrap benchmark the seams get 10-70% shorter (kitten 27.6 -> 20.1,
armadillo 53.3 -> 36.1, a noisy 82k-face icosphere 26.6 -> 9.1, as
``seams.length_normalized``) at L2 within 0.02 and mostly higher
utilization, for about 0.3 s per 100k faces.
"""

from __future__ import annotations

import numba
import numpy as np

from ..breadth_first import side_components
from ..geometry import group_normals
from ..threads import side_thread, thread_budget

__all__ = ["straighten_borders", "RINGS", "ROUNDS"]

RINGS = 4  # hops from a border its band reaches into each chart
ROUNDS = 2  # passes over all borders (a second absorbs what the first left thin)
SPLIT_FACES = 256  # border faces a wave needs before its pairs are split between two threads (a few ms)


@numba.njit(cache=True)
def _shared_length(Fw, Vw, f, g):  # pragma: no cover - numba
    """3D length of the edge faces ``f`` and ``g`` share (0 when they share fewer than two vertices)."""
    i0, i1, found = -1, -1, 0
    for s in range(3):
        for t in range(3):
            if Fw[f, s] == Fw[g, t]:
                if found == 0:
                    i0 = Fw[f, s]
                else:
                    i1 = Fw[f, s]
                found += 1
    if found < 2:
        return 0.0
    d0, d1, d2 = Vw[i0, 0] - Vw[i1, 0], Vw[i0, 1] - Vw[i1, 1], Vw[i0, 2] - Vw[i1, 2]
    return np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)


@numba.njit(cache=True)
def _band(start, nbr, labels, seeds, a, b, rings, local, queue, dist):  # pragma: no cover - numba
    """Faces of charts ``a`` and ``b`` within ``rings`` hops of ``seeds`` (through faces of the two
    charts only). ``local`` (-1 outside) gets their band index, ``queue`` the faces; returns the count."""
    n = 0
    for s in seeds:
        if (labels[s] == a or labels[s] == b) and local[s] < 0:
            local[s] = n
            dist[n] = 0
            queue[n] = s
            n += 1
    head = 0
    while head < n:
        f = queue[head]
        d = dist[head]
        head += 1
        if d >= rings:
            continue
        for k in range(start[f], start[f + 1]):
            g = nbr[k]
            if local[g] < 0 and (labels[g] == a or labels[g] == b):
                local[g] = n
                dist[n] = d + 1
                queue[n] = g
                n += 1
    return n


@numba.njit(cache=True)
def _max_flow_cut(n, eu, ev, ecap, src, snk):  # pragma: no cover - numba
    """Maximum flow (Dinic) from node ``n`` to node ``n + 1`` over undirected edges ``eu``-``ev`` of
    capacity ``ecap`` each way, plus ``src[i]`` from the source to node ``i`` and ``snk[i]`` from it to
    the sink (inf: never cut). Returns the nodes on the source's side of a minimum cut and the flow."""
    s, t = n, n + 1
    k = len(eu)
    m = 2 * k + 4 * n  # slots 2j and 2j + 1 are each other's reverse
    tail = np.empty(m, dtype=np.int64)
    head = np.empty(m, dtype=np.int64)
    cap = np.empty(m)
    for e in range(k):
        tail[2 * e], head[2 * e], cap[2 * e] = eu[e], ev[e], ecap[e]
        tail[2 * e + 1], head[2 * e + 1], cap[2 * e + 1] = ev[e], eu[e], ecap[e]
    for i in range(n):
        e = 2 * k + 4 * i
        tail[e], head[e], cap[e] = s, i, src[i]
        tail[e + 1], head[e + 1], cap[e + 1] = i, s, 0.0
        tail[e + 2], head[e + 2], cap[e + 2] = i, t, snk[i]
        tail[e + 3], head[e + 3], cap[e + 3] = t, i, 0.0
    # CSR by tail; the reverse of slot e (pairs 2j, 2j+1) found through the permutation
    first = np.zeros(n + 3, dtype=np.int64)
    for e in range(m):
        first[tail[e] + 1] += 1
    for v in range(n + 2):
        first[v + 1] += first[v]
    pos = first.copy()
    where = np.empty(m, dtype=np.int64)
    for e in range(m):
        where[e] = pos[tail[e]]
        pos[tail[e]] += 1
    to = np.empty(m, dtype=np.int64)
    res = np.empty(m)
    rev = np.empty(m, dtype=np.int64)
    for e in range(m):
        w = where[e]
        to[w] = head[e]
        res[w] = cap[e]
        rev[w] = where[e ^ 1]
    level = np.empty(n + 2, dtype=np.int64)
    queue = np.empty(n + 2, dtype=np.int64)
    it = np.empty(n + 2, dtype=np.int64)
    path = np.empty(n + 2, dtype=np.int64)  # slots of the current path
    flow = 0.0
    while True:
        level[:] = -1
        level[s] = 0
        queue[0] = s
        qh, qt = 0, 1
        while qh < qt:
            u = queue[qh]
            qh += 1
            for w in range(first[u], first[u + 1]):
                if res[w] > 0.0 and level[to[w]] < 0:
                    level[to[w]] = level[u] + 1
                    queue[qt] = to[w]
                    qt += 1
        if level[t] < 0:
            break
        it[:] = first[: n + 2]
        depth = 0
        u = s
        while True:
            if u == t:
                push = np.inf
                for d in range(depth):
                    push = min(push, res[path[d]])
                for d in range(depth):
                    res[path[d]] -= push
                    res[rev[path[d]]] += push
                flow += push
                depth = 0
                u = s
                continue
            advanced = False
            while it[u] < first[u + 1]:
                w = it[u]
                if res[w] > 0.0 and level[to[w]] == level[u] + 1:
                    path[depth] = w
                    depth += 1
                    u = to[w]
                    advanced = True
                    break
                it[u] += 1
            if not advanced:
                if u == s:
                    break
                level[u] = -1  # a dead end for this phase
                depth -= 1
                u = to[rev[path[depth]]]  # back to the edge's tail, past that edge
                it[u] += 1
    # The last search, which no longer reached the sink, marked what the residual graph reaches
    # from the source: its side of a minimum cut.
    return level[:n] >= 0, flow


@numba.njit(cache=True)
def _redraw(start, nbr, labels, band, local, Fw, Vw, a, b, may_a, may_b):  # pragma: no cover - numba
    """Relabel ``band`` (faces of charts ``a`` and ``b``; ``local`` their band index) along a minimum
    cut when that is shorter than the current border. Returns whether it redrew."""
    n = len(band)
    eu = np.empty(3 * n, dtype=np.int64)
    ev = np.empty(3 * n, dtype=np.int64)
    length = np.empty(3 * n)
    to_a = np.zeros(n)
    to_b = np.zeros(n)
    current = 0.0
    k = 0
    for i in range(n):
        f = band[i]
        for s in range(start[f], start[f + 1]):
            g = nbr[s]
            j = local[g]
            if j >= 0:
                if j > i:
                    w = _shared_length(Fw, Vw, f, g)
                    eu[k], ev[k], length[k] = i, j, w
                    k += 1
                    if labels[f] != labels[g]:
                        current += w
            elif labels[g] == a:
                w = _shared_length(Fw, Vw, f, g)
                to_a[i] += w
                if labels[f] == b:
                    current += w
            elif labels[g] == b:
                w = _shared_length(Fw, Vw, f, g)
                to_b[i] += w
                if labels[f] == a:
                    current += w
        if not may_b[i]:
            to_a[i] = np.inf
        elif not may_a[i]:
            to_b[i] = np.inf
    if current <= 0.0:
        return False
    side, cut = _max_flow_cut(n, eu[:k], ev[:k], length[:k], to_a, to_b)
    if not cut < current * (1.0 - 1e-9):
        return False
    for i in range(n):
        labels[band[i]] = a if side[i] else b
    return True


def straighten_borders(labels: np.ndarray, start: np.ndarray, nbr: np.ndarray, Fw: np.ndarray,
                       Vw: np.ndarray, normals: np.ndarray, areas: np.ndarray, cos_limit: float,
                       rings: int = RINGS, rounds: int = ROUNDS) -> tuple[np.ndarray, int]:
    """Redraw every border between two charts along a minimum cut (module docstring), ``rounds`` times.

    Parameters
    ----------
    labels : (m,) int64 chart of every face, 0..count-1
    start, nbr : the face adjacency (:func:`.charts.face_adjacency`)
    Fw : (m, 3) int64 faces over welded vertices ``Vw`` (w, 3) float64
    normals : (m, 3) float64 unit normals the charts grew on; ``areas`` (m,) their weights
    cos_limit : float
        Cosine of the angle limit: a face may join a chart only within it of the chart's mean normal.
    rings : int
        Hops from a border its band reaches into each chart.

    Returns
    -------
    labels : (m,) int64 dense, every chart edge-connected
    redrawn : int  borders redrawn
    """
    labels = np.array(labels, dtype=np.int64)  # a copy: the rounds relabel in place
    redrawn = 0
    for _ in range(rounds):
        count = int(labels.max()) + 1 if len(labels) else 0
        if count < 2:
            break
        moved = _round(labels, count, start, nbr, Fw, Vw, normals, areas, cos_limit, rings)
        _, labels = side_components(start, nbr, labels)  # dense; a chart a cut left in pieces: one per piece
        redrawn += moved
        if not moved:
            break
    return labels, redrawn


def _round(labels, count, start, nbr, Fw, Vw, normals, areas, cos_limit, rings) -> int:
    """One pass over every pair of neighbouring charts, ``labels`` updated in place; returns the borders redrawn."""
    chart_n = group_normals(labels, count, normals, areas)  # zero where they cancel: no face may join
    key, faces = _border_faces(start, nbr, labels, count)
    if not len(key):  # no two charts meet
        return 0
    order = np.argsort(key, kind="stable")
    key, faces = key[order], faces[order].ravel()  # border faces, by pair
    first = np.flatnonzero(np.concatenate([[True], key[1:] != key[:-1]]))
    pair = key[first]
    pa, pb, bounds = pair // count, pair % count, 2 * np.append(first, len(key))

    def run(which: np.ndarray, scratch: tuple) -> int:
        return _pairs(start, nbr, labels, pa, pb, which, faces, bounds, Fw, Vw, normals, chart_n, cos_limit, rings,
                      *scratch)

    mine = _scratch(len(labels))
    if thread_budget() < 2 or len(faces) < 2 * SPLIT_FACES:
        return run(np.arange(len(pa)), mine)
    wave = _waves(pa, pb, count)
    by_wave = np.argsort(wave, kind="stable")  # the waves in turn, each wave's pairs in their order
    ends = np.flatnonzero(np.diff(wave[by_wave])) + 1
    cost = np.diff(bounds)[by_wave]  # border faces: what a pair's band and cut grow with
    redrawn, held = 0, 0  # held: the start of the waves not yet run (small ones run together)
    theirs = None
    with side_thread() as side:
        for lo, hi in zip(np.concatenate([[0], ends]), np.append(ends, len(by_wave))):
            if hi - lo < 2 or cost[lo:hi].sum() < SPLIT_FACES:
                continue
            if held < lo:
                redrawn += run(by_wave[held:lo], mine)
            theirs = theirs or _scratch(len(labels))
            one, other = _halves(by_wave[lo:hi], cost[lo:hi])
            job = side.submit(run, other, theirs)
            redrawn += run(one, mine) + job.result()
            held = hi
        if held < len(by_wave):
            redrawn += run(by_wave[held:], mine)
    return redrawn


def _halves(pairs: np.ndarray, cost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``pairs`` (one wave's, in order) in two parts of about equal ``cost``, each in order: a few,
    costliest first, each to the lighter part; many, cut where the running cost passes half."""
    if len(pairs) > 64:
        half = min(1 + int(np.searchsorted(np.cumsum(cost), cost.sum() / 2)), len(pairs) - 1)
        return pairs[:half], pairs[half:]
    side, load = np.zeros(len(pairs), bool), [0, 0]
    for i in np.argsort(-cost, kind="stable"):
        side[i] = load[1] < load[0]
        load[int(side[i])] += int(cost[i])
    return pairs[~side], pairs[side]


def _scratch(m: int) -> tuple:
    """One thread's work arrays for :func:`_pairs`: band index of every face (-1 outside), queue, hops;
    int32 (m faces, fewer than 2^31), so a second thread's costs what one thread's int64 arrays did
    (60 MB at 5M faces)."""
    return np.full(m, -1, dtype=np.int32), np.empty(m, dtype=np.int32), np.empty(m, dtype=np.int32)


@numba.njit(cache=True, nogil=True)
def _waves(pa, pb, count):  # pragma: no cover - numba
    """(k,) int64: the wave of every pair ``(pa[k], pb[k])``, one more than the last earlier pair
    sharing a chart with it (1 if none): the pairs of a wave share no chart."""
    last = np.zeros(count, np.int64)
    wave = np.empty(len(pa), np.int64)
    for k in range(len(pa)):
        w = max(last[pa[k]], last[pb[k]]) + 1
        wave[k] = w
        last[pa[k]] = w
        last[pb[k]] = w
    return wave


@numba.njit(cache=True, nogil=True)
def _border_faces(start, nbr, labels, count):  # pragma: no cover - numba
    """Every adjacency ``(f, g)`` between charts, ``labels[f] < labels[g]``, in adjacency
    order: its pair's key ``labels[f] * count + labels[g]`` (k,) and the faces (k, 2)."""
    k = 0
    for f in range(len(start) - 1):
        for i in range(start[f], start[f + 1]):
            k += labels[f] < labels[nbr[i]]
    key = np.empty(k, np.int64)
    faces = np.empty((k, 2), np.int64)
    k = 0
    for f in range(len(start) - 1):
        for i in range(start[f], start[f + 1]):
            g = nbr[i]
            if labels[f] < labels[g]:
                key[k] = labels[f] * count + labels[g]
                faces[k, 0], faces[k, 1] = f, g
                k += 1
    return key, faces


@numba.njit(cache=True, nogil=True)
def _pairs(start, nbr, labels, pa, pb, which, faces, bounds, Fw, Vw, normals, chart_n, cos_limit, rings, local, queue,
           dist):  # pragma: no cover - numba
    """The band and cut of the pairs ``which`` in turn (pair ``k``: charts ``pa[k]`` and ``pb[k]``,
    ``faces[bounds[k]:bounds[k + 1]]`` the faces on either side of their border); ``labels``
    updated in place; ``local`` (-1 everywhere), ``queue`` and ``dist`` (m,) are this thread's work
    arrays (``local`` is left as it was). Returns the borders redrawn."""
    redrawn = 0
    for k in which:
        a, b = pa[k], pb[k]
        n = _band(start, nbr, labels, faces[bounds[k]:bounds[k + 1]], a, b, rings, local, queue, dist)
        band = queue[:n].copy()
        may_a = np.empty(n, dtype=np.bool_)
        may_b = np.empty(n, dtype=np.bool_)
        free = False  # a face that may end in either chart
        for i in range(n):
            f = band[i]
            da = normals[f, 0] * chart_n[a, 0] + normals[f, 1] * chart_n[a, 1] + normals[f, 2] * chart_n[a, 2]
            db = normals[f, 0] * chart_n[b, 0] + normals[f, 1] * chart_n[b, 1] + normals[f, 2] * chart_n[b, 2]
            may_a[i] = da >= cos_limit or labels[f] == a
            may_b[i] = db >= cos_limit or labels[f] == b
            free = free or (may_a[i] and may_b[i])
        # Every face held to its chart (two sides of a box: each outside the other's cone): the only
        # cut is the border as it is, so there is nothing to redraw.
        if free and _redraw(start, nbr, labels, band, local, Fw, Vw, a, b, may_a, may_b):
            redrawn += 1
        for i in range(n):
            local[band[i]] = -1
    return redrawn
