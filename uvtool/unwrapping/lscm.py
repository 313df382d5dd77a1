"""Least-squares conformal maps (Lévy et al. 2002): a dense solve in numba for
tiny charts, libigl's exact sparse solve for the next sizes, a reduced (Galerkin)
solve for large ones.

Tiny charts (at most :data:`DENSE_VERTICES` vertices: a kitbashed or CAD mesh has
thousands, and merging tries thousands of unions of them) get the energy assembled
as libigl's (:func:`_energy`) and a dense Cholesky solve in one numba call: 15-80
µs against libigl's 90-270 µs, most of which is its Python wrapping (the energy
matrix it hands back as a scipy matrix). The same minimiser, to rounding (1e-13
relative on 10,000 merge trials of the 3,000-part benchmark).

The exact solve factors a sparse system of two unknowns per vertex; its cost
grows faster than the chart (measured here with libigl: 8 µs per face at 6.5k
faces, 23 at 52k, 85 at 264k). Charts of smooth, dense meshes are smooth maps
of their in-cone projection ``P``, so the reduced solve looks for the UVs in
the space of piecewise-linear functions of ``P`` over a coarse Delaunay
triangulation of about :data:`COARSE_VERTICES` of the chart's own vertices
(Ray & Lévy 2003 solve the same energy on a hierarchy instead): every vertex's
UV is the barycentric blend ``B c`` of the coarse values ``c``, and ``c``
minimises the LSCM energy ``x^T Q x`` restricted to that space,
``(B^T Q B) c = ...``, a system of a few thousand unknowns whatever the size of
the chart; a quarter of the samples lie on the boundary, so that no coarse
triangle spans a concave stretch of it. A few conjugate-gradient steps on the
full system then remove what the coarse space cannot represent (the error
within its triangles). Assembly, blend and steps are linear in the chart.

On the charts of a 327k-face icosphere (38k-48k faces each) this takes 0.2 s a
chart against libigl's 0.6-1.1 s, L2 stretch within 0.0015 of the exact map's. The result is checked like every
candidate; a reduced map with a flipped face (the projection is not a height
field, or the coarse space cannot follow the surface) is replaced by the exact
solve.
"""

from __future__ import annotations

import igl
import numba
import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import LinearOperator, cg, splu

from ..csr import by_key, half_edges, occurrences, sort_long_rows, sort_row
from ..geometry import bounds, double_areas
from .boundary import boundary_edges
from .dense import cholesky_solve

__all__ = ["lscm", "reduced_lscm", "principal_pins", "REDUCED_FACES", "COARSE_VERTICES", "DENSE_VERTICES"]

DENSE_VERTICES = 80  # charts with at most this many vertices get the dense solve
REDUCED_FACES = 20_000  # charts with more faces get the reduced solve
COARSE_VERTICES = 1_000  # interior samples of the coarse space (plus the projection's hull and the pins)
SMOOTHING_ITERATIONS = 20


def lscm(V: np.ndarray, F: np.ndarray, pins: np.ndarray, pinned: np.ndarray, P: np.ndarray,
         loop: np.ndarray) -> np.ndarray:
    """UVs of the chart ``V`` (p, 3), ``F`` (q, 3) minimising the LSCM energy
    with vertices ``pins`` (2,) at ``pinned`` (2, 2).

    ``P`` (p, 2) is the chart's in-cone projection, the domain of the reduced
    solve used above :data:`REDUCED_FACES` faces, and ``loop`` its boundary
    (vertex ids in order). Returns (p, 2) float64.
    """
    if len(V) <= DENSE_VERTICES:
        UV = _dense_lscm(np.ascontiguousarray(V, dtype=np.float64), np.ascontiguousarray(F, dtype=np.int64),
                         np.ascontiguousarray(pins, dtype=np.int64), np.ascontiguousarray(pinned, dtype=np.float64))
        if UV is not None:
            return UV
    if len(F) > REDUCED_FACES:
        UV = reduced_lscm(V, F, pins, pinned, P, loop)
        if UV is not None:
            return UV
    UV, _ = igl.lscm(V, F, pins, pinned)
    return UV[:, :2]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def principal_pins(P, loop):  # pragma: no cover - numba
    """(2,) int64: the two vertices of ``loop`` (k,) farthest apart along the main axis of
    their projections ``P[loop]`` (``P`` (p, 2)), the first minimum and first maximum along it:
    the pins of an LSCM map. The axis is the leading eigenvector of the 2x2 scatter matrix
    of the centred points (what an SVD of them gives, without its cost: 50 µs a chart)."""
    k = len(loop)
    cx = cy = 0.0
    for i in range(k):
        cx += P[loop[i], 0]
        cy += P[loop[i], 1]
    cx, cy = cx / k, cy / k
    sxx = sxy = syy = 0.0
    for i in range(k):
        dx, dy = P[loop[i], 0] - cx, P[loop[i], 1] - cy
        sxx += dx * dx
        sxy += dx * dy
        syy += dy * dy
    half = 0.5 * (sxx - syy)
    root = np.sqrt(half * half + sxy * sxy)
    if half >= 0.0:  # the better conditioned of the two forms of the eigenvector for the eigenvalue
        ax, ay = half + root, sxy  # (sxx + syy) / 2 + root
    else:
        ax, ay = sxy, root - half
    if ax == 0.0 and ay == 0.0:  # no spread, or an isotropic one: any axis
        ax = 1.0
    lo, hi = 0, 0
    tlo = thi = (P[loop[0], 0] - cx) * ax + (P[loop[0], 1] - cy) * ay
    for i in range(1, k):
        t = (P[loop[i], 0] - cx) * ax + (P[loop[i], 1] - cy) * ay
        if t < tlo:
            lo, tlo = i, t
        if t > thi:
            hi, thi = i, t
    return np.array([loop[lo], loop[hi]])


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _dense_lscm(V, F, pins, pinned):  # pragma: no cover - numba
    """LSCM of a tiny chart: the energy rows of :func:`_energy`, the pinned unknowns moved
    to the right-hand side, the rest solved by a dense Cholesky factorisation
    (:func:`~uvtool.unwrapping.dense.cholesky_solve`). (p, 2), or
    None when a face repeats a vertex (:func:`_energy` assembles those from libigl's
    matrices) or the system is not positive definite (left to libigl)."""
    found, UV = _dense_lscm_found(V, F, pins, pinned)
    return UV if found else None


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _dense_lscm_found(V, F, pins, pinned):  # pragma: no cover - numba
    """:func:`_dense_lscm` as ``(found, UV)``, UV empty when not found: what compiled callers
    take (a function given an optional array is compiled for the optional type)."""
    n = V.shape[0]
    for i in range(F.shape[0]):
        if F[i, 0] == F[i, 1] or F[i, 1] == F[i, 2] or F[i, 2] == F[i, 0]:
            return False, np.empty((0, 2))
    indptr, indices, data = _energy_rows(V, F, n)
    value = np.zeros(2 * n)
    slot = np.full(2 * n, -1, np.int64)  # each unknown's row in the free system, -2 when pinned
    for k in range(2):
        for d in range(2):
            value[pins[k] + d * n] = pinned[k, d]
            slot[pins[k] + d * n] = -2
    m = 0
    for r in range(2 * n):
        if slot[r] == -1:
            slot[r] = m
            m += 1
    A = np.zeros((m, m))
    x = np.zeros(m)  # the right-hand side, then the solution
    for r in range(2 * n):
        i = slot[r]
        if i < 0:
            continue
        for j in range(indptr[r], indptr[r + 1]):
            c = slot[indices[j]]
            if c >= 0:
                A[i, c] += data[j]
            else:
                x[i] -= data[j] * value[indices[j]]
    if not cholesky_solve(A, x):
        return False, np.empty((0, 2))
    UV = np.empty((n, 2))
    for v in range(n):
        for d in range(2):
            r = v + d * n
            UV[v, d] = value[r] if slot[r] < 0 else x[slot[r]]
    return True, UV


def _spread(P: np.ndarray, samples: int) -> np.ndarray:
    """About ``samples`` indices into ``P`` (p, 2), evenly spread: the first
    point in each occupied cell of a square grid sized to the points' area."""
    lo, hi = bounds(P)
    extent = hi - lo
    h = max(float(np.sqrt(extent[0] * extent[1] / samples)), float(extent.max()) / samples, 1e-300)
    cell = np.floor((P - lo) / h).astype(np.int64)
    key = cell[:, 0] * (int(cell[:, 1].max()) + 1) + cell[:, 1]
    return np.unique(key, return_index=True)[1]


def _coarse_space(P: np.ndarray, loop: np.ndarray, pins: np.ndarray, samples: int
                  ) -> tuple[sp.csr_matrix, np.ndarray] | None:
    """The (p, c) blend ``B`` from coarse values to every vertex, and the pins'
    coarse indices; None when the projection cannot carry a triangulation."""
    from scipy.spatial import ConvexHull, Delaunay, QhullError  # only charts past REDUCED_FACES: 84 ms a process

    p = len(P)
    try:
        hull = ConvexHull(P).vertices
        border = loop[:: max(1, len(loop) * 4 // samples)]  # a quarter of the samples on the boundary, so that
        # no long Delaunay edge spans a concave stretch of it
        pick = np.unique(np.concatenate([pins, hull, border, _spread(P, samples)]))
        tri = Delaunay(P[pick])
    except QhullError:
        return None
    simplex = tri.find_simplex(P)
    if (simplex < 0).any():  # on the hull within rounding: look again with a tolerance
        bad = np.flatnonzero(simplex < 0)
        simplex[bad] = tri.find_simplex(P[bad], tol=1e-9 * float(np.ptp(P, axis=0).max()))
        if (simplex < 0).any():
            return None
    T = tri.transform[simplex]
    w = np.einsum("nij,nj->ni", T[:, :2], P - T[:, 2])
    weights = np.column_stack([w, 1.0 - w.sum(axis=1)])
    used = np.unique(tri.simplices)  # Qhull may leave out a point it merged with another
    index = np.full(len(pick), -1, dtype=np.int64)
    index[used] = np.arange(len(used))
    where = np.searchsorted(pick, pins)
    if (index[where] < 0).any():
        return None
    B = sp.csr_matrix((weights.ravel(), (np.repeat(np.arange(p), 3), index[tri.simplices[simplex]].ravel())),
                      shape=(p, len(used)))
    return B, index[where]


def _smooth(Q: sp.csr_matrix, x: np.ndarray, pins: np.ndarray, iterations: int = SMOOTHING_ITERATIONS) -> np.ndarray:
    """A few Jacobi-preconditioned conjugate-gradient steps on the full system
    ``Q`` (2p, 2p) from ``x`` (2p,), the pins held: they remove the error the
    coarse space cannot represent, which lies within its triangles (on a
    40k-face cap 10 steps take the mean conformal distortion from 1.0144 to
    1.0021, the exact solve's being 1.0012). Returns (p, 2)."""
    p = len(x) // 2
    held = np.zeros(2 * p, dtype=bool)
    held[np.concatenate([pins, pins + p])] = True
    system = sp.csr_matrix(_held_rows(Q.indptr, Q.indices, Q.data, held), shape=Q.shape)
    rhs = np.where(held, x, -(Q @ np.where(held, x, 0.0)))
    inverse_diagonal = 1.0 / system.diagonal()
    x, _ = cg(system, rhs, x0=x, rtol=1e-12, maxiter=iterations,
              M=LinearOperator(system.shape, matvec=lambda r: inverse_diagonal * r))
    return x.reshape(2, p).T


@numba.njit(cache=True, nogil=True)
def _held_rows(indptr, indices, data, held):  # pragma: no cover - numba
    """CSR arrays (data, indices, indptr) of the canonical CSR matrix ``Q`` with the rows
    and columns of ``held`` variables replaced by the identity's: the system whose
    solution keeps them at their right-hand side."""
    n = len(indptr) - 1
    size = len(indices)
    for r in range(n):
        size += held[r]
    out_ptr = np.zeros(n + 1, np.int64)
    out_idx = np.empty(size, np.int64)
    out_val = np.empty(size)
    nnz = 0
    for r in range(n):
        if held[r]:
            out_idx[nnz], out_val[nnz] = r, 1.0
            nnz += 1
        else:
            for j in range(indptr[r], indptr[r + 1]):
                if not held[indices[j]]:
                    out_idx[nnz], out_val[nnz] = indices[j], data[j]
                    nnz += 1
        out_ptr[r + 1] = nnz
    return out_val[:nnz], out_idx[:nnz], out_ptr  # views: at most the held rows' entries spare


def _energy(V: np.ndarray, F: np.ndarray) -> sp.csr_matrix:
    """libigl's LSCM energy ``Q`` (2n, 2n) of a manifold, consistently oriented chart,
    as scipy assembles it from libigl's matrices (``Q = block_diag(L, L) - 2 A``,
    symmetrised by ``(Q + Q.T) / 2``; ``L`` the negated ``cotmatrix``, ``A`` the
    ``vector_area_matrix``), bit for bit: ``x^T Q x`` with ``x = (u, v)`` is the
    Dirichlet energy minus twice the signed area the boundary encloses.

    One pass (0.22 against 0.41 s of CPU for a 458k-face chart): the cotangents as libigl
    computes them (squared edge lengths, Kahan's Heron area) summed in the order its
    triplets sum; the area part, -1/4 at ``(a + n, b)``, ``(b, a + n)`` and 1/4 at
    ``(a, b + n)``, ``(b + n, a)`` for every boundary half-edge ``a -> b``, from the
    boundary alone (multiples of 1/4: any order sums them exactly). Canonical CSR
    without stored zeros, as scipy's sums leave it. Faces repeating a vertex, whose
    triplets interleave differently, are assembled from libigl's matrices."""
    F = np.ascontiguousarray(F, dtype=np.int64)
    n = len(V)
    if ((F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0])).any():  # (never a pipeline
        e = boundary_edges(F)  # chart's: a zero-area face is a chart of its own)
        a, b = e[:, 0], e[:, 1]
        area = sp.csr_matrix((np.repeat([0.5, 0.5, -0.5, -0.5], len(e)), (
            np.concatenate([a + n, b, a, b + n]), np.concatenate([b, a + n, b + n, a]))), shape=(2 * n, 2 * n))
        Q = -sp.block_diag([igl.cotmatrix(V, F)] * 2) + area
        return ((Q + Q.T) / 2).tocsr()
    indptr, indices, data = _energy_rows(np.ascontiguousarray(V, dtype=np.float64), F, n)
    return sp.csr_matrix((data, indices, indptr), shape=(2 * n, 2 * n))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _energy_rows(V, F, n):  # pragma: no cover - numba
    """CSR arrays of :func:`_energy` of the faces ``F`` (m, 3) on ``V`` (n, 3) (a zero-area
    face gives infinite cotangents, as libigl's); a half-edge ``a -> b`` is on the boundary
    when no face runs ``b -> a``, as :func:`~uvtool.unwrapping.boundary.boundary_edges` has it."""
    m = F.shape[0]
    C = np.empty((m, 3))  # half the cotangent at each corner (libigl's cotmatrix_entries)
    l2 = np.empty(3)
    diag = np.zeros(n)  # the diagonal's triplets sum in face order
    for i in range(m):
        for e in range(3):
            p, q = F[i, (e + 1) % 3], F[i, (e + 2) % 3]
            dx, dy, dz = V[p, 0] - V[q, 0], V[p, 1] - V[q, 1], V[p, 2] - V[q, 2]
            l2[e] = dx * dx + dy * dy + dz * dz
        x, y, z = np.sqrt(l2[0]), np.sqrt(l2[1]), np.sqrt(l2[2])
        if x < y:
            x, y = y, x
        if y < z:
            y, z = z, y
        if x < y:
            x, y = y, x
        twice_area = 0.5 * np.sqrt((x + (y + z)) * (z - (x - y)) * (z + (x - y)) * (x + (y - z)))
        if twice_area != twice_area:
            twice_area = 0.0
        C[i, 0] = (l2[1] + l2[2] - l2[0]) / twice_area / 4.0
        C[i, 1] = (l2[2] + l2[0] - l2[1]) / twice_area / 4.0
        C[i, 2] = (l2[0] + l2[1] - l2[2]) / twice_area / 4.0
        for e in range(3):
            diag[F[i, (e + 1) % 3]] += -C[i, e]
            diag[F[i, (e + 2) % 3]] += -C[i, e]
    vstart, corners, target = half_edges(F, n)  # each vertex's corners in face order, their half-edges' ends
    lookup = target.copy()  # target's rows, a hub's sorted (target itself keeps the corners' order)
    sort_long_rows(vstart, lookup)
    boundary = np.zeros(3 * m, np.bool_)  # half-edge j with no half-edge back
    k = 0
    for v in range(n):
        for j in range(vstart[v], vstart[v + 1]):
            boundary[j] = occurrences(lookup[vstart[target[j]]:vstart[target[j] + 1]], v) == 0
            k += boundary[j]
    arow = np.empty(4 * k, np.int64)  # -2 times the vector area matrix
    acol = np.empty(4 * k, np.int64)
    aval = np.empty(4 * k)
    i = 0
    for v in range(n):
        for j in range(vstart[v], vstart[v + 1]):
            if not boundary[j]:
                continue
            a, b = v, target[j]
            arow[4 * i], acol[4 * i], aval[4 * i] = a + n, b, 0.5
            arow[4 * i + 1], acol[4 * i + 1], aval[4 * i + 1] = b, a + n, 0.5
            arow[4 * i + 2], acol[4 * i + 2], aval[4 * i + 2] = a, b + n, -0.5
            arow[4 * i + 3], acol[4 * i + 3], aval[4 * i + 3] = b + n, a, -0.5
            i += 1
    astart, aitems = by_key(arow, 2 * n)
    size = 2 * (n + 3 * m + k) + 4 * k  # a manifold chart's n + 2 E Laplacian entries twice, 2 E = 3 m + k
    indptr = np.zeros(2 * n + 1, np.int64)
    indices = np.empty(size, np.int64)
    data = np.empty(size)
    lap = np.empty(n, np.int64)  # row v's Laplacian entries: indices[lap[v]:lap_end[v]]
    lap_end = np.empty(n, np.int64)
    longest = 0
    for v in range(n):
        longest = max(longest, vstart[v + 1] - vstart[v])
    rows = np.empty(2 * longest, np.int64)  # a column's edge triplets: row, value, in triplet order
    vals = np.empty(2 * longest)
    order = np.empty(2 * longest, np.int64)
    nnz = 0
    for r in range(2 * n):
        v = r % n
        need = (astart[r + 1] - astart[r]) + (2 * (vstart[v + 1] - vstart[v]) + 1 if r < n else lap_end[v] - lap[v])
        if nnz + need > len(indices):  # not a manifold chart: more entries than counted
            grown = max(2 * len(indices), nnz + need)
            indices = np.concatenate((indices[:nnz], np.empty(grown - nnz, np.int64)))
            data = np.concatenate((data[:nnz], np.empty(grown - nnz)))
        for part in range(2):  # columns below n first: row r < n's Laplacian, row r >= n's area entries
            if (part == 0) == (r < n):
                if r >= n:  # the same entries as row v's, n columns on
                    for j in range(lap[v], lap_end[v]):
                        indices[nnz], data[nnz] = indices[j] + n, data[j]
                        nnz += 1
                    continue
                lap[v] = nnz
                t = 0
                for h in range(vstart[v], vstart[v + 1]):  # edges (v, next) and (v, previous) of the face
                    i, j = corners[h] // 3, corners[h] % 3
                    rows[t], vals[t] = target[h], C[i, (j + 2) % 3]
                    rows[t + 1], vals[t + 1] = F[i, (j + 2) % 3], C[i, (j + 1) % 3]
                    t += 2
                seg = order[:t]
                for j in range(t):
                    seg[j] = j
                sort_row(seg, rows)  # stably: equal rows keep their triplet (face) order
                placed = False
                j = 0
                while j < t or not placed:
                    row = rows[seg[j]] if j < t else n
                    if not placed and v < row:
                        if diag[v] != 0.0:
                            indices[nnz], data[nnz] = v, -diag[v]
                            nnz += 1
                        placed = True
                        continue
                    total = vals[seg[j]]
                    j += 1
                    while j < t and rows[seg[j]] == row:
                        total += vals[seg[j]]
                        j += 1
                    if total != 0.0:
                        indices[nnz], data[nnz] = row, -total
                        nnz += 1
                lap_end[v] = nnz
            else:
                seg = aitems[astart[r]:astart[r + 1]]
                sort_row(seg, acol)
                j = 0
                while j < len(seg):
                    col, total = acol[seg[j]], aval[seg[j]]
                    j += 1
                    while j < len(seg) and acol[seg[j]] == col:
                        total += aval[seg[j]]
                        j += 1
                    if total != 0.0:
                        indices[nnz], data[nnz] = col, total
                        nnz += 1
        indptr[r + 1] = nnz
    return indptr, indices[:nnz], data[:nnz]  # views: at most the few entries a sum cancelled spare


def _twice(M: sp.spmatrix) -> sp.csr_matrix:
    """``block_diag([M, M])`` in CSR, from ``M``'s own arrays (scipy's block_diag goes
    through COO: 67 against 21 ms for a 458k-face chart's Laplacian; the same matrix)."""
    M = M.tocsr()  # each row's entries in M's order, as block_diag leaves them
    r, c = M.shape
    return sp.csr_matrix((np.concatenate([M.data, M.data]), np.concatenate([M.indices, M.indices + c]),
                          np.concatenate([M.indptr, M.indptr[1:] + M.nnz])), shape=(2 * r, 2 * c))


def reduced_lscm(V: np.ndarray, F: np.ndarray, pins: np.ndarray, pinned: np.ndarray, P: np.ndarray,
                 loop: np.ndarray, samples: int = COARSE_VERTICES) -> np.ndarray | None:
    """The LSCM energy minimised over piecewise-linear functions of ``P`` on a
    coarse triangulation (module docstring); (p, 2) float64, or None when the
    coarse space cannot be built or the map flips a face."""
    space = _coarse_space(P, loop, pins, samples)
    if space is None:
        return None
    B, coarse_pins = space
    c = B.shape[1]
    # libigl's LSCM energy x^T Q x over x = (u, v), restricted to the coarse space.
    Q = _energy(V, F)
    Bb = _twice(B)
    Q_fine, Q = Q, (Bb.T @ Q @ Bb).tocsc()
    fixed = np.concatenate([coarse_pins, coarse_pins + c])
    free = np.ones(2 * c, dtype=bool)
    free[fixed] = False
    values = np.concatenate([pinned[:, 0], pinned[:, 1]])
    x = np.zeros(2 * c)
    x[fixed] = values
    try:
        x[free] = splu(Q[free][:, free], permc_spec="COLAMD").solve(-(Q[:, fixed][free] @ values))
    except RuntimeError:  # singular: the coarse space is degenerate
        return None
    UV = _smooth(Q_fine, np.concatenate([B @ x[:c], B @ x[c:]]), pins)
    a = double_areas(UV, F)
    if not np.isfinite(UV).all() or not ((a > 0).all() or (a < 0).all()):  # mirrored is fine, mixed is a flip
        return None
    return UV
