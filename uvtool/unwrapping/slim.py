"""SLIM iterations (Rabinovich et al. 2017) on the symmetric Dirichlet energy
for charts of more than :data:`LARGE_FACES` faces, linear in the chart.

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

__all__ = ["slim", "slim_step", "cg_budget", "LARGE_FACES", "STEPS", "CG_TOLERANCE", "CG_WORK"]

LARGE_FACES = 1000  # charts with more faces take this SLIM; smaller ones libigl's (cheap there)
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
    D, area = _gradients(V, F)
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
    t = min(1.0, STEP_SAFETY * _flip_free_step(x[F], step[F]))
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


def _gradients(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(q, 2, 3) coefficients of the x and y gradient of a linear function on each
    face (in a frame with x along its first edge) on its three corner values, and
    (q,) face areas."""
    p0, p1, p2 = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    e1, e2 = p1 - p0, p2 - p0
    a = np.linalg.norm(e1, axis=1)
    bx = np.einsum("ij,ij->i", e2, e1) / a
    by = np.linalg.norm(np.cross(e1, e2), axis=1) / a
    D = np.zeros((len(F), 2, 3))
    D[:, 0, 0], D[:, 0, 1] = -1 / a, 1 / a
    D[:, 1, 0], D[:, 1, 1], D[:, 1, 2] = (bx - a) / (a * by), -bx / (a * by), 1 / by
    return D, 0.5 * a * by


def _jacobians(D: np.ndarray, F: np.ndarray, x: np.ndarray) -> np.ndarray:
    """(q, 2, 2): rows u and v, columns their x and y derivatives."""
    return np.einsum("fjk,fkc->fcj", D, x[F])


def _best_scale(x: np.ndarray, J: np.ndarray, area: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``x`` and ``J`` scaled by the ``c`` minimising the energy ``Σ A (c² ‖J‖² + c⁻² ‖J⁻¹‖²)``:
    ``c⁴ = Σ A ‖J⁻¹‖² / Σ A ‖J‖²``. The map's overall size is its slowest mode, which a few
    gradient steps barely move; a start mapped on the smoothed surface is smaller than the
    rough one it stands for."""
    det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    frob = np.einsum("fij,fij->f", J, J)
    c = (np.sum(area * frob / det**2) / np.sum(area * frob)) ** 0.25
    if not (np.isfinite(c) and c > 0):  # a collapsed face: left to the energy test, which refuses it
        return x, J
    return x * c, J * c


def _energy(J: np.ndarray, area: np.ndarray) -> float:
    """Symmetric Dirichlet energy ``Σ A (‖J‖² + ‖J⁻¹‖²)``; infinite if a face flipped or collapsed."""
    det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    if not (det > 0).all():
        return np.inf
    frob = np.einsum("fij,fij->f", J, J)
    return float(np.sum(area * frob * (1 + 1 / det**2)))


def _proxy(J: np.ndarray, area: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(q, 3) ``A Wᵀ W`` as (xx, xy, yy), and (q, 2, 2) the target rotations ``R``."""
    M = np.empty((len(J), 3))
    R = np.empty((len(J), 2, 2))
    _proxy_faces(J, area, M, R)
    return M, R


@numba.njit(cache=True, nogil=True)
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


@numba.njit(cache=True, nogil=True)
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


@numba.njit(cache=True, nogil=True)
def _rhs(F, D, M, R, out):
    """out = the proxy's linear term ``Dᵀ (A Wᵀ W R)``."""
    for f in range(F.shape[0]):
        for j in range(2):
            su = M[f, 0] * R[f, 0, j] + M[f, 1] * R[f, 1, j]
            sv = M[f, 1] * R[f, 0, j] + M[f, 2] * R[f, 1, j]
            for k in range(3):
                out[F[f, k], 0] += D[f, j, k] * su
                out[F[f, k], 1] += D[f, j, k] * sv


@numba.njit(cache=True, nogil=True)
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


def _flip_free_step(T: np.ndarray, d: np.ndarray) -> float:
    """The largest ``t`` in (0, inf] for which no face of the triangles ``T`` (q, 3, 2)
    moved along ``d`` (q, 3, 2) by ``t`` flips: the smallest positive root of the
    quadratic signed areas (Smith and Schaefer 2015)."""
    e1, e2 = T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]
    d1, d2 = d[:, 1] - d[:, 0], d[:, 2] - d[:, 0]

    def cross(a, b):
        return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]

    a2 = cross(d1, d2)
    a1 = cross(e1, d2) + cross(d1, e2)
    a0 = cross(e1, e2)
    roots = np.full(len(T), np.inf)
    quad = np.abs(a2) > 1e-300
    disc = a1**2 - 4 * a2 * a0
    ok = quad & (disc >= 0)
    sq = np.sqrt(np.where(ok, disc, 0))
    for sign in (-1.0, 1.0):
        t = np.where(ok, (-a1 + sign * sq) / np.where(quad, 2 * a2, 1), np.inf)
        roots = np.minimum(roots, np.where(t > 0, t, np.inf))
    lin = ~quad & (a1 < 0)  # a0 + a1 t with a0 > 0 crosses zero at -a0 / a1
    roots[lin] = np.minimum(roots[lin], -a0[lin] / a1[lin])
    return float(roots.min()) if len(roots) else np.inf
