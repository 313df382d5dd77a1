"""Metrics with hand-computed answers, exact overlaps, texels, and agreement with a
direct computation on the corpus meshes that carry UVs."""

import math

import numpy as np
import pytest
import trimesh

from uvtool import Mesh, UVSet
from uvtool.projection import methods as proj
from uvtool.io import read_mesh
from uvtool.metrics import analyze, weighted_quantile
from uvtool.metrics.overlap import find_overlaps, triangle_overlap_area

from conftest import corpus_file, grid


def mesh_with_uv(V, F, UV):
    return Mesh(V, F, (UVSet(UV, F),))


def test_identity_map_of_a_flat_mesh_is_ideal():
    V, F = grid()
    r = analyze(mesh_with_uv(V, F, V[:, :2] * 0.5 + 0.25), resolution=64).report  # scale does not matter
    d = r["distortion"]
    assert d["stretch_l2"] == pytest.approx(1, abs=1e-12) and d["stretch_linf"] == pytest.approx(1, abs=1e-12)
    for k in ("mean", "max", "p50", "p90", "p99"):
        assert d["conformal"][k] == pytest.approx(1, abs=1e-12)
    assert d["area"]["log_mean_abs"] == pytest.approx(0, abs=1e-12)
    assert d["symmetric_dirichlet"]["mean"] == pytest.approx(4, abs=1e-12)
    assert d["isometric"]["max"] == pytest.approx(1, abs=1e-12)
    inj = r["injectivity"]
    assert (inj["flipped_faces"], inj["overlapping_face_pairs"], inj["zero_area_uv_faces"]) == (0, 0, 0)
    assert inj["bijective"] is True and r["charts"]["count"] == 1


def test_uv_scaled_by_two_one():
    V, F = grid()
    r = analyze(mesh_with_uv(V, F, V[:, :2] * [2.0, 1.0]), resolution=64).report["distortion"]
    assert r["stretch_l2"] == pytest.approx(math.sqrt(5 / 4), rel=1e-12)
    assert r["stretch_linf"] == pytest.approx(math.sqrt(2), rel=1e-12)
    assert r["conformal"]["mean"] == pytest.approx(2, rel=1e-12)
    assert r["conformal"]["p99"] == pytest.approx(2, rel=1e-12)
    assert r["area"]["log_mean_abs"] == pytest.approx(0, abs=1e-12)
    # s = (sqrt 2, 1/sqrt 2): symmetric Dirichlet 2 + 1/2 + 1/2 + 2 = 5, isometric max(sqrt 2, sqrt 2).
    assert r["symmetric_dirichlet"]["mean"] == pytest.approx(5, rel=1e-12)
    assert r["isometric"]["mean"] == pytest.approx(math.sqrt(2), rel=1e-12)


def test_mirrored_chart_has_no_flips():
    V, F = grid()
    r = analyze(mesh_with_uv(V, F, V[:, :2] * [-1.0, 1.0] + [1, 0]), resolution=64).report
    assert r["injectivity"]["flipped_faces"] == 0 and r["injectivity"]["bijective"] is True


def test_fold_inside_a_chart_counts_its_minority_faces():
    V, F = grid(n=10)
    UV = V[:, :2].copy()
    fold = 0.7  # a grid line: columns right of it (3 of 10 -> 60 faces) fold back over the left
    right = UV[:, 0] > fold
    UV[right, 0] = 2 * fold - UV[right, 0]
    a = analyze(mesh_with_uv(V, F, UV), resolution=64)
    r = a.report["injectivity"]
    assert r["flipped_faces"] == 60
    folded = V[F][:, :, 0].mean(axis=1) > fold  # the faces right of the fold line, and only those
    np.testing.assert_array_equal(a.per_face["flipped"], folded)
    assert r["overlap_area_fraction"] > 0 and r["overlapping_face_pairs"] > 0 and r["bijective"] is False


def test_two_overlapping_charts_exact_pairs_and_area():
    # Two 4x4 grids of unit size, the second shifted by exactly two cells: the
    # right half of the first coincides face by face with the left half of the second.
    V1, F1 = grid(4)
    V = np.vstack([V1, V1 + [2.0, 0, 5.0]])  # apart in 3D, overlapping in UV
    F = np.vstack([F1, F1 + len(V1)])
    UV = np.vstack([V1[:, :2], V1[:, :2] + [0.5, 0.0]])
    r = analyze(mesh_with_uv(V, F, UV), resolution=64).report
    assert r["charts"]["count"] == 2
    assert r["injectivity"]["overlapping_face_pairs"] == 16
    # Overlap area 0.5 of total UV area 2.
    assert r["injectivity"]["overlap_area_fraction"] == pytest.approx(0.25, rel=1e-12)


def test_overlap_pairs_match_brute_force_on_random_triangles():
    rng = np.random.default_rng(3)
    T = rng.random((300, 3, 2)) * 0.2 + rng.random((300, 1, 2)) * 0.8
    o = find_overlaps(T, np.ones(300, bool))
    brute_pairs, brute_area = 0, 0.0
    for i in range(300):
        for j in range(i + 1, 300):
            a = triangle_overlap_area(T[i], T[j])
            if a > 1e-12:
                brute_pairs += 1
                brute_area += a
    assert o.pairs == brute_pairs and o.area == pytest.approx(brute_area, rel=1e-12)
    assert brute_pairs > 10
    for stop in (1, 10):  # a yes/no question stops counting early
        assert find_overlaps(T, np.ones(300, bool), stop=stop).pairs == stop
    assert find_overlaps(T, np.ones(300, bool), stop=brute_pairs + 1).pairs == brute_pairs


def test_few_faces_examined_pair_by_pair_agree_with_the_grid(monkeypatch):
    import uvtool.metrics.overlap as overlap

    rng = np.random.default_rng(5)
    for k in (2, 7, overlap.FEW_FACES):
        T = rng.random((k, 3, 2)) * 0.3 + rng.random((k, 1, 2)) * 0.7
        few = find_overlaps(T, np.ones(k, bool))
        monkeypatch.setattr(overlap, "FEW_FACES", 0)
        grid = find_overlaps(T, np.ones(k, bool))
        monkeypatch.undo()
        assert few.pairs == grid.pairs and few.area == pytest.approx(grid.area, rel=1e-12)
        np.testing.assert_array_equal(few.per_face, grid.per_face)
        assert k < 7 or few.pairs > 0


def test_copies_of_one_triangle_count_as_every_pair_of_them(monkeypatch):
    """A layout of many copies of few triangles (every face given the whole texture, parts
    sharing one set of UVs): each distinct triangle is scanned once, standing for its copies,
    and the pairs, per-face counts and area are those of the scan of every copy."""
    import uvtool.metrics.overlap as overlap

    rng = np.random.default_rng(11)
    base = rng.random((40, 3, 2)) * 0.3 + rng.random((40, 1, 2)) * 0.7
    base[5] = base[5][::-1]  # a copy in another corner order is another triangle
    copies = rng.integers(1, 30, 40)
    T = np.repeat(base, copies, axis=0)[rng.permutation(copies.sum())]
    T = np.concatenate([T, base[:1, ::-1]])  # the same triangle as base[0], corners reversed
    valid = np.ones(len(T), bool)
    stacked = find_overlaps(T, valid)
    monkeypatch.setattr(overlap, "CROWDED", 10**12)  # every copy scanned
    plain = find_overlaps(T, valid)
    assert stacked.pairs == plain.pairs > copies.max() ** 2 // 2
    np.testing.assert_array_equal(stacked.per_face, plain.per_face)
    assert stacked.area == pytest.approx(plain.area, rel=1e-12)


def test_past_the_pair_budget_the_count_is_a_lower_bound_and_the_overlapping_faces_exact(monkeypatch):
    """60 distinct triangles stacked near the origin (1,770 pairs), two overlapping ones far
    off and 38 apart from everything: a budget of 100 pairs (one a face) stops the count in
    the stack, and the faces it has not reached still learn that they overlap."""
    import uvtool.metrics.overlap as overlap

    rng = np.random.default_rng(4)
    tri = np.array([[0.0, 0.0], [0.1, 0.0], [0.0, 0.1]])
    stack = tri + 0.05 + 0.01 * rng.random((60, 3, 2))  # all contain (0.07, 0.07)
    pair = np.array([tri, tri + [0.02, 0.02]]) + 0.85
    apart = tri * 0.05 + np.stack([0.3 + 0.4 * (np.arange(38) % 7) / 7, 0.3 + 0.4 * (np.arange(38) // 7) / 7], -1)[:, None]
    T = np.concatenate([stack, pair, apart])
    valid = np.ones(len(T), bool)
    full = find_overlaps(T, valid)
    assert full.complete and full.pairs == 60 * 59 // 2 + 1
    monkeypatch.setattr(overlap, "PAIR_BUDGET", 0)  # the budget is then one pair a face: 100
    capped = find_overlaps(T, valid)
    assert not capped.complete and 100 <= capped.pairs < full.pairs
    np.testing.assert_array_equal(capped.per_face > 0, np.arange(len(T)) < 62)
    assert (capped.per_face <= full.per_face).all() and list(capped.per_face[60:62]) == [1, 1]
    mesh = Mesh(np.column_stack([T.reshape(-1, 2), np.zeros(3 * len(T))]), np.arange(3 * len(T)).reshape(-1, 3),
                (UVSet(T.reshape(-1, 2), np.arange(3 * len(T)).reshape(-1, 3)),))
    inj = analyze(mesh).report["injectivity"]
    assert inj["overlaps_complete"] is False and inj["overlap_area_fraction"] is None and not inj["bijective"]
    monkeypatch.undo()
    inj = analyze(mesh).report["injectivity"]
    assert inj["overlaps_complete"] is True and inj["overlapping_face_pairs"] == full.pairs


def test_a_mesh_whose_faces_all_take_the_whole_texture_is_measured_fast():
    """20,480 faces on one UV triangle: every pair overlaps (209,704,960 of them) and every
    texel the triangle covers is shared by 20,480 charts: counted from the copies, not pair by
    pair or face by face (a scan of each took 44 s)."""
    import time

    s = trimesh.creation.icosphere(subdivisions=5)
    F = np.asarray(s.faces, dtype=np.int64)
    mesh = Mesh(np.asarray(s.vertices), F, (UVSet(np.array([[0, 0], [1, 0], [0, 1.0]]), np.tile([0, 1, 2], (len(F), 1))),))
    t = time.perf_counter()
    report = analyze(mesh).report
    assert time.perf_counter() - t < 20  # generous: the compiles of a first call included
    assert report["injectivity"]["overlapping_face_pairs"] == len(F) * (len(F) - 1) // 2
    assert report["injectivity"]["overlap_area_fraction"] == pytest.approx((len(F) - 1) / 2)
    assert report["texels"]["utilization"] == pytest.approx(0.5, abs=2e-3)


def test_the_chart_map_of_copies_is_that_of_every_face(monkeypatch):
    import uvtool.geometry as geometry
    import uvtool.metrics.texels as texels

    rng = np.random.default_rng(2)
    UV = rng.random((30, 2))
    tri = rng.integers(0, 30, (12, 3))
    FUV = tri[rng.integers(0, 12, 600)]  # 600 faces, 12 distinct triangles
    chart = rng.integers(0, 3, 600)
    chart[FUV[:, 0] == FUV[0, 0]] = 7  # some copies all in one chart, others spread over several
    valid = rng.random(600) < 0.9
    merged = texels.chart_map(UV, FUV, chart, valid, 64)
    monkeypatch.setattr(geometry, "STACKED_LAYERS", np.inf)
    np.testing.assert_array_equal(merged, texels.chart_map(UV, FUV, chart, valid, 64))
    assert (merged == texels.MIXED).any() and (merged >= 0).any()


def test_overlap_free_is_find_overlaps_answer():
    """The one-call validity test says what find_overlaps says, either side of FEW_FACES."""
    import uvtool.metrics.overlap as overlap

    rng = np.random.default_rng(8)
    answers = set()
    for q in (1, 2, 5, 20, overlap.FEW_FACES, overlap.FEW_FACES + 1, 120):
        for spread in (0.2, 3.0, 30.0):
            UV = rng.random((q + 2, 2)) * spread
            F = np.column_stack([np.arange(q), np.arange(q) + 1, np.arange(q) + 2])
            want = find_overlaps(UV[F], np.ones(q, bool), corners=F, stop=1).pairs == 0
            assert overlap.overlap_free(UV, F) == want
            answers.add(want)
    assert answers == {True, False}


def test_shared_edges_and_vertices_do_not_overlap():
    T = np.array([[[0, 0], [1, 0], [0, 1]], [[1, 0], [1, 1], [0, 1]], [[1, 1], [2, 1], [1, 2]]], dtype=float)
    assert find_overlaps(T, np.ones(3, bool)).pairs == 0
    assert triangle_overlap_area(T[0], np.array([[0.2, 0.2], [0.6, 0.2], [0.2, 0.6]])) == pytest.approx(0.08)


def test_spherical_map_matches_the_analytic_area_distortion():
    s = trimesh.creation.icosphere(subdivisions=5)
    V, F = np.asarray(s.vertices), np.asarray(s.faces, dtype=np.int64)
    p = proj.spherical(V, F, center=(0, 0, 0), axis="z")
    a = analyze(Mesh(V, F, (p.uv,)), resolution=64)
    c = V[F].mean(axis=1)
    lat = np.arcsin(c[:, 2] / np.linalg.norm(c, axis=1))
    # (A_uv / sum A_uv) / (A_3d / sum A_3d) = 4 pi / (2 pi^2 cos(lat)) = 2 / (pi cos(lat)) = 1 / (s1 s2).
    ratio = 1 / (a.per_face["s1"] * a.per_face["s2"])
    keep = np.abs(lat) < np.radians(50)  # away from the poles, where faces are large in latitude
    np.testing.assert_allclose((ratio * np.cos(lat))[keep], 2 / np.pi, rtol=3e-2)  # valence-5 spots: 2%
    # ... and the shape of the law holds tighter than its constant (flat faces have less area than the sphere).
    assert np.std((ratio * np.cos(lat))[keep]) / np.mean((ratio * np.cos(lat))[keep]) < 5e-3


def test_texels_on_a_known_layout():
    V, F = grid(2)
    # One chart filling [0, 0.5]^2 of an 8x8 texture: 16 texel centres inside.
    a = analyze(mesh_with_uv(V, F, V[:, :2] * 0.5), resolution=8)
    t = a.report["texels"]
    assert t["utilization"] == pytest.approx(16 / 64)
    assert t["clashes_per_mip"] == [0, 0, 0, 0]
    # 0.5 UV units per 1 unit of length at 8 texels: 4 texels per unit length.
    assert t["density"]["p50"] == pytest.approx(4.0)


def test_chart_map_of_slivers_marks_exactly_the_texel_centres_inside_them():
    """A fan of slivers (boxes far wider than their texels) against every texel centre in
    numpy, with the same inside test: each centre gets its faces' chart, MIXED where two
    charts claim it (the hub's), EMPTY where none does."""
    from uvtool.metrics.texels import EMPTY, MIXED, chart_map

    k, R = 300, 48
    t = np.sort(np.random.default_rng(6).random(k)) * 2 * np.pi
    rim = lambda a: 0.5 + 0.45 * np.stack([np.cos(a), np.sin(a)], axis=1)  # noqa: E731
    T = np.stack([np.full((k, 2), 24.5 / R), rim(t), rim(np.roll(t, -1))], axis=1)  # the hub on a centre
    chart = np.arange(k) % 3
    UV, FUV = T.reshape(-1, 2).copy(), np.arange(3 * k).reshape(k, 3)
    UV.setflags(write=False)
    FUV.setflags(write=False)  # read-only, as a UVSet's arrays are: the kernel variant analyze uses
    got = chart_map(UV, FUV, chart, np.ones(k, bool), R)
    want = _chart_map_in_numpy(T, chart, R)
    np.testing.assert_array_equal(got, want)
    assert (want >= 0).any() and (want == MIXED).any()


def _chart_map_in_numpy(T, chart, R):
    """The chart map of triangles ``T`` (k, 3, 2) against every texel centre, with chart_map's inside test."""
    from uvtool.metrics.texels import EMPTY, MIXED

    j, i = np.meshgrid(np.arange(R), np.arange(R), indexing="ij")
    px, py = (i + 0.5).ravel(), (j + 0.5).ravel()
    x, y = T[:, :, 0] * R, T[:, :, 1] * R
    area = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (y[:, 1] - y[:, 0]) * (x[:, 2] - x[:, 0])
    sign, tol = np.sign(area)[:, None], 1e-12 * np.abs(area)[:, None]
    w = [sign * ((x[:, b, None] - px) * (y[:, c, None] - py) - (y[:, b, None] - py) * (x[:, c, None] - px))
         for b, c in ((1, 2), (2, 0), (0, 1))]
    inside = (w[0] >= -tol) & (w[1] >= -tol) & (w[2] >= -tol)  # (k, R*R)
    claims = [np.flatnonzero(inside[:, p]) for p in range(R * R)]
    return np.array([EMPTY if not len(c) else chart[c[0]] if (chart[c] == chart[c[0]]).all() else MIXED
                     for c in claims]).reshape(R, R)


def test_faces_stacked_many_deep_give_the_same_chart_map():
    """Large triangles over one another and past the texture's edge, each in one of a few
    charts or a chart of its own: the rows' links past mixed texels skip only texels that can
    no longer change."""
    from uvtool.metrics.texels import MIXED, chart_map

    rng = np.random.default_rng(8)
    for charts in (2, 400):
        T = rng.random((400, 3, 2)) * 1.3 - 0.15
        chart = rng.integers(0, charts, 400)
        got = chart_map(T.reshape(-1, 2), np.arange(1200).reshape(400, 3), chart, np.ones(400, bool), 40)
        np.testing.assert_array_equal(got, _chart_map_in_numpy(T, chart, 40))
        assert (got == MIXED).mean() > 0.5


def test_clashes_per_mip_between_neighbouring_charts():
    V1, F1 = grid(1)
    V = np.vstack([V1, V1 + [3.0, 0, 0]])
    F = np.vstack([F1, F1 + 4])
    # Chart A on [0, 0.25] x [0, 1], chart B on [0.375, 1] x [0, 1] at 8 texels:
    # a gap of one texel column (3); level 1 pairs columns (2,3) and (4,5): B meets A's column 2? no:
    # A covers columns 0-1, B covers 3-7 -> level 1 blocks (0,1), (2,3), (4,5), (6,7): no clash;
    # level 2 blocks (0-3): A and B -> clash in every row of blocks.
    UV = np.vstack([V1[:, :2] * [0.25, 1.0], V1[:, :2] * [0.625, 1.0] + [0.375, 0.0]])
    t = analyze(mesh_with_uv(V, F, UV), resolution=8).report["texels"]
    assert t["clashes_per_mip"] == [0, 0, 2, 1]


def test_weighted_quantile_definition():
    x = np.array([3.0, 1.0, 2.0])
    w = np.array([1.0, 1.0, 2.0])
    assert weighted_quantile(x, w, 0.25) == 1.0  # weight of values <= 1 is 1/4
    assert weighted_quantile(x, w, 0.5) == 2.0
    assert weighted_quantile(x, w, 0.76) == 3.0


def test_nan_uvs_and_degenerate_faces_are_counted_never_nan():
    import json

    V, F = grid(2)
    UV = V[:, :2].copy()
    UV[4] = np.nan  # the centre vertex: 6 of the 8 faces use it (the diagonals run from a to a + n + 2)
    r = analyze(mesh_with_uv(V, F, UV), resolution=8).report
    assert r["injectivity"]["nonfinite_uv_faces"] == 6 and r["injectivity"]["bijective"] is False
    json.dumps(r, allow_nan=False)
    Vd = np.zeros((3, 3))
    r = analyze(Mesh(Vd, [[0, 1, 2]], (UVSet(np.eye(3)[:, :2], [[0, 1, 2]]),)), resolution=8).report
    assert r["injectivity"]["degenerate_faces"] == 1 and r["distortion"]["stretch_l2"] is None
    json.dumps(r, allow_nan=False)


def direct_report(mesh):
    """A straightforward computation of the distortion figures: one SVD per face."""
    V, F = mesh.V, mesh.F
    uv = mesh.uv_sets[0]
    T = uv.UV[uv.FUV]
    P = V[F]
    e1, e2 = P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]
    n = np.cross(e1, e2)
    a3 = 0.5 * np.linalg.norm(n, axis=1)
    U = np.stack([T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]], axis=2)
    auv = 0.5 * np.linalg.det(U)
    diag3 = np.linalg.norm(V.max(0) - V.min(0))
    diag_uv = np.linalg.norm(T.reshape(-1, 2).max(0) - T.reshape(-1, 2).min(0))
    ok = (a3 > 1e-12 * diag3**2) & (np.abs(auv) > 1e-12 * diag_uv**2)
    x = e1[ok] / np.linalg.norm(e1[ok], axis=1, keepdims=True)
    y = np.cross(n[ok] / np.linalg.norm(n[ok], axis=1, keepdims=True), x)
    X = np.stack([np.stack([(e1[ok] * x).sum(1), (e1[ok] * y).sum(1)], 1),
                  np.stack([(e2[ok] * x).sum(1), (e2[ok] * y).sum(1)], 1)], 2)
    s = np.linalg.svd(X @ np.linalg.inv(U[ok]), compute_uv=False)
    s = s * np.sqrt(np.abs(auv[ok]).sum() / a3[ok].sum())
    w = a3[ok]
    q = s[:, 0] / s[:, 1]

    def wq(v, p):
        o = np.argsort(v, kind="stable")
        c = np.cumsum(w[o]) / w.sum()
        return v[o][np.argmax(c >= p)]

    return {
        "stretch_l2": np.sqrt((w * (s**2).sum(1) / 2).sum() / w.sum()),
        "stretch_linf": s[:, 0].max(),
        "conformal_mean": (w * q).sum() / w.sum(),
        "conformal_p90": wq(q, 0.9),
        "area_mean": (w * np.abs(np.log(s[:, 0] * s[:, 1]))).sum() / w.sum(),
        "sd_mean": (w * ((s**2).sum(1) + (s**-2.0).sum(1))).sum() / w.sum(),
        "iso_max": np.maximum(s[:, 0], 1 / s[:, 1]).max(),
    }


@pytest.mark.parametrize("name", ["spot_triangulated.obj", "fuze.obj", "capsule.obj", "Duck.glb", "BoxTextured.glb",
                                  "maze.obj", "pizza.obj", "punctured-torus.obj"])
@pytest.mark.slow
def test_corpus_figures_agree_with_a_direct_computation(corpus, name):
    mesh = read_mesh(str(corpus_file(name)))
    r = analyze(mesh, resolution=64).report["distortion"]
    d = direct_report(mesh)
    got = {
        "stretch_l2": r["stretch_l2"], "stretch_linf": r["stretch_linf"], "conformal_mean": r["conformal"]["mean"],
        "conformal_p90": r["conformal"]["p90"], "area_mean": r["area"]["log_mean_abs"],
        "sd_mean": r["symmetric_dirichlet"]["mean"], "iso_max": r["isometric"]["max"],
    }
    for k, v in d.items():
        assert got[k] == pytest.approx(v, rel=1e-9), k


@pytest.mark.parametrize("n", [1, 3, 48, 76, 600])
def test_face_grid_cells_are_twice_the_median_extent_within_four_per_face(n):
    """The grid's parameters against their definition in numpy; every box is listed in
    every cell it covers, and only there."""
    from uvtool.metrics.grid import face_grid

    rng = np.random.default_rng(n)
    T = rng.random((n, 1, 2)) * [3.0, 1.0] + rng.normal(scale=0.01, size=(n, 3, 2))
    g = face_grid(T)
    lo, hi = T.min(axis=1), T.max(axis=1)
    origin, extent = lo.min(axis=0), hi.max(axis=0) - lo.min(axis=0)
    diag = float(np.hypot(*extent)) or 1.0
    h = max(2.0 * float(np.median(np.maximum(hi[:, 0] - lo[:, 0], hi[:, 1] - lo[:, 1]))), extent.max() / 4096, diag * 1e-9)
    while (int(extent[0] / h) + 1) * (int(extent[1] / h) + 1) > 4 * n + 1024:
        h *= 1.5
    assert (g.h, g.diag, g.nx, g.ny) == (h, diag, int(extent[0] / h) + 1, int(extent[1] / h) + 1)
    np.testing.assert_array_equal(g.origin, origin)
    np.testing.assert_array_equal(g.lo, lo)
    for cell in range(g.nx * g.ny):
        x, y = cell % g.nx, cell // g.nx
        listed = set(g.items[g.starts[cell]:g.starts[cell + 1]].tolist())
        covers = {f for f in range(n) if g.c0[f, 0] <= x <= g.c1[f, 0] and g.c0[f, 1] <= y <= g.c1[f, 1]}
        assert listed == covers
    assert np.array_equal(g.c0, np.minimum(((lo - origin) / h).astype(int), [g.nx - 1, g.ny - 1]))


def test_chart_l2_is_the_numpy_measure_bit_for_bit():
    """One compiled call against face_distortion + stretch_l2 on random charts (NaN UVs, degenerate
    and collapsed faces, charts past numpy's 128-value summation blocks), and numpy's pairwise sum."""
    from uvtool.geometry import stretch_l2
    from uvtool.metrics.distortion import chart_l2, face_distortion, pairwise_sum

    rng = np.random.default_rng(12)
    for n in list(range(0, 300, 7)) + [1024, 4097, 70001]:
        a = rng.normal(size=n) * 10 ** rng.uniform(-8, 8, size=n)
        assert pairwise_sum(a, 0, n) == a.sum()
    for trial in range(400):
        n = int(rng.integers(3, 700))
        m = int(rng.integers(1, 2 * n))
        V = rng.normal(size=(n, 3)) * 10 ** rng.uniform(-3, 3)
        F = rng.integers(0, n, (m, 3))
        UV = V[:, :2] @ rng.normal(size=(2, 2)) + rng.normal(scale=10 ** rng.uniform(-4, 0), size=(n, 2))
        if trial % 10 == 1:
            UV[rng.integers(0, n)] = np.nan
        if trial % 10 == 2:
            F[: m // 3, 1] = F[: m // 3, 0]
        if trial % 10 == 3:
            UV[:] = 0.0
        fd = face_distortion(V, F, UV, F)
        w = fd.area_3d[fd.measured]
        want = stretch_l2(fd.s1[fd.measured], fd.s2[fd.measured], w) if w.sum() > 0 else 1.0
        assert chart_l2(V, F, UV) == want


def test_compiled_measures_load_from_numbas_cache_in_a_new_process():
    """A recursive numba function crashed the process when loaded from the on-disk cache (not when
    compiled): the measures run in two fresh processes, the second loading what the first cached."""
    import subprocess
    import sys

    code = ("import numpy as np; from uvtool.metrics.distortion import chart_l2; "
            "r = np.random.default_rng(0); V = r.normal(size=(400, 3)); F = r.integers(0, 400, (700, 3)); "
            "print(chart_l2(V, F, V[:, :2]))")
    outs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120) for _ in range(2)]
    assert [o.returncode for o in outs] == [0, 0], [o.stderr[-500:] for o in outs]
    assert outs[0].stdout == outs[1].stdout
