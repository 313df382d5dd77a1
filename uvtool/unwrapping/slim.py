"""SLIM iterations (Rabinovich et al. 2017) on the symmetric Dirichlet energy
for charts of more than :data:`LARGE_FACES` faces, linear in the chart, and for
tiny charts (:data:`DENSE_VERTICES`) the same iteration solved densely in one
numba call (:func:`dense_slim`); libigl's iteration takes the sizes between.

libigl's SLIM factors its global system exactly: 20 µs a face on the 8k-face
charts of a noisy icosphere, 40 µs at 45k faces and more beyond (a 1.3M-face
noisy sphere: 97 s of SLIM in a 148 s unwrap). Here the global step is solved
by preconditioned conjugate gradients warm-started at the current map,
matrix-free (one pass over the faces an iteration), to :data:`CG_TOLERANCE`:
within 0.001 L2 of the exactly solved step on the charts measured (see
:data:`LARGE_FACES`). As in SLIM, the step towards the proxy's minimiser is
cut before any face flips (the smallest positive root of each face's signed
area along the step, times 0.8) and halved until the symmetric Dirichlet
energy decreases, so the result is flip-free and no worse than the start.

Per face ``f`` with Jacobian ``J = U diag(s) Vᵀ`` (in a 2D frame of the face),
the proxy is ``A_f ‖W (J − R)‖²`` with ``R = U Vᵀ`` and ``W = U diag(w) Uᵀ``,
``w_i² = (s_i + 1)(s_i² + 1) / s_i³`` (SLIM's weights for this energy:
``w² = E'(s) / (2 (s − 1))`` with ``E(s) = s² + s⁻²``).
"""

from __future__ import annotations

import numba
import numpy as np

from .dense import cholesky_solve

__all__ = ["slim", "slim_step", "dense_slim", "cg_budget", "LARGE_FACES", "DENSE_VERTICES", "STEPS", "CG_TOLERANCE",
           "CG_WORK"]

LARGE_FACES = 1000  # charts with more faces take this SLIM; smaller ones libigl's (cheap there) ...
DENSE_VERTICES = 80  # ... but for charts of at most this many vertices: dense_slim
# Measured against libigl's exact iteration and this step's global system solved exactly (sparse LU):
# solved to CG_TOLERANCE, the step is within 0.001 L2 of the exact one on every chart of a noisy kitten
# (106k faces, noise half an edge, charts of 1-15k faces) and below libigl's on each of them (15,078
# faces: 1.0546 against 1.0554), 4-6x faster (0.11 s against 0.33 s there); 30 iterations (the old
# fixed count) left that chart at 1.0680. On a 2%-noise icosphere (82k faces) libigl's iteration ends
# 0.005-0.015 lower on 7 of 9 charts and higher on 2 (L2 1.239 against 1.246 for the mesh; utilization
# 0.643 against 0.672), at a fifth of the cost. On a 42k-face chart of a rough sphere one step reaches
# L2 1.254 in 0.29 s, libigl 1.238 in 1.8 s; two steps 1.230, but the whole 327k-face sphere then
# packed at 0.549 against 0.625 for one (relaxed further, the borders follow the noise).
STEPS = 1
CG_TOLERANCE = 1e-4  # the global step's conjugate gradients stop at this share of the first r.z ...
CG_WORK = 3_000_000  # ... or after this many face-iterations (at least CG_MIN_ITERATIONS): linear cost
CG_MIN_ITERATIONS = 30
STEP_SAFETY = 0.8  # of the largest flip-free step
HALVINGS = 12


def slim(V: np.ndarray, F: np.ndarray, UV0: np.ndarray, steps: int = STEPS) -> np.ndarray:
    """``steps`` iterations of :func:`slim_step` from the flip-free map ``UV0`` (p, 2)."""
    UV = UV0
    for _ in range(steps):
        UV = slim_step(V, F, UV)
    return UV


def dense_slim(V: np.ndarray, F: np.ndarray, UV0: np.ndarray) -> np.ndarray | None:
    """One SLIM iteration from the flip-free map ``UV0`` (p, 2) of a tiny chart ``V`` (p, 3),
    ``F`` (q, 3), its global step solved exactly (dense Cholesky, vertex 0 held: the proxy
    does not see translations), all in one numba call: 20-40 µs against libigl's 290 µs a
    call on the charts of kitbashed meshes. As :func:`slim_step` otherwise; None when the
    system is singular to rounding (a collapsed face)."""
    return _dense_step(np.ascontiguousarray(V, dtype=np.float64), np.ascontiguousarray(F, dtype=np.int64),
                       np.ascontiguousarray(UV0, dtype=np.float64))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _dense_step(V, F, x):  # pragma: no cover - numba
    """:func:`dense_slim`'s iteration: the map, or None when the system is singular."""
    found, UV = _dense_step_found(V, F, x)
    return UV if found else None


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _dense_step_found(V, F, x):  # pragma: no cover - numba
    """:func:`_dense_step` as ``(found, UV)``, UV empty when not found: what compiled callers take."""
    D, area = _gradients(V, F)
    J = _jacobians(D, F, x)
    x, J = _best_scale(x, J, area)
    energy0 = _energy(J, area)
    q, p = F.shape[0], x.shape[0]
    M = np.empty((q, 3))
    R = np.empty((q, 2, 2))
    _proxy_faces(J, area, M, R)
    rhs = np.zeros_like(x)
    _rhs(F, D, M, R, rhs)
    m = 2 * p - 2  # unknowns 2 v + c of vertices 1.. (vertex 0 held where it is)
    A = np.zeros((m, m))
    b = np.empty(m)
    for i in range(m):
        b[i] = rhs[(i + 2) // 2, (i + 2) % 2]
    for f in range(q):
        for j in range(2):
            for k in range(3):
                rk = 2 * F[f, k] - 2
                if rk < 0:
                    continue
                for l in range(3):
                    w = D[f, j, k] * D[f, j, l]
                    rl = 2 * F[f, l] - 2
                    for c in range(2):
                        for e in range(2):  # H's (u, u), (u, v), (v, u), (v, v) entries: M's xx, xy, xy, yy
                            value = w * M[f, c + e]
                            if rl < 0:
                                b[rk + c] -= value * x[0, e]
                            else:
                                A[rk + c, rl + e] += value
    if not cholesky_solve(A, b):
        return False, np.empty((0, 2))
    step = np.zeros_like(x)
    for i in range(m):
        step[(i + 2) // 2, (i + 2) % 2] = b[i] - x[(i + 2) // 2, (i + 2) % 2]
    return True, _line_search(D, F, area, x, step, energy0)


def slim_step(V: np.ndarray, F: np.ndarray, UV0: np.ndarray, cg_iterations: int | None = None) -> np.ndarray:
    """One SLIM iteration from the flip-free map ``UV0``.

    Parameters
    ----------
    V : (p, 3) float64
        Chart positions.
    F : (q, 3) int64
        Its faces (no degenerate ones: every face needs an area).
    UV0 : (p, 2) float64
        A map with every face counter-clockwise.
    cg_iterations : int, optional
        Most conjugate-gradient iterations of the global step; by default
        :func:`cg_budget` of ``q`` (they stop earlier at
        :data:`CG_TOLERANCE`).

    Returns
    -------
    (p, 2) float64
        A flip-free map whose symmetric Dirichlet energy is at most that of ``UV0``.
    """
    F = np.ascontiguousarray(F, dtype=np.int64)
    D, area = _gradients(np.ascontiguousarray(V, dtype=np.float64), F)
    x = np.ascontiguousarray(UV0, dtype=np.float64)
    J = _jacobians(D, F, x)
    x, J = _best_scale(x, J, area)
    energy0 = _energy(J, area)
    M, R = _proxy(J, area)
    rhs = np.zeros_like(x)
    _rhs(F, D, M, R, rhs)
    diag = np.zeros_like(x)
    _diagonal(F, D, M, diag)
    if cg_iterations is None:
        cg_iterations = cg_budget(len(F))
    target = _cg(F, D, M, rhs, diag, x, cg_iterations)
    step = target - x
    return _line_search(D, F, area, x, step, energy0)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _line_search(D, F, area, x, step, energy0):  # pragma: no cover - numba
    """``x + t step`` for the first ``t`` from ``min(1, STEP_SAFETY`` times the largest
    flip-free step) halved up to :data:`HALVINGS` times whose energy is below ``energy0``;
    ``x`` if none is."""
    t = min(1.0, STEP_SAFETY * _flip_free_step(F, x, step))
    for _ in range(HALVINGS):
        trial = x + t * step
        if _energy(_jacobians(D, F, trial), area) < energy0:
            return trial
        t *= 0.5
    return x


def cg_budget(faces: int) -> int:
    """The most conjugate-gradient iterations a step of a chart of ``faces`` faces takes:
    :data:`CG_WORK` face-iterations, at least :data:`CG_MIN_ITERATIONS`."""
    return max(CG_MIN_ITERATIONS, CG_WORK // max(faces, 1))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _gradients(V, F):  # pragma: no cover - numba
    """(q, 2, 3) coefficients of the x and y gradient of a linear function on each
    face (in a frame with x along its first edge) on its three corner values, and
    (q,) face areas."""
    q = F.shape[0]
    D = np.zeros((q, 2, 3))
    area = np.empty(q)
    for f in range(q):
        p0, p1, p2 = V[F[f, 0]], V[F[f, 1]], V[F[f, 2]]
        e1x, e1y, e1z = p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]
        e2x, e2y, e2z = p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]
        a = np.sqrt(e1x * e1x + e1y * e1y + e1z * e1z)
        bx = (e2x * e1x + e2y * e1y + e2z * e1z) / a
        cx, cy, cz = e1y * e2z - e1z * e2y, e1z * e2x - e1x * e2z, e1x * e2y - e1y * e2x
        by = np.sqrt(cx * cx + cy * cy + cz * cz) / a
        D[f, 0, 0], D[f, 0, 1] = -1 / a, 1 / a
        D[f, 1, 0], D[f, 1, 1], D[f, 1, 2] = (bx - a) / (a * by), -bx / (a * by), 1 / by
        area[f] = 0.5 * a * by
    return D, area


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _jacobians(D, F, x):  # pragma: no cover - numba
    """(q, 2, 2): rows u and v, columns their x and y derivatives."""
    J = np.empty((F.shape[0], 2, 2))
    for f in range(F.shape[0]):
        for c in range(2):
            for j in range(2):
                J[f, c, j] = D[f, j, 0] * x[F[f, 0], c] + D[f, j, 1] * x[F[f, 1], c] + D[f, j, 2] * x[F[f, 2], c]
    return J


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _best_scale(x, J, area):  # pragma: no cover - numba
    """``x`` and ``J`` scaled by the ``c`` minimising the energy ``Σ A (c² ‖J‖² + c⁻² ‖J⁻¹‖²)``:
    ``c⁴ = Σ A ‖J⁻¹‖² / Σ A ‖J‖²``. The map's overall size is its slowest mode, which a few
    gradient steps barely move; a start mapped on the smoothed surface is smaller than the
    rough one it stands for."""
    inverse = direct = 0.0
    for f in range(J.shape[0]):
        det = J[f, 0, 0] * J[f, 1, 1] - J[f, 0, 1] * J[f, 1, 0]
        frob = J[f, 0, 0] ** 2 + J[f, 0, 1] ** 2 + J[f, 1, 0] ** 2 + J[f, 1, 1] ** 2
        inverse += area[f] * frob / det**2
        direct += area[f] * frob
    c = (inverse / direct) ** 0.25
    if not (np.isfinite(c) and c > 0):  # a collapsed face: left to the energy test, which refuses it
        return x, J
    return x * c, J * c


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _energy(J, area):  # pragma: no cover - numba
    """Symmetric Dirichlet energy ``Σ A (‖J‖² + ‖J⁻¹‖²)``; infinite if a face flipped or collapsed."""
    total = 0.0
    for f in range(J.shape[0]):
        det = J[f, 0, 0] * J[f, 1, 1] - J[f, 0, 1] * J[f, 1, 0]
        if not det > 0:
            return np.inf
        frob = J[f, 0, 0] ** 2 + J[f, 0, 1] ** 2 + J[f, 1, 0] ** 2 + J[f, 1, 1] ** 2
        total += area[f] * frob * (1 + 1 / det**2)
    return total


def _proxy(J: np.ndarray, area: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(q, 3) ``A Wᵀ W`` as (xx, xy, yy), and (q, 2, 2) the target rotations ``R``."""
    M = np.empty((len(J), 3))
    R = np.empty((len(J), 2, 2))
    _proxy_faces(J, area, M, R)
    return M, R


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _proxy_faces(J, area, M, R):
    """Closed-form SVD of each 2x2 ``J = rot(φ) diag(s1, s2) rot(θ)`` (det > 0): with
    ``E, F, G, H = (a + d) / 2, (a - d) / 2, (c + b) / 2, (c - b) / 2``, ``s1, s2 = Q ± P``
    for ``Q = |(E, H)|``, ``P = |(F, G)|``, ``φ + θ = atan2(H, E)``, ``φ - θ = atan2(G, F)``;
    then ``R = rot(φ + θ)`` and ``A Wᵀ W = A rot(φ) diag(w1², w2²) rot(φ)ᵀ``."""
    for f in range(J.shape[0]):
        a, b, c, d = J[f, 0, 0], J[f, 0, 1], J[f, 1, 0], J[f, 1, 1]
        e, g_f, g, h = (a + d) / 2, (a - d) / 2, (c + b) / 2, (c - b) / 2
        q, p = np.hypot(e, h), np.hypot(g_f, g)
        s1, s2 = q + p, q - p
        turn = np.arctan2(h, e)
        phi = (turn + np.arctan2(g, g_f)) / 2
        w1 = (s1 + 1) * (s1 * s1 + 1) / s1**3
        w2 = (s2 + 1) * (s2 * s2 + 1) / s2**3
        cp, sp = np.cos(phi), np.sin(phi)
        M[f, 0] = area[f] * (w1 * cp * cp + w2 * sp * sp)
        M[f, 1] = area[f] * (w1 - w2) * cp * sp
        M[f, 2] = area[f] * (w1 * sp * sp + w2 * cp * cp)
        ct, st = np.cos(turn), np.sin(turn)
        R[f, 0, 0], R[f, 0, 1], R[f, 1, 0], R[f, 1, 1] = ct, -st, st, ct


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _apply(F, D, M, x, out):
    """out = H x, H the proxy's Hessian (matrix-free: one pass over the faces)."""
    out[:] = 0.0
    for f in range(F.shape[0]):
        for j in range(2):
            gu = D[f, j, 0] * x[F[f, 0], 0] + D[f, j, 1] * x[F[f, 1], 0] + D[f, j, 2] * x[F[f, 2], 0]
            gv = D[f, j, 0] * x[F[f, 0], 1] + D[f, j, 1] * x[F[f, 1], 1] + D[f, j, 2] * x[F[f, 2], 1]
            su = M[f, 0] * gu + M[f, 1] * gv
            sv = M[f, 1] * gu + M[f, 2] * gv
            for k in range(3):
                out[F[f, k], 0] += D[f, j, k] * su
                out[F[f, k], 1] += D[f, j, k] * sv


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _rhs(F, D, M, R, out):
    """out = the proxy's linear term ``Dᵀ (A Wᵀ W R)``."""
    for f in range(F.shape[0]):
        for j in range(2):
            su = M[f, 0] * R[f, 0, j] + M[f, 1] * R[f, 1, j]
            sv = M[f, 1] * R[f, 0, j] + M[f, 2] * R[f, 1, j]
            for k in range(3):
                out[F[f, k], 0] += D[f, j, k] * su
                out[F[f, k], 1] += D[f, j, k] * sv


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _diagonal(F, D, M, out):
    """out = the diagonal of H (the preconditioner)."""
    for f in range(F.shape[0]):
        for j in range(2):
            for k in range(3):
                out[F[f, k], 0] += D[f, j, k] ** 2 * M[f, 0]
                out[F[f, k], 1] += D[f, j, k] ** 2 * M[f, 2]


def _cg(F, D, M, b, diag, x0, iterations):
    """Jacobi-preconditioned conjugate gradients on ``H x = b`` from ``x0``, at most ``iterations``,
    until ``r.z`` falls to :data:`CG_TOLERANCE` of its first value. H is singular only in
    translation, which ``b`` has no part of."""
    inv = np.where(diag > 0, 1 / np.where(diag > 0, diag, 1), 0.0)
    x = x0.copy()
    Hp = np.empty_like(x)
    _apply(F, D, M, x, Hp)
    r = b - Hp
    z = inv * r
    p = z.copy()
    rz = float(np.vdot(r, z))
    stop = CG_TOLERANCE * max(rz, 1e-300)
    for _ in range(iterations):
        if rz <= stop:
            break
        _apply(F, D, M, p, Hp)
        curvature = float(np.vdot(p, Hp))
        if not curvature > 0:  # converged to rounding (an isometry's residual is rounding alone)
            break
        alpha = rz / curvature
        x += alpha * p
        r -= alpha * Hp
        z = inv * r
        rz_next = float(np.vdot(r, z))
        p = z + (rz_next / rz) * p
        rz = rz_next
    return x


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _flip_free_step(F, x, d):  # pragma: no cover - numba
    """The largest ``t`` in (0, inf] for which no face ``F`` (q, 3) of the map ``x`` (p, 2)
    moved along ``d`` (p, 2) by ``t`` flips: the smallest positive root of the quadratic
    signed areas (Smith and Schaefer 2015)."""
    best = np.inf
    for f in range(F.shape[0]):
        a, b, c = F[f, 0], F[f, 1], F[f, 2]
        e1x, e1y, e2x, e2y = x[b, 0] - x[a, 0], x[b, 1] - x[a, 1], x[c, 0] - x[a, 0], x[c, 1] - x[a, 1]
        d1x, d1y, d2x, d2y = d[b, 0] - d[a, 0], d[b, 1] - d[a, 1], d[c, 0] - d[a, 0], d[c, 1] - d[a, 1]
        a2 = d1x * d2y - d1y * d2x
        a1 = (e1x * d2y - e1y * d2x) + (d1x * e2y - d1y * e2x)
        a0 = e1x * e2y - e1y * e2x
        if abs(a2) > 1e-300:
            disc = a1 * a1 - 4 * a2 * a0
            if disc >= 0:
                sq = np.sqrt(disc)
                for t in ((-a1 - sq) / (2 * a2), (-a1 + sq) / (2 * a2)):
                    if t > 0:
                        best = min(best, t)
        elif a1 < 0:  # a0 + a1 t with a0 > 0 crosses zero at -a0 / a1
            best = min(best, -a0 / a1)
    return best
