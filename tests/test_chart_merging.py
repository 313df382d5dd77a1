"""Merging neighbouring charts whose union still flattens: shorter seams at a bounded cost."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import corpus_file, grid

from uvtool import topology, unwrap
from uvtool.io import read_mesh
from uvtool.progress import null_progress
from uvtool.unwrapping.charts import chart_meshes
from uvtool.unwrapping.options import UnwrapOptions
from uvtool.unwrapping.merging import chart_borders, merge_charts


def _halves(V, F):
    """The mesh's faces as two charts (left and right of x = 0.5), each with its planar UVs."""
    labels = (V[F].mean(axis=1)[:, 0] > 0.5).astype(np.int64)
    topo = topology(V, F)
    return topo, [(c, c.V[:, :2].copy()) for c in chart_meshes(V, F, labels, 2, topo)]


def test_chart_borders_of_two_halves_of_a_square():
    V, F = grid(4)  # the unit square, 4 x 4 cells
    topo, done = _halves(V, F)
    labels = np.zeros(len(F), np.int64)
    labels[done[1][0].faces] = 1
    pairs, shared, border = chart_borders(topo, V, labels)
    assert pairs.tolist() == [[0, 1]] and shared[0] == pytest.approx(1.0)  # the line x = 0.5
    assert border == pytest.approx([3.0, 3.0])  # each half: its three outer sides and the shared one, 0.5+1+0.5+1


def test_two_halves_of_a_plane_merge_into_one_flat_chart():
    V, F = grid(6)
    topo, done = _halves(V, F)
    area = np.full(len(F), 1.0 / len(F))
    merged, merges = merge_charts(done, topo, V, area, "slim", 1.0, 0.0, None, 65.0, null_progress)
    assert merges == 1 and len(merged) == 1 and len(merged[0][0].faces) == len(F)


def test_no_effort_no_merging():
    V, F = grid(6)
    topo, done = _halves(V, F)
    merged, merges = merge_charts(done, topo, V, np.ones(len(F)), "slim", 0.0, 0.0, None, 65.0, null_progress)
    assert merges == 0 and len(merged) == 2


def test_a_union_that_cannot_flatten_stays_apart():
    """A hemisphere flattens no better than L2 1.068 by LSCM (1.021 by SLIM): the union of its two
    halves is rejected (a 60-degree cap, 1.004 by SLIM, would merge)."""
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=4)
    V, F = np.asarray(s.vertices), np.asarray(s.faces)
    F = F[V[F][:, :, 2].min(axis=1) > 0.0]  # the upper hemisphere
    topo, done = _halves(V, F)
    area = np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1) / 2
    merged, merges = merge_charts(done, topo, V, area, "slim", 10.0, 0.0, None, 89.0, null_progress)
    assert merges == 0 and len(merged) == 2


@pytest.mark.slow
def test_merging_shortens_the_seams_of_a_cad_part(corpus):
    """fandisk: its strips along the creases join the faces beside them (measured: 19 charts, seams 17.6
    without merging; 10 charts, 12.2 with effort 0.5, the default), at no cost in flips, overlaps or
    stretch."""
    mesh = read_mesh(str(corpus_file("fandisk.obj")))
    none = unwrap(mesh, "auto", UnwrapOptions(merge_effort=0.0)).report
    some = unwrap(mesh, "auto").report
    assert some["unwrap"]["merges"] > 0 and none["unwrap"]["merges"] == 0
    assert some["seams"]["length_normalized"] < 0.9 * none["seams"]["length_normalized"]
    assert some["injectivity"]["flipped_faces"] == 0 and some["injectivity"]["overlapping_face_pairs"] == 0
    assert some["distortion"]["stretch_l2"] < 1.005


def test_a_union_beyond_the_cone_is_not_tried(monkeypatch):
    """Two halves of a 60-degree cap merge within a cone of 65 degrees; within 45 (its rim lies 60 from
    its normal) the union is not even parametrised."""
    import trimesh

    import uvtool.unwrapping.merge_trials as merge_trials

    s = trimesh.creation.icosphere(subdivisions=4)
    V, F = np.asarray(s.vertices), np.asarray(s.faces)
    F = F[V[F][:, :, 2].min(axis=1) > 0.5]  # every corner within 60 degrees of +z
    topo, done = _halves(V, F)
    area = np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1) / 2
    tried = []
    real = merge_trials.merged_map
    monkeypatch.setattr(merge_trials, "merged_map",
                        lambda chart, method: tried.append(len(chart.F)) or real(chart, method))
    merged, merges = merge_charts(done, topo, V, area, "slim", 10.0, 0.0, None, 65.0, null_progress)
    assert merges == 1 and tried == [len(F)]
    tried.clear()
    merged, merges = merge_charts(done, topo, V, area, "slim", 10.0, 0.0, None, 45.0, null_progress)
    assert merges == 0 and tried == [] and len(merged) == 2


def _triangles_with_normals(n):
    """Positions (3k, 3) and faces (k, 3), one triangle a row of ``n`` (k, 3), whose
    cross_normals are ``n`` up to rounding: corners 0, e1, e2 with e1 a unit vector across
    ``n`` and e2 = n x e1, so e1 x e2 = n."""
    helper = np.where(np.abs(n[:, :1]) < 0.9 * np.linalg.norm(n, axis=1, keepdims=True), [[1.0, 0, 0]], [[0, 1.0, 0]])
    e1 = np.cross(n, helper)
    e1 /= np.maximum(np.linalg.norm(e1, axis=1, keepdims=True), 1e-300)
    V = np.stack([np.zeros_like(n), e1, np.cross(n, e1)], axis=1).reshape(-1, 3)
    F = np.arange(len(V)).reshape(-1, 3)
    F.setflags(write=False)  # read-only, as Topology.Fw is: the kernel variant unwrap uses (no extra compile)
    return V, F


def test_the_cone_prefilter_rules_out_only_unions_the_exact_test_rejects():
    """A pair it rules out fails the exact test (a face beyond the cone of the union's mean);
    it rules out most that fail, and none that pass."""
    from uvtool.geometry import cross_normals
    from uvtool.unwrapping.merging import _outside_the_cone

    rng = np.random.default_rng(5)
    m, count = 3000, 60
    labels = rng.integers(0, count, m)
    axis = np.array([0.0, 0.0, 1.0]) + 0.6 * rng.standard_normal((count, 3))  # charts around +z
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    unit = axis[labels] + 0.15 * rng.standard_normal((m, 3))
    unit /= np.linalg.norm(unit, axis=1, keepdims=True)
    V, F = _triangles_with_normals(unit * rng.uniform(0.1, 1.0, (m, 1)))
    n = cross_normals(V, F)  # the normals the filter computes from the faces
    unit = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    pairs = np.array([(a, b) for a in range(count) for b in range(a + 1, count)])
    for degrees in (30.0, 65.0, 80.0):  # 108, 1441, 1629 of the 1770 unions pass
        cos_cone = np.cos(np.radians(degrees))
        out = _outside_the_cone(pairs, labels, count, V, np.arange(len(V)), F, cos_cone)
        passes = []
        for a, b in pairs:
            faces = np.flatnonzero((labels == a) | (labels == b))
            mean = n[faces].sum(axis=0)
            passes.append((unit[faces] @ mean >= cos_cone * np.linalg.norm(mean)).all())
        passes = np.array(passes)
        assert passes.any() and not passes.all()
        assert not (out & passes).any()
        assert out.sum() >= 0.9 * (~passes).sum()


def test_the_cone_prefilter_by_hand():
    """Two unit faces 100 degrees apart: the union's mean is 50 degrees from either (within an
    80-degree cone); 170 degrees apart, 85 (outside)."""
    from uvtool.unwrapping.merging import _outside_the_cone

    for apart, outside in ((100.0, False), (170.0, True)):
        t = np.radians(apart)
        V, F = _triangles_with_normals(np.array([[0.0, 0.0, 1.0], [np.sin(t), 0.0, np.cos(t)]]))
        out = _outside_the_cone(np.array([[0, 1]]), np.array([0, 1]), 2, V, np.arange(len(V)), F,
                                np.cos(np.radians(80.0)))
        assert out.tolist() == [outside]


def test_a_union_in_one_call_is_the_numpy_steps():
    """merging._union decides the cone test and builds the union's mesh as the numpy steps do
    (cross_normals of the faces, summed, normalised), bit for bit: random faces over repeated
    vertices (zero normals among them), all faces alike, positions 1e-6 to 1e6 apart, cones
    from none to narrow, welded positions through ``first``."""
    from uvtool.geometry import cross_normals
    from uvtool.unwrapping.merging import _union

    rng = np.random.default_rng(3)
    decided = set()
    for trial in range(2000):
        m = int(rng.integers(2, 200))
        Vn = rng.normal(size=(3 * m, 3)) * rng.choice([1e-6, 1.0, 1e6])
        first = rng.permutation(3 * m)[: 2 * m]  # 2m welded vertices, each one of the positions
        Fw = rng.integers(0, 2 * m, (m, 3))
        if trial % 3 == 0:
            Fw[:] = Fw[0]
        Fw.setflags(write=False)  # as Topology.Fw is: the kernel variant unwrap uses
        n = cross_normals(Vn[first], Fw)
        unit = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        k = int(rng.integers(2, min(m, 60) + 1))
        pick = rng.permutation(m)[:k]
        split = int(rng.integers(1, k))
        fa, fb = pick[:split].astype(np.int64), pick[split:].astype(np.int64)
        cos_cone = float(rng.choice([-1.0, 0.0, 0.5, 0.99]))
        faces = np.concatenate([fa, fb])
        mean = n[faces].sum(axis=0)
        norm = np.linalg.norm(mean)
        want = bool(norm > 0 and (unit[faces] @ mean >= cos_cone * norm).all())
        within, got_faces, verts, local, normal = _union(fa, fb, Fw, Vn, first, cos_cone)
        assert within == want and np.array_equal(got_faces, faces)
        if want:
            want_verts, want_local = np.unique(Fw[faces], return_inverse=True)
            np.testing.assert_array_equal(verts, want_verts)
            np.testing.assert_array_equal(local, want_local.reshape(-1, 3))
            np.testing.assert_array_equal(normal, mean / norm)
        decided.add(want)
    assert decided == {True, False}


def _pieces(n: int, seed: int):
    """``n`` stretched boxes, cylinders and tori side by side (V, F): small charts, many unions."""
    import trimesh

    rng = np.random.default_rng(seed)
    make = [lambda: trimesh.creation.box(), lambda: trimesh.creation.cylinder(0.5, 1.0, sections=12),
            lambda: trimesh.creation.torus(0.5, 0.2, major_sections=8, minor_sections=6)]
    Vs, Fs, offset = [], [], 0
    for k in range(n):
        piece = make[k % len(make)]()
        Vs.append(np.asarray(piece.vertices) * rng.uniform(0.5, 2.0, 3) + [3.0 * k, 0.0, 0.0])
        Fs.append(np.asarray(piece.faces, dtype=np.int64) + offset)
        offset += len(piece.vertices)
    return np.vstack(Vs), np.vstack(Fs)


def test_compiled_merge_trials_give_the_python_chain_s_answers(monkeypatch):
    """Every small union's compiled trial: merged with the UVs (bit for bit) and fill of the
    Python chain, rejected where it rejects, undecided only where it needs more."""
    from uvtool import Mesh
    from uvtool.unwrapping import merge_trials
    from uvtool.unwrapping.chart_checks import chart_ok
    from uvtool.unwrapping.param import Chart

    compiled, answers = merge_trials.small_trial, []

    def both(V, F, normal, area_3d, min_area, slim, next_axis, steps_back):
        code, UV, fill = compiled(V, F, normal, area_3d, min_area, slim, next_axis, steps_back)
        c = merge_trials.merged_map(Chart(V, F, normal, area_3d, None), "slim" if slim else "lscm")
        kept = c is not None and chart_ok(c, min_area=min_area)
        if code == merge_trials.MERGED:
            assert kept and np.array_equal(UV, c.UV) and fill == merge_trials.fill(c.UV, c.double_areas)
        elif code == merge_trials.REJECTED:
            assert not kept
        answers.append(code)
        return code, UV, fill

    monkeypatch.setattr(merge_trials, "small_trial", both)
    V, F = _pieces(24, 7)  # under the worker pool's size: every trial runs here
    unwrap(Mesh(V, F), "auto", measure=False)
    assert answers.count(merge_trials.MERGED) > 10 and answers.count(merge_trials.REJECTED) > 10
