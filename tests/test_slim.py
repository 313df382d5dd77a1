"""Our SLIM for large charts (uvtool.unwrapping.slim) on charts with known answers."""

import numpy as np

from uvtool.unwrapping import slim


def grid(n=12):
    """A flat n x n grid of unit squares in the z = 0 plane: (p, 3) positions, (q, 3) faces."""
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    V = np.stack([i.ravel(), j.ravel(), np.zeros(i.size)], axis=1).astype(float)
    idx = lambda a, b: a * (n + 1) + b  # noqa: E731
    F = []
    for a in range(n):
        for b in range(n):
            F += [[idx(a, b), idx(a + 1, b), idx(a + 1, b + 1)], [idx(a, b), idx(a + 1, b + 1), idx(a, b + 1)]]
    return V, np.array(F)


def energy(V, F, UV):
    D, area = slim._gradients(V, F)
    return slim._energy(slim._jacobians(D, F, UV), area), float(area.sum())


def test_an_isometry_is_kept():
    V, F = grid()
    UV = V[:, :2] @ np.array([[0.6, 0.8], [-0.8, 0.6]])  # rotated: still an isometry
    out = slim.slim_step(V, F, UV)
    e, area = energy(V, F, out)
    assert abs(e - 4 * area) < 1e-9 * area  # s1 = s2 = 1: E = 4 per unit area
    assert np.allclose(out, UV, atol=1e-9)


def test_the_best_scale_of_a_shrunk_map_is_found():
    # J = 0.5 I everywhere: E(c) = A (2 (c/2)^2 + 2 (2/c)^2) is least at c = 2, where it is 4 A.
    V, F = grid()
    out = slim.slim_step(V, F, 0.5 * V[:, :2])
    e, area = energy(V, F, out)
    assert abs(e - 4 * area) < 1e-6 * area


def test_a_distorted_map_relaxes_without_flips():
    V, F = grid()
    rng = np.random.default_rng(0)
    inner = (V[:, 0] > 0) & (V[:, 0] < 12) & (V[:, 1] > 0) & (V[:, 1] < 12)
    UV = V[:, :2].copy()
    UV[inner] += rng.uniform(-0.2, 0.2, (int(inner.sum()), 2))  # every face stays counter-clockwise
    UV[:, 0] *= 1.5  # and the whole map stretched along u
    before, area = energy(V, F, UV)
    out = slim.slim(V, F, UV, steps=3)
    after, _ = energy(V, F, out)
    assert np.isfinite(after) and after < before  # finite: no face flipped or collapsed
    assert after - 4 * area < 0.25 * (before - 4 * area)  # most of the excess over an isometry is gone


def test_proxy_weights_and_rotations_match_an_svd():
    rng = np.random.default_rng(1)
    J = rng.normal(size=(500, 2, 2))
    J[np.linalg.det(J) < 0] = J[np.linalg.det(J) < 0][:, ::-1]  # swapping rows makes det > 0
    area = rng.random(500)
    M, R = slim._proxy(J, area)
    U, s, Vt = np.linalg.svd(J)
    full = np.einsum("fik,fk,fjk->fij", U, (s + 1) * (s**2 + 1) / s**3, U) * area[:, None, None]
    want = np.stack([full[:, 0, 0], full[:, 0, 1], full[:, 1, 1]], axis=1)
    assert np.max(np.abs(M - want) / np.abs(want).max(axis=1)[:, None]) < 1e-10  # relative to each face's size
    assert np.allclose(R, U @ Vt, atol=1e-12)


def test_flip_free_step_is_the_first_zero_of_the_area():
    F = np.array([[0, 1, 2]])
    x = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    d = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, -2.0]])  # the apex reaches the base at t = 0.5
    assert abs(slim._flip_free_step(F, x, d) - 0.5) < 1e-12
    d = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]])  # sliding parallel to the base never flips
    assert slim._flip_free_step(F, x, d) == np.inf
    # Both far corners moving: twice the area is (1 - t)(1 - 2t), first zero at t = 0.5.
    d = np.array([[0.0, 0.0], [-1.0, 0.0], [0.0, -2.0]])
    assert abs(slim._flip_free_step(F, x, d) - 0.5) < 1e-12


def test_the_global_step_reaches_the_exact_minimiser_of_the_proxy():
    """On a map distorted at the scale of the whole chart (a quarter of the grid squeezed
    along u), the conjugate gradients stop within 1% of the step to the proxy's exact minimiser
    (solved densely here, vertex 0 held: the proxy does not see translations)."""
    V, F = grid(16)
    UV = V[:, :2].copy()
    UV[:, 0] = np.where(UV[:, 0] < 8, 0.5 * UV[:, 0], UV[:, 0] - 4)  # piecewise: squeezed on one side
    D, area = slim._gradients(V, F)
    J = slim._jacobians(D, F, UV)
    M, R = slim._proxy(J, area)
    rhs = np.zeros_like(UV)
    slim._rhs(F, D, M, R, rhs)
    diag = np.zeros_like(UV)
    slim._diagonal(F, D, M, diag)
    p = len(UV)
    H = np.zeros((2 * p, 2 * p))  # column k: H applied to the k-th unit vector (u of vertex k // 2 ...)
    for k in range(2 * p):
        e, out = np.zeros((p, 2)), np.zeros((p, 2))
        e[k // 2, k % 2] = 1.0
        slim._apply(F, D, M, e, out)
        H[:, k] = out.ravel()
    exact = UV.ravel().copy()
    exact[2:] = np.linalg.solve(H[2:, 2:], rhs.ravel()[2:] - H[2:, :2] @ UV[0])
    step = exact.reshape(p, 2) - UV
    iterative = slim._cg(F, D, M, rhs, diag, UV, slim.cg_budget(len(F))) - UV
    # equal up to a translation (the CG does not hold vertex 0)
    drift = (iterative - step).mean(axis=0)
    assert np.linalg.norm(iterative - drift - step) < 0.01 * np.linalg.norm(step)


def _distorted(n, seed=0):
    V, F = grid(n)
    rng = np.random.default_rng(seed)
    inner = (V[:, 0] > 0) & (V[:, 0] < n) & (V[:, 1] > 0) & (V[:, 1] < n)
    UV = V[:, :2].copy()
    UV[inner] += rng.uniform(-0.2, 0.2, (int(inner.sum()), 2))  # every face stays counter-clockwise
    UV[:, 0] *= 1.5
    return V, F, UV


def test_the_dense_step_is_the_exactly_solved_iteration(monkeypatch):
    """dense_slim is slim_step with its conjugate gradients run to convergence (the same
    proxy, line search and scale), on a distorted 6 x 6 grid; an isometry stays."""
    V, F, UV = _distorted(6)
    dense = slim.dense_slim(V, F, UV)
    monkeypatch.setattr(slim, "CG_TOLERANCE", 1e-28)
    iterative = slim.slim_step(V, F, UV, cg_iterations=10_000)
    drift = (iterative - dense).mean(axis=0)  # the CG does not hold vertex 0: a translation apart at most
    assert np.abs(iterative - drift - dense).max() < 1e-8
    assert energy(V, F, dense)[0] < energy(V, F, UV)[0]
    turned = V[:, :2] @ np.array([[0.6, 0.8], [-0.8, 0.6]])
    np.testing.assert_allclose(slim.dense_slim(V, F, turned), turned, atol=1e-9)


def test_the_dense_step_is_as_good_as_libigls_on_small_charts():
    """On distorted small grids and harmonic maps of caps, one dense iteration lowers the L2
    stretch about as much as one of libigl's (the mean no more than 1e-4 above; here it is
    2e-4 below), never flipping a face."""
    import igl
    import trimesh

    from uvtool.geometry import double_areas
    from uvtool.metrics.distortion import chart_l2

    charts = [_distorted(n, seed) for n, seed in ((3, 1), (4, 2), (5, 3), (7, 4))]
    s = trimesh.creation.icosphere(2)
    V, F = np.asarray(s.vertices), np.asarray(s.faces, dtype=np.int64)
    for z in (0.6, 0.4, 0.2):
        keep = V[F].mean(axis=1)[:, 2] > z
        used = np.unique(F[keep])
        local = np.full(len(V), -1)
        local[used] = np.arange(len(used))
        Vc, Fc = V[used], local[F[keep]]
        bnd = igl.boundary_loop(Fc)
        UV = igl.harmonic(Vc, Fc, bnd, igl.map_vertices_to_circle(Vc, bnd), 1)[:, :2]
        charts.append((Vc, Fc, UV))
    ours, theirs = [], []
    for V, F, UV in charts:
        assert len(V) <= slim.DENSE_VERTICES
        out = slim.dense_slim(V, F, UV)
        assert (double_areas(out, F) > 0).all()
        data = igl.slim_precompute(V, F.astype(np.int32), UV, igl.MappingEnergyType.SYMMETRIC_DIRICHLET,
                                   np.zeros(0, dtype=np.int32), np.zeros((0, 2)), 0.0)
        ours.append(chart_l2(V, F, out))
        theirs.append(chart_l2(V, F, np.asarray(igl.slim_solve(data, 1))[:, :2]))
        assert ours[-1] < chart_l2(V, F, UV)
    assert np.mean(ours) < np.mean(theirs) + 1e-4


def test_a_collapsed_face_is_refused_not_raised():
    """A face of no area (two corners on one vertex) makes the proxy singular: the dense step
    leaves the chart to libigl (None) and the large-chart step keeps the start, as the numpy
    version did, rather than raising ZeroDivisionError from the compiled kernels."""
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [2, 0, 0]])
    F = np.array([[0, 1, 2], [1, 3, 2], [1, 4, 4]])
    UV = V[:, :2].copy()
    assert slim.dense_slim(V, F, UV) is None
    np.testing.assert_array_equal(slim.slim_step(V, F, UV), UV)
