"""Triangle soups: faces wound at random, sheets stored twice, and charts cut
so that long or curved ones pack."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DATA, corpus_file, grid

from uvtool import Mesh, UVSet, analyze, topology, unwrap
from uvtool.layers import face_layers, separate_layers
from uvtool.io import read_mesh
from uvtool.seams import chart_winding, uv_charts
from uvtool.unwrapping.options import UnwrapOptions
from uvtool.winding import consistent_winding


def _reverse(F: np.ndarray, which: np.ndarray) -> np.ndarray:
    return np.where(which[:, None], F[:, ::-1], F)


def _signed_uv_areas(uv: UVSet) -> np.ndarray:
    T = uv.UV[uv.FUV]
    e1, e2 = T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]
    return e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]


def test_consistent_winding_reverses_the_minority_of_each_part():
    V, F = grid(6)
    rng = np.random.default_rng(0)
    flipped = rng.random(len(F)) < 0.3
    second = F + len(V)  # a second, separate sheet: most of it reversed
    flipped2 = rng.random(len(F)) < 0.7
    Fs = np.vstack([_reverse(F, flipped), _reverse(second, flipped2)])
    topo = topology(np.vstack([V, V + [0, 0, 5]]), Fs)
    assert np.array_equal(topo.reversed_faces, np.concatenate([flipped, ~flipped2]))
    assert not consistent_winding(topology(V, F).Fw, topology(V, F).edges).any()


def test_faces_wound_at_random_unwrap_as_one_chart_without_flips():
    """A plane is one chart whatever its faces' windings; the UVs of the reversed faces run clockwise,
    and analysis counts no flip."""
    V, F = grid(8)
    flipped = np.random.default_rng(1).random(len(F)) < 0.4
    mesh = Mesh(V, _reverse(F, flipped))
    res = unwrap(mesh, "auto", UnwrapOptions(resolution=256))
    assert res.report["unwrap"]["reversed_faces"] == int(flipped.sum())
    r = res.report
    assert r["charts"]["count"] == 1 and r["injectivity"]["flipped_faces"] == 0
    assert r["injectivity"]["overlapping_face_pairs"] == 0
    sign = np.sign(_signed_uv_areas(res.uv))
    assert len(set(sign[flipped])) == 1 and len(set(sign[~flipped])) == 1 and sign[flipped][0] != sign[~flipped][0]
    # The same UVs on the consistently wound faces: every face turns the same way.
    fixed = Mesh(V, F, (UVSet(res.uv.UV, _reverse(res.uv.FUV, flipped)),))
    assert (np.sign(_signed_uv_areas(fixed.uv(0))) == sign[~flipped][0]).all()


def test_chart_winding_and_real_flips():
    """A face folded over in UV is a flip even on a mesh wound at random; a face that is only wound the
    other way is not."""
    V, F = grid(4)
    UV = V[:, :2].copy()
    flipped = np.zeros(len(F), bool)
    flipped[[3, 8, 17]] = True
    F2 = _reverse(F, flipped)
    mesh = Mesh(V, F2, (UVSet(UV, F2),))
    topo = topology(mesh)
    assert np.array_equal(chart_winding(topo, mesh.uv(0)), flipped ^ flipped[0])
    assert analyze(mesh, resolution=64).report["injectivity"]["flipped_faces"] == 0
    folded = UV.copy()
    folded[6] = [0.6, 0.6]  # vertex (1, 1) of the 5x5 grid pushed past its neighbours: faces fold
    r = analyze(Mesh(V, F2, (UVSet(folded, F2),)), resolution=64).report
    assert r["injectivity"]["flipped_faces"] > 0


def test_face_layers_and_separate_layers():
    V, F = grid(3)
    Fd = np.vstack([F, F[:, ::-1], F[:2]])  # every face twice (opposite winding), two of them three times
    layer = face_layers(topology(V, Fd).Fw)
    assert np.array_equal(layer, np.concatenate([np.zeros(len(F)), np.ones(len(F)), [2, 2]]))
    topo = separate_layers(topology(V, Fd), layer)
    assert np.array_equal(topo.V[topo.F], V[Fd])  # the same triangles
    assert topo.counts.non_manifold_edges == 0 and topo.counts.components == 3


def test_face_layers_from_edges_agree_with_sorting_the_faces():
    """The edge test (no two faces of an edge share their third vertex) against the sort,
    on surfaces with and without repeated faces, fans of three faces on an edge and
    faces that repeat a vertex; and the face count ``info`` reports."""
    V, F = grid(5)
    rng = np.random.default_rng(3)
    cases = {"clean": F, "one repeat": np.vstack([F, F[7:8, [1, 2, 0]]]),
             "reversed copy": np.vstack([F, F[:3, ::-1]]), "fan": np.vstack([F, [[0, 7, 20]]]),
             "degenerate": np.vstack([F, [[0, 0, 1]]]), "shuffled repeats": rng.permutation(np.vstack([F, F[::4]]))}
    for name, faces in cases.items():
        topo = topology(V, faces)
        assert np.array_equal(face_layers(topo.Fw, topo.edges), face_layers(topo.Fw)), name
        Fs = np.sort(topo.Fw[(topo.Fw[:, 0] != topo.Fw[:, 1]) & (topo.Fw[:, 1] != topo.Fw[:, 2])
                             & (topo.Fw[:, 2] != topo.Fw[:, 0])], axis=1)
        assert topo.counts.duplicate_faces == len(Fs) - len(np.unique(Fs, axis=0)), name


def test_a_double_sided_sheet_gets_one_chart_a_side():
    V, F = grid(6)
    mesh = Mesh(V, np.vstack([F, F[:, ::-1]]))
    res = unwrap(mesh, "auto", UnwrapOptions(resolution=256))
    r = res.report
    assert res.report["unwrap"]["duplicate_faces"] == len(F)
    assert r["charts"]["count"] == 2 and r["seams"]["edges"] == 4 * 6  # the sides meet at the rim only
    assert r["injectivity"]["flipped_faces"] == 0 and r["injectivity"]["overlapping_face_pairs"] == 0


def test_charts_of_a_sheet_stored_twice_with_one_layout_each():
    """On edges of four faces, the faces that carry the same UV pair are one chart."""
    V, F = grid(4)
    UV = np.vstack([V[:, :2] * 0.4, V[:, :2] * 0.4 + 0.5])
    mesh = Mesh(V, np.vstack([F, F]), (UVSet(UV, np.vstack([F, F + len(V)])),))
    charts = uv_charts(topology(mesh), mesh.uv(0))
    assert charts.count == 2 and len(charts.seam_edges) == 4 * 4  # the sheets part at the rim only


def _strip(n: int, w: float = 1.0, bend: float = 0.0):
    """n quads along x (length n, width w); ``bend`` rolls it into an arc of that many radians."""
    x = np.arange(n + 1, dtype=float)
    V = np.concatenate([np.stack([x, np.zeros_like(x)], 1), np.stack([x, np.full_like(x, w)], 1)])
    if bend:
        r = n / bend + V[:, 1]
        t = V[:, 0] / n * bend
        V = np.stack([r * np.cos(t), r * np.sin(t)], 1)
    V = np.column_stack([V, np.zeros(len(V))])
    i = np.arange(n)
    F = np.concatenate([np.stack([i, i + 1, n + 2 + i], 1), np.stack([i, n + 2 + i, n + 1 + i], 1)])
    return V, F


@pytest.mark.parametrize("bend", [0.0, 4.0])
def test_a_long_or_curved_strip_is_cut_into_pieces_that_pack(bend):
    """A 400:1 strip fills 1/400 of a square; rolled into an arc of 4 radians, a sliver of its box.
    Cut across, the pieces pack densely, each with the strip's own (undistorted) UVs."""
    V, F = _strip(400, bend=bend)
    res = unwrap(Mesh(V, F), "auto", UnwrapOptions(resolution=512))
    r = res.report
    assert res.report["unwrap"]["cuts_for_packing"] > 0
    assert r["texels"]["utilization"] > 0.5, r["texels"]["utilization"]
    assert r["injectivity"]["flipped_faces"] == 0 and r["injectivity"]["overlapping_face_pairs"] == 0
    assert r["distortion"]["stretch_l2"] == pytest.approx(1.0, abs=1e-3)


def test_compact_charts_are_not_cut():
    spot = read_mesh(str(DATA / "spot.obj"))
    assert unwrap(spot, "auto", UnwrapOptions(resolution=512)).report["unwrap"]["cuts_for_packing"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["inverted_triangles.obj", "chair_model.obj"])
def test_corpus_soups_unwrap_into_real_charts(corpus, name):
    """Issue 13's soups: one chart per face before (12,445 and 12,756 charts, utilization 0.45 and 0.17)."""
    mesh = read_mesh(str(corpus_file(name)))
    r = unwrap(mesh, "auto", UnwrapOptions(resolution=1024)).report
    assert r["charts"]["count"] < len(mesh.F) / 10
    assert r["texels"]["utilization"] > 0.5
    assert r["injectivity"]["flipped_faces"] == 0 and r["injectivity"]["overlapping_face_pairs"] == 0


def test_min_box_hull_matches_qhull_and_boxes_are_exact():
    """The packer's own convex hull (monotone chain) has Qhull's area on random and grid-snapped
    points (many collinear and repeated); the minimal box of a turned 2 x 1 rectangle is 2."""
    from scipy.spatial import ConvexHull, QhullError

    from uvtool.unwrapping.chart_shapes import _hull, min_box

    rng = np.random.default_rng(5)
    for t in range(300):
        P = rng.random((int(rng.integers(3, 60)), 2))
        if t % 3 == 0:
            P = np.round(P * 4) / 4
        H = P[_hull(P)]
        area = 0.5 * (np.dot(H[:, 0], np.roll(H[:, 1], -1)) - np.dot(H[:, 1], np.roll(H[:, 0], -1))) if len(H) else 0.0
        try:
            expected = ConvexHull(P).volume
        except QhullError:  # all on a line
            expected = 0.0
        assert area == pytest.approx(expected, abs=1e-12) and len(set(_hull(P))) == len(H)
    a = 0.3
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    angle, box = min_box(np.array([[0, 0], [2, 0], [2, 1], [0, 1.0]]) @ R.T)
    turn = (angle + a) % (np.pi / 2)
    assert box == pytest.approx(2.0) and min(turn, np.pi / 2 - turn) == pytest.approx(0.0, abs=1e-9)
