"""The dense LSCM of tiny charts and the reduced (Galerkin) LSCM of large ones against libigl's exact solve."""

import igl
import numpy as np
import pytest
import scipy.sparse as sp
import trimesh

from uvtool.unwrapping import lscm as L
from uvtool.unwrapping.param import Chart, candidates, chart_stretch
from uvtool.geometry import double_areas, face_areas


def _grid(k: int):
    x, y = np.meshgrid(np.linspace(0, 1, k + 1), np.linspace(0, 2, k + 1))
    V = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    i = np.arange(k)[:, None] * (k + 1) + np.arange(k)[None, :]
    a, b, c, d = i.ravel(), i.ravel() + 1, i.ravel() + k + 1, i.ravel() + k + 2
    return V, np.concatenate([np.column_stack([a, b, d]), np.column_stack([a, d, c])])


def _cap(cos_limit: float, subdivisions: int = 7):
    s = trimesh.creation.icosphere(subdivisions=subdivisions)
    V, F = np.asarray(s.vertices), np.asarray(s.faces, dtype=np.int64)
    keep = V[F].mean(axis=1)[:, 2] / np.linalg.norm(V[F].mean(axis=1), axis=1) > cos_limit
    used = np.unique(F[keep])
    local = np.full(len(V), -1)
    local[used] = np.arange(len(used))
    return V[used], local[F[keep]]


def _pins(V, F, P):
    loop = np.asarray(igl.boundary_loop(F), dtype=np.int64)
    pins = np.array([loop[np.argmin(P[loop, 0])], loop[np.argmax(P[loop, 0])]])
    return pins, P[pins], loop


def test_a_plane_is_reproduced_exactly():
    """The coarse space holds every affine map of the projection, so a flat
    chart (where LSCM is the identity up to the pins' similarity) comes out
    exact: stretch 1 and the pinned similarity of the positions."""
    V, F = _grid(120)  # 28,800 faces: above REDUCED_FACES
    assert len(F) > L.REDUCED_FACES
    P = V[:, :2]
    pins, pinned, loop = _pins(V, F, P)
    pinned = pinned * 3.0 + [5.0, -1.0]  # a similarity: scale 3, then a shift
    UV = L.reduced_lscm(V, F, pins, pinned, P, loop)
    assert UV is not None
    np.testing.assert_allclose(UV, P * 3.0 + [5.0, -1.0], atol=1e-9)
    assert chart_stretch(V, F, UV) == pytest.approx(1.0, abs=1e-12)


def test_a_spherical_cap_matches_the_exact_solve():
    V, F = _cap(0.8)  # about 33k faces, 37 degrees around the pole
    P = V[:, :2]
    pins, pinned, loop = _pins(V, F, P)
    UV = L.reduced_lscm(V, F, pins, pinned, P, loop)
    exact = igl.lscm(V, F, pins, pinned)[0][:, :2]
    assert UV is not None and (double_areas(UV, F) > 0).all()
    assert chart_stretch(V, F, UV) == pytest.approx(chart_stretch(V, F, exact), abs=2e-3)
    np.testing.assert_array_equal(UV[pins], pinned)


def test_a_chart_that_folds_over_its_projection_is_solved_exactly():
    """Past 90 degrees from the pole the projection folds: the reduced map
    would flip faces, so ``lscm`` falls back to libigl's solve."""
    V, F = _cap(-0.3, subdivisions=6)  # 107 degrees around the pole, ~46k faces
    P = V[:, :2]
    pins, pinned, loop = _pins(V, F, P)
    assert L.reduced_lscm(V, F, pins, pinned, P, loop) is None
    UV = L.lscm(V, F, pins, pinned, P, loop)
    np.testing.assert_allclose(UV, igl.lscm(V, F, pins, pinned)[0][:, :2])


def _small_charts():
    """Caps of a few faces to the most the dense solve takes, even and uneven, on a
    sphere, a noisy sphere and a torus."""
    rng = np.random.default_rng(7)
    for cos_limit in (0.97, 0.9, 0.8, 0.6):
        V, F = _cap(cos_limit, subdivisions=3)
        yield V, F
        yield V * (1 + 0.05 * rng.standard_normal((len(V), 1))), F
    t = trimesh.creation.torus(1.0, 0.3, major_sections=12, minor_sections=8)
    V, F = np.asarray(t.vertices), np.asarray(t.faces, dtype=np.int64)
    keep = np.flatnonzero(V[F].mean(axis=1)[:, 0] > 0.9)  # a patch of the outer side
    used = np.unique(F[keep])
    local = np.full(len(V), -1)
    local[used] = np.arange(len(used))
    yield V[used], local[F[keep]]


def test_the_dense_solve_of_tiny_charts_is_libigls():
    """Up to DENSE_VERTICES vertices ``lscm`` solves densely: libigl's minimiser to rounding,
    the pins exactly where they were put, and the pins those an SVD of the boundary picks."""
    sizes = []
    for V, F in _small_charts():
        chart = Chart(V, F, np.array([0.0, 0.0, 1.0]), face_areas(V, F))
        P, loop = chart.projection, chart.loop
        pins = L.principal_pins(P, loop)
        d = P[loop] - P[loop].mean(axis=0)
        t = d @ np.linalg.svd(d, full_matrices=False)[2][0]
        assert sorted(pins) == sorted([loop[np.argmin(t)], loop[np.argmax(t)]])
        exact = igl.lscm(V, F, pins, P[pins])[0][:, :2]
        UV = L._dense_lscm(V, F, pins, P[pins])
        assert UV is not None
        np.testing.assert_allclose(UV, exact, rtol=0, atol=1e-10 * np.abs(exact).max())
        np.testing.assert_array_equal(UV[pins], P[pins])
        sizes.append(len(V))
        if len(V) <= L.DENSE_VERTICES:
            np.testing.assert_array_equal(L.lscm(V, F, pins, P[pins], P, loop), UV)
    assert min(sizes) < 20 and max(sizes) > L.DENSE_VERTICES  # both sides of the switch were tried


def test_the_dense_solve_leaves_what_it_cannot_take_to_libigl():
    """A face repeating a vertex gives None (:func:`_energy` assembles those from libigl's matrices)."""
    V, F = _cap(0.9, subdivisions=3)
    loop = igl.boundary_loop(F)
    pins = np.array([loop[0], loop[len(loop) // 2]])
    assert L._dense_lscm(V, F, pins, V[pins, :2]) is not None
    assert L._dense_lscm(V, np.vstack([F, [[F[0, 0], F[0, 0], F[0, 1]]]]), pins, V[pins, :2]) is None


def test_principal_pins_by_hand():
    """A hexagon 4 long and 1 wide: the pins are its two tips, whichever way it lies."""
    P = np.array([[0.0, 0.5], [1, 0], [3, 0], [4, 0.5], [3, 1], [1, 1]])
    loop = np.arange(6)
    assert sorted(L.principal_pins(P, loop)) == [0, 3]
    assert sorted(L.principal_pins(P[:, ::-1].copy(), loop)) == [0, 3]  # along y
    turned = P @ np.array([[np.cos(1.0), np.sin(1.0)], [-np.sin(1.0), np.cos(1.0)]])
    assert sorted(L.principal_pins(turned, loop)) == [0, 3]
    assert sorted(L.principal_pins(P, loop[::-1].copy())) == [0, 3]


def test_candidates_compute_each_check_once():
    V, F = _cap(0.95, subdivisions=5)
    chart = Chart(V, F, np.array([0.0, 0.0, 1.0]), face_areas(V, F))
    (c,) = candidates(chart, ["lscm"])
    assert c.flip_free and c.overlap_free
    assert c.stretch == chart_stretch(V, F, c.UV)
    assert c.double_areas is c.double_areas  # cached, not recomputed


def test_chart_stretch_by_hand():
    """u = 2x, v = y: singular values 1/2 and 1 of UV -> surface, normalised
    by sqrt(area ratio 2) to 1/sqrt(2) and sqrt(2): L2 = sqrt((1/2 + 2) / 2)."""
    V, F = _grid(6)
    assert chart_stretch(V, F, V[:, :2] * [2.0, 1.0]) == pytest.approx(np.sqrt(1.25), rel=1e-12)


def test_a_chart_with_a_hole_matches_the_exact_solve():
    """The area term covers every boundary loop, as libigl's does."""
    V, F = _cap(0.8)
    c = V[F].mean(axis=1)
    keep = np.hypot(c[:, 0] - 0.15, c[:, 1]) > 0.12  # a hole off the pole
    used = np.unique(F[keep])
    local = np.full(len(V), -1)
    local[used] = np.arange(len(used))
    V, F = V[used], local[F[keep]]
    assert len(F) > L.REDUCED_FACES
    P = V[:, :2]
    pins, pinned, loop = _pins(V, F, P)
    UV = L.reduced_lscm(V, F, pins, pinned, P, loop)
    exact = igl.lscm(V, F, pins, pinned)[0][:, :2]
    assert UV is not None
    assert chart_stretch(V, F, UV) == pytest.approx(chart_stretch(V, F, exact), abs=2e-3)


def _libigl_energy(V, F):
    """The reduced solve's energy as scipy assembles it from libigl's matrices."""
    Q = -sp.block_diag([igl.cotmatrix(V, F)] * 2) - 2.0 * igl.vector_area_matrix(F)
    return ((Q + Q.T) / 2).tocsr()


def _assert_same(ours, theirs):
    for k in ("indptr", "indices", "data"):
        np.testing.assert_array_equal(getattr(ours, k), getattr(theirs, k))


@pytest.mark.parametrize("cos_limit", [0.9, 0.0, -0.6])
def test_energy_matrices_are_libigls(cos_limit):
    """The energy in one pass is what scipy makes of libigl's cotangent and vector area
    matrices, and the doubled blend from its own arrays scipy's block_diag, entry for entry
    (so the layouts keep their bits): on uneven triangles, faces out of order, and right
    angles and collinear faces (zero and infinite cotangents)."""
    V, F = _cap(cos_limit, subdivisions=4)
    F = F[np.random.default_rng(2).permutation(len(F))]
    uneven = V * (1 + 0.05 * np.random.default_rng(1).standard_normal((len(V), 1)))
    for W in (V, uneven, np.round(V * 8) / 8):
        _assert_same(L._energy(W, F), _libigl_energy(W, F))
    lap = -igl.cotmatrix(V, F)
    _assert_same(L._twice(lap), sp.block_diag([lap, lap], format="csr"))


def test_energy_with_degenerate_faces_is_libigls():
    """A collinear (zero-area) face gives libigl's infinite cotangents; a face repeating a
    vertex goes to libigl itself."""
    V = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [1, 1, 0], [1, -1, 0]])
    F = np.array([[0, 1, 3], [1, 2, 3], [0, 2, 1], [0, 4, 2]])
    _assert_same(L._energy(V, F), _libigl_energy(V, F))
    F = np.array([[0, 1, 3], [1, 1, 3], [0, 1, 4]])  # (the area part's boundary is ours: 1 -> 1 has itself back)
    Q, lap = L._energy(V, F), (-igl.cotmatrix(V, F)).tocsr()
    lap.eliminate_zeros()  # as scipy's sums leave Q
    for block in (Q[:5, :5], Q[5:, 5:]):
        _assert_same(block.tocsr(), lap)


def test_energy_of_a_shuffled_fan_is_libigls():
    """A hub vertex's column is longer than csr.SHORT_ROW, so it takes the merge sort; faces
    listed out of order make its entries arrive unsorted (the insertion sort's worst case)."""
    k = 300
    angle = np.linspace(0, 2 * np.pi, k, endpoint=False)
    V = np.vstack([[0.0, 0.0, 0.2], np.column_stack([np.cos(angle), np.sin(angle), np.zeros(k)])])
    F = np.array([[0, 1 + i, 1 + (i + 1) % k] for i in range(k - 1)])[np.random.default_rng(0).permutation(k - 1)]
    _assert_same(L._energy(V, F), _libigl_energy(V, F))


def test_held_rows_are_the_identity_in_the_system():
    """The smoothing system: held variables' rows and columns replaced by the identity's,
    as scipy's diagonal products give it."""
    V, F = _cap(0.0, subdivisions=3)
    Q = L._energy(V, F)
    held = np.zeros(Q.shape[0], dtype=bool)
    held[[0, 5, len(V), len(V) + 5]] = True
    keep = sp.diags((~held).astype(np.float64))
    theirs = (keep @ Q @ keep + sp.diags(held.astype(np.float64))).tocsr()
    ours = sp.csr_matrix(L._held_rows(Q.indptr, Q.indices, Q.data, held), shape=Q.shape)
    for k in ("indptr", "indices", "data"):
        np.testing.assert_array_equal(getattr(ours, k), getattr(theirs, k))
    x = np.arange(Q.shape[0], dtype=np.float64)
    np.testing.assert_array_equal((ours @ x)[held], x[held])


def _numpy_chart_ok_areas(double, area_3d, min_area):
    """chart_ok's area tests as numpy steps (what the one-call kernel must decide alike)."""
    a = double / 2
    real = area_3d > 0
    if (a[real] <= 0).any():
        return False
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_ratio = a[real].sum() / area_3d[real].sum()
        if (a[real] < area_3d[real] * mean_ratio / 1e4).any():
            return False
        return not (a[real] / mean_ratio < min_area).any()


def test_candidate_areas_and_checks_are_the_numpy_ones():
    """The candidate's signed areas, their sum's sign and the chart_ok area tests, each in one
    numba call, are the numpy expressions' bits and decisions: on random charts with
    collapsed, flipped, tiny and 3D-degenerate faces (NaN and zero 3D areas) and sizes
    beyond numpy's 128-value summation blocks."""
    from uvtool.unwrapping import chart_checks, param

    rng = np.random.default_rng(9)
    decisions = set()
    for trial in range(3000):
        q = int(rng.integers(1, 400))
        UV = rng.random((q + 2, 2)) * rng.choice([1e-6, 1.0, 1e6])
        F = np.column_stack([np.arange(q), np.arange(q) + 1, np.arange(q) + 2])
        collapsed = rng.random(q) < 0.05
        F[collapsed, 2] = F[collapsed, 1]
        areas, total, finite, positive, negative = param._signed_double_areas(UV, F)
        np.testing.assert_array_equal(areas, double_areas(UV, F))
        assert total == areas.sum() and finite
        assert positive == (areas > 0).all() and negative == (areas < 0).all()
        mirrored = UV * [-1.0, 1.0]
        assert param._signed_double_areas(mirrored, F)[3] == (double_areas(mirrored, F) > 0).all() == negative
        area_3d = rng.random(q) * rng.choice([0.0, 1.0], size=q, p=[0.1, 0.9])
        area_3d[rng.random(q) < 0.02] = np.nan
        for min_area in (0.0, 1e-3):
            ok = chart_checks._areas_ok(areas, area_3d, min_area, chart_checks.MAX_COMPRESSION)
            assert ok == _numpy_chart_ok_areas(areas, area_3d, min_area), trial
            decisions.add(ok)
    assert decisions == {True, False}
    UV[0, 0] = np.nan
    assert not param._signed_double_areas(UV, F)[2]
    assert chart_checks._areas_ok(np.ones(3), np.zeros(3), 0.0, chart_checks.MAX_COMPRESSION)  # no face with 3D area: no test fails


def test_the_in_cone_projection_is_frames():
    """planar_chart (one numba call) is the projection on frame()'s axes, bit for bit: random
    and axis-aligned normals (ties between coordinates), a zero normal, strided positions."""
    from uvtool.projection.frames import frame
    from uvtool.unwrapping.param import planar_chart

    rng = np.random.default_rng(12)
    normals = [rng.normal(size=3) for _ in range(300)] + [np.array(v, float) for v in
                                                           ([0, 0, 1], [0, -1, 0], [1, 1, 0], [1, 1, 1], [0, 0, 0])]
    for n in normals:
        n = n / (np.linalg.norm(n) or 1.0)
        for p in (1, 2, 3, int(rng.integers(4, 300))):  # one row: numpy sums it without BLAS
            V = rng.normal(size=(p, 6))[:, ::2] * rng.choice([1e-3, 1.0, 1e3])  # not contiguous
            e1, e2 = frame(n)
            np.testing.assert_array_equal(planar_chart(V, n), np.column_stack([V @ e1, V @ e2]))
