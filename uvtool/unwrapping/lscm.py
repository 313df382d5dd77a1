"""Least-squares conformal maps (Lévy et al. 2002): libigl's exact solve for
small charts, a reduced (Galerkin) solve for large ones.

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
from scipy.spatial import ConvexHull, Delaunay, QhullError

from ..csr import by_key, sort_row
from ..geometry import bounds, double_areas
from .boundary import boundary_edges

__all__ = ["lscm", "reduced_lscm", "REDUCED_FACES", "COARSE_VERTICES"]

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
    if len(F) > REDUCED_FACES:
        UV = reduced_lscm(V, F, pins, pinned, P, loop)
        if UV is not None:
            return UV
    UV, _ = igl.lscm(V, F, pins, pinned)
    return UV[:, :2]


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
    keep = sp.diags((~held).astype(np.float64))
    system = (keep @ Q @ keep + sp.diags(held.astype(np.float64))).tocsr()
    rhs = np.where(held, x, -(Q @ np.where(held, x, 0.0)))
    inverse_diagonal = 1.0 / system.diagonal()
    x, _ = cg(system, rhs, x0=x, rtol=1e-12, maxiter=iterations,
              M=LinearOperator(system.shape, matvec=lambda r: inverse_diagonal * r))
    return x.reshape(2, p).T


def _cotmatrix(V: np.ndarray, F: np.ndarray) -> sp.csc_matrix:
    """libigl's ``cotmatrix(V, F)`` (n, n), bit for bit: the same cotangents (squared
    edge lengths, Kahan's Heron area) summed in the order libigl's triplets sum
    (0.16 against 0.33 s for a 458k-face chart). Faces repeating a vertex, which
    interleave diagonal and edge triplets, are left to libigl."""
    F = np.ascontiguousarray(F, dtype=np.int64)
    if ((F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0])).any():
        return igl.cotmatrix(V, F).tocsc()
    n = len(V)
    indptr, indices, data = _cot_laplacian(np.ascontiguousarray(V, dtype=np.float64), F, n)
    return sp.csc_matrix((data, indices, indptr), shape=(n, n))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _cot_laplacian(V, F, n):  # pragma: no cover - numba
    """CSC arrays of :func:`_cotmatrix` (a zero-area face gives infinite cotangents, as there)."""
    m = F.shape[0]
    C = np.empty((m, 3))  # half the cotangent at each corner (libigl's cotmatrix_entries)
    l2 = np.empty(3)
    for i in range(m):
        for e in range(3):
            p, q = F[i, (e + 1) % 3], F[i, (e + 2) % 3]
            dx, dy, dz = V[p, 0] - V[q, 0], V[p, 1] - V[q, 1], V[p, 2] - V[q, 2]
            l2[e] = dx * dx + dy * dy + dz * dz
        a, b, c = np.sqrt(l2[0]), np.sqrt(l2[1]), np.sqrt(l2[2])
        if a < b:
            a, b = b, a
        if b < c:
            b, c = c, b
        if a < b:
            a, b = b, a
        twice_area = 0.5 * np.sqrt((a + (b + c)) * (c - (a - b)) * (c + (a - b)) * (a + (b - c)))
        if twice_area != twice_area:
            twice_area = 0.0
        C[i, 0] = (l2[1] + l2[2] - l2[0]) / twice_area / 4.0
        C[i, 1] = (l2[2] + l2[0] - l2[1]) / twice_area / 4.0
        C[i, 2] = (l2[0] + l2[1] - l2[2]) / twice_area / 4.0
    # Edge entries in libigl's triplet order (per face, edges (1,2), (2,0), (0,1); each (s, d) then (d, s)),
    # bucketed by column and stably sorted by row, so each sum runs in that order; the diagonal likewise.
    col = np.empty(6 * m, np.int64)
    row = np.empty(6 * m, np.int64)
    val = np.empty(6 * m)
    diag = np.zeros(n)
    k = 0
    for i in range(m):
        for e in range(3):
            s, d = F[i, (e + 1) % 3], F[i, (e + 2) % 3]
            row[k], col[k], val[k] = s, d, C[i, e]
            row[k + 1], col[k + 1], val[k + 1] = d, s, C[i, e]
            k += 2
            diag[s] += -C[i, e]
            diag[d] += -C[i, e]
    start, items = by_key(col, n)
    indptr = np.zeros(n + 1, np.int64)
    indices = np.empty(6 * m + n, np.int64)
    data = np.empty(6 * m + n)
    nnz = 0
    for v in range(n):
        seg = items[start[v]:start[v + 1]]
        sort_row(seg, row)
        placed = False
        i = 0
        while i < len(seg) or not placed:
            r = row[seg[i]] if i < len(seg) else n
            if not placed and v < r:
                indices[nnz], data[nnz] = v, diag[v]
                nnz += 1
                placed = True
                continue
            total = val[seg[i]]
            i += 1
            while i < len(seg) and row[seg[i]] == r:
                total += val[seg[i]]
                i += 1
            indices[nnz], data[nnz] = r, total
            nnz += 1
        indptr[v + 1] = nnz
    return indptr, indices[:nnz].copy(), data[:nnz].copy()


def _twice(M: sp.spmatrix) -> sp.csr_matrix:
    """``block_diag([M, M])`` in CSR, from ``M``'s own arrays (scipy's block_diag goes
    through COO: 67 against 21 ms for a 458k-face chart's Laplacian; the same matrix)."""
    M = M.tocsr()  # each row's entries in M's order, as block_diag leaves them
    r, c = M.shape
    return sp.csr_matrix((np.concatenate([M.data, M.data]), np.concatenate([M.indices, M.indices + c]),
                          np.concatenate([M.indptr, M.indptr[1:] + M.nnz])), shape=(2 * r, 2 * c))


def _vector_area_matrix(F: np.ndarray, n: int) -> sp.csc_matrix:
    """libigl's ``vector_area_matrix`` of a manifold, consistently oriented chart on
    ``n`` vertices: ``x^T A x`` with ``x = (u, v)`` is the signed area its boundary
    encloses, entries -1/4 at ``(a + n, b)``, ``(b, a + n)`` and 1/4 at ``(a, b + n)``,
    ``(b + n, a)`` for every boundary half-edge ``a -> b``. From the boundary alone
    (libigl visits every face: 213 ms for a 458k-face chart)."""
    e = boundary_edges(F)
    a, b = e[:, 0], e[:, 1]
    rows = np.concatenate([a + n, b, a, b + n])
    cols = np.concatenate([b, a + n, b + n, a])
    values = np.repeat([-0.25, -0.25, 0.25, 0.25], len(e))
    return sp.csc_matrix((values, (rows, cols)), shape=(2 * n, 2 * n))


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
    # libigl's LSCM energy x^T Q x over x = (u, v): the Dirichlet energy minus twice the signed area
    # enclosed by every boundary loop (libigl's vector area matrix), restricted to the coarse space.
    L = -_cotmatrix(V, F)
    Q = _twice(L) - 2.0 * _vector_area_matrix(F, len(V))
    Q = ((Q + Q.T) / 2).tocsr()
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
