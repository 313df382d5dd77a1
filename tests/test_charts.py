"""Chart growth: roughness and the smoothed normals rough surfaces grow on."""

import numpy as np
import pytest
import trimesh

import uvtool.unwrapping.charts as charts
import uvtool.unwrapping.roughness as roughness
from uvtool import Mesh, unwrap
from uvtool.connectivity import topology
from uvtool.geometry import cross_normals


def _sphere(subdivisions: int, noise: float):
    s = trimesh.creation.icosphere(subdivisions=subdivisions)
    V = np.asarray(s.vertices) * (1 + noise * np.random.default_rng(0).standard_normal((len(s.vertices), 1)))
    return V, np.asarray(s.faces, dtype=np.int64)


def _roughness(V, F):
    n = cross_normals(V, F)
    areas = np.linalg.norm(n, axis=1)
    start, nbr = charts.face_adjacency(topology(V, F).Fw)
    return roughness.roughness(start, nbr, n / areas[:, None], areas)


def _hinge(degrees: float):
    """Two unit right triangles sharing the edge 0-1, at ``degrees`` from each other."""
    t = np.radians(degrees)
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -np.cos(t), np.sin(t)]])
    return V, np.array([[0, 1, 2], [0, 3, 1]])


def test_roughness_by_hand():
    """A flat grid: every normal equals its neighbours' mean, 0 degrees. Two
    equal triangles at 30 degrees: each one's mean with its neighbour lies
    halfway, 15 degrees. At 90 degrees they are across a crease, which does
    not count: 0 (a box is not rough)."""
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    assert _roughness(V, np.array([[0, 1, 3], [0, 3, 2]])) == 0.0
    assert _roughness(*_hinge(30.0)) == pytest.approx(15.0, abs=1e-9)
    assert _roughness(*_hinge(90.0)) == 0.0


def test_part_roughness_by_hand():
    """Each part's own area-weighted median: the 30 degree hinge 15, a flat square beside it 0,
    an empty part 0; with one part it is the whole surface's roughness."""
    Vh, Fh = _hinge(30.0)
    Vs = np.array([[5, 0, 0], [6, 0, 0], [5, 1, 0], [6, 1, 0]], float)
    V, F = np.vstack([Vh, Vs]), np.vstack([Fh, np.array([[0, 1, 3], [0, 3, 2]]) + 4])
    n = cross_normals(V, F)
    areas = np.linalg.norm(n, axis=1)
    start, nbr = charts.face_adjacency(topology(V, F).Fw)
    got = roughness.part_roughness(start, nbr, n / areas[:, None], areas, np.array([0, 0, 2, 2]), 3)
    assert got == pytest.approx([15.0, 0.0, 0.0], abs=1e-9)
    whole = roughness.part_roughness(start, nbr, n / areas[:, None], areas, np.zeros(4, np.int64), 1)
    assert whole[0] == roughness.roughness(start, nbr, n / areas[:, None], areas)


def test_a_scan_beside_large_boxes_is_rough_and_the_boxes_are_not():
    """Judged over the whole mesh, 60 boxes with 20x the sphere's area made a noisy sphere
    'smooth' (area-weighted median 0): it grew 5,023 charts on its raw normals."""
    rng = np.random.default_rng(3)
    Vsphere, Fsphere = _sphere(4, 0.02)
    Vs, Fs, n = [Vsphere], [Fsphere], len(Vsphere)
    for _ in range(60):
        b = trimesh.creation.box(extents=rng.uniform(1.0, 2.0, 3))
        Vs.append(np.asarray(b.vertices) + rng.uniform(-20, 20, 3))
        Fs.append(np.asarray(b.faces) + n)
        n += len(b.vertices)
    V, F = np.vstack(Vs), np.vstack(Fs)
    sphere = np.arange(len(F)) < len(Fs[0])
    assert _roughness(V, F) < 1.0  # the whole mesh's median: the boxes' 0
    cs = charts.segment(V, F)
    assert cs.smoothing == roughness.SMOOTHING_ITERATIONS and cs.roughness > roughness.ROUGH_DEGREES
    assert np.array_equal(cs.rough_faces, sphere)
    assert len(np.unique(cs.labels[sphere])) < 100  # measured: 15 (on raw normals: thousands)
    assert len(np.unique(cs.labels[~sphere])) == 6 * 60  # every box face its own chart, on its own normal


def test_smooth_and_noisy_spheres():
    assert _roughness(*_sphere(5, 0.0)) < 1.0
    assert _roughness(*_sphere(5, 0.02)) > roughness.ROUGH_DEGREES


def test_a_rough_surface_grows_charts_on_smoothed_normals(monkeypatch):
    V, F = _sphere(5, 0.02)
    smoothed = charts.segment(V, F)
    assert smoothed.smoothing == roughness.SMOOTHING_ITERATIONS
    monkeypatch.setattr(roughness, "ROUGH_DEGREES", np.inf)
    raw = charts.segment(V, F)
    assert raw.smoothing == 0
    assert smoothed.count * 10 < raw.count  # measured: 15 against 1,498


def test_the_unwrap_of_a_rough_surface_is_valid_and_says_it_smoothed():
    V, F = _sphere(4, 0.02)  # 5,120 faces, roughness 11.5
    r = unwrap(Mesh(V, F), "auto")
    assert r.info["normal_smoothing"] == roughness.SMOOTHING_ITERATIONS
    assert r.info["roughness_degrees"] > roughness.ROUGH_DEGREES
    inj = r.report["injectivity"]
    assert inj["flipped_faces"] == inj["overlapping_face_pairs"] == inj["zero_area_uv_faces"] == 0


def test_smoothed_positions_by_hand():
    # A path 0 - 1 - 2 at x = 0, 3, 6: one round moves each vertex halfway to its neighbours' mean.
    V = np.array([[0.0, 0, 0], [3.0, 0, 0], [6.0, 0, 0]])
    edges = np.array([[0, 1], [1, 2]])
    np.testing.assert_allclose(roughness.smoothed_positions(V, edges, 1)[:, 0], [1.5, 3.0, 4.5])
    np.testing.assert_allclose(roughness.smoothed_positions(V, edges, 0), V)


def test_smoothing_rounds_do_not_depend_on_how_the_rows_are_split(monkeypatch):
    """Each round of smoothed normals and positions writes every row from the last round
    only, so its rows run side by side on the threads: uneven splits give the same bits."""
    V, F = _sphere(4, 0.02)
    topo = topology(V, F)
    start, nbr = charts.face_adjacency(topo.Fw, et=topo.edges)
    unit = cross_normals(V, F)
    unit /= np.linalg.norm(unit, axis=1, keepdims=True)
    areas = np.linalg.norm(cross_normals(V, F), axis=1)
    one = (roughness.smoothed_normals(start, nbr, unit, areas, 5), roughness.smoothed_positions(V, topo.edges.edges, 5))

    def split(rows, fn, least=1):
        bounds = sorted({0, rows, *np.random.default_rng(rows).integers(0, rows + 1, 5).tolist()})
        for lo, hi in zip(bounds[:-1], bounds[1:]):
            fn(lo, hi)

    monkeypatch.setattr(roughness, "over_rows", split)
    many = (roughness.smoothed_normals(start, nbr, unit, areas, 5), roughness.smoothed_positions(V, topo.edges.edges, 5))
    np.testing.assert_array_equal(many[0], one[0])
    np.testing.assert_array_equal(many[1], one[1])


def test_rough_charts_are_mapped_on_the_smoothed_surface_first(monkeypatch):
    # Mapped on the rough positions, LSCM folds and the charts split far more often.
    import uvtool.unwrapping.pipeline as pipeline

    V, F = _sphere(5, 0.05)  # 20,480 faces
    smooth = unwrap(Mesh(V, F), "auto")
    monkeypatch.setattr(pipeline, "smoothed_positions", lambda Vw, edges, iterations: Vw)
    raw = unwrap(Mesh(V, F), "auto")
    for r in (smooth, raw):
        inj = r.report["injectivity"]
        assert inj["flipped_faces"] == inj["overlapping_face_pairs"] == inj["zero_area_uv_faces"] == 0
    # Measured: 10 charts, 0 splits against 283 charts, 293 splits; L2 1.339 against 1.758 (at noise
    # 0.02 both keep 9 charts, L2 1.052 against 1.089).
    assert smooth.info["splits"] * 3 < raw.info["splits"] and smooth.info["charts"] * 3 < raw.info["charts"]
    assert smooth.report["distortion"]["stretch_l2"] < raw.report["distortion"]["stretch_l2"]


@pytest.mark.parametrize("case,disk", [("fan", True), ("bowtie", False), ("tetrahedron", False), ("annulus", False),
                                       ("flipped", False), ("fin", False)])
def test_is_disk(case, disk):
    from uvtool.unwrapping.chart_checks import is_disk

    ring = np.array([[np.cos(a), np.sin(a), 0.0] for a in np.linspace(0, 2 * np.pi, 7)[:-1]])
    if case == "fan":  # a hexagon around a centre vertex
        V, F = np.vstack([[0, 0, 0], ring]), np.array([[0, i, i % 6 + 1] for i in range(1, 7)])
    elif case == "bowtie":  # two triangles sharing one vertex only: a pinched boundary
        V, F = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [-1, 0, 0], [-1, -1, 0]]), np.array([[0, 1, 2], [0, 3, 4]])
    elif case == "tetrahedron":  # closed: no boundary
        V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
        F = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    elif case == "annulus":  # two boundary loops
        V = np.vstack([ring, 2 * ring])
        F = np.array([f for i in range(6) for f in ([i, (i + 1) % 6, 6 + i], [(i + 1) % 6, 6 + (i + 1) % 6, 6 + i])])
    elif case == "flipped":  # the fan with one face turned over
        V, F = np.vstack([[0, 0, 0], ring]), np.array([[0, i, i % 6 + 1] for i in range(1, 7)])
        F[0] = F[0, ::-1]
    else:  # three triangles on one edge
        V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]], float)
        F = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    assert is_disk(V, F) is disk


def test_edge_summary_by_hand():
    """Two triangles on a square: 5 edges, the 4 sides as boundary half-edges in the faces'
    direction; a face from a vertex to itself counts its self-edge as boundary; a repeated
    half-edge or an unused vertex is refused."""
    from uvtool.unwrapping.chart_checks import _edges

    n, edges, boundary = _edges(np.array([[0, 1, 2], [0, 2, 3]]))
    assert (n, edges) == (4, 5) and sorted(map(tuple, boundary)) == [(0, 1), (1, 2), (2, 3), (3, 0)]
    n, edges, boundary = _edges(np.array([[0, 0, 1]]))  # half-edges 0->0, 0->1, 1->0: two edges
    assert (n, edges) == (2, 2) and boundary.tolist() == [[0, 0]]
    assert _edges(np.array([[0, 1, 2], [0, 1, 3]])) is None  # 0 -> 1 twice
    assert _edges(np.array([[0, 1, 3]])) is None  # vertex 2 unused
    assert _edges(np.zeros((0, 3), np.int64)) is None
    k = 100  # a hub's row longer than csr.SHORT_ROW: sorted and binary-searched
    fan = np.array([[0, 1 + i, 1 + (i + 1) % k] for i in range(k - 1)])[np.random.default_rng(0).permutation(k - 1)]
    n, edges, boundary = _edges(fan)
    assert (n, edges) == (k + 1, 2 * k - 1) and len(boundary) == k + 1  # k spokes, k - 1 rim edges; the rim
    # and the two outer spokes are boundary
    assert _edges(np.vstack([fan, fan[:1]])) is None  # a face twice: its hub half-edge repeats


def test_slim_steps_back_where_it_overlaps_a_rough_chart(monkeypatch):
    # On heavy noise SLIM's map of a whole chart with a saw-tooth border (the borders left as grown)
    # crosses its own boundary; part of the way from the valid start there, it does not, and the
    # chart need not be split.
    import uvtool.unwrapping.charts as charts
    import uvtool.unwrapping.param as param

    monkeypatch.setattr(charts, "straighten_borders", lambda labels, *args: (labels, 0))
    V, F = _sphere(5, 0.05)
    stepped = unwrap(Mesh(V, F), "auto")
    monkeypatch.setattr(param, "SLIM_STEPS_BACK", ())
    split = unwrap(Mesh(V, F), "auto")
    for r in (stepped, split):
        assert r.report["injectivity"]["overlapping_face_pairs"] == r.report["injectivity"]["flipped_faces"] == 0
    # Measured: 20 charts, 0 splits against 82 charts, 62 splits (L2 1.351 against 1.328).
    assert stepped.info["splits"] * 5 < split.info["splits"]


def test_border_smoothing_moves_a_tooth_back_and_keeps_straight_borders():
    # A 4 x 4 grid of quads (two triangles each) split into left and right halves at x = 2.
    n = 4
    V = np.array([[x, y, 0.0] for y in range(n + 1) for x in range(n + 1)])
    F = []
    for y in range(n):
        for x in range(n):
            a, b, c, d = y * (n + 1) + x, y * (n + 1) + x + 1, (y + 1) * (n + 1) + x + 1, (y + 1) * (n + 1) + x
            F += [[a, b, c], [a, c, d]]
    F = np.array(F)
    start, nbr = charts.face_adjacency(F)
    centre_x = V[F].mean(axis=1)[:, 0]
    straight = (centre_x > 2).astype(np.int64)
    normals, areas = np.tile([0.0, 0.0, 1.0], (len(F), 1)), np.ones(len(F))
    labels = straight.copy()
    assert charts._smooth_borders(start, nbr, normals, areas, labels, 2, 0.5, 10) == 0  # nothing sticks out
    # A tooth: a triangle just right of the border given to the left chart (two of its sides touch the right one).
    tooth = int(np.flatnonzero((centre_x > 2) & (centre_x < 2.5))[0])
    labels[tooth] = 0
    assert charts._smooth_borders(start, nbr, normals, areas, labels, 2, 0.5, 10) == 1
    assert np.array_equal(labels, straight)
    # ... but not into a chart whose normal is beyond the limit
    labels[tooth] = 0
    tilted = normals.copy()
    tilted[straight == 1] = (0.0, np.sin(1.2), np.cos(1.2))  # the right half 69 degrees away from the tooth
    tilted[tooth] = (0.0, 0.0, 1.0)
    assert charts._smooth_borders(start, nbr, tilted, areas, labels, 2, np.cos(np.radians(45)), 10) == 0


def test_respected_seams_of_a_mesh_beyond_46341_vertices_bound_its_charts():
    """A flat grid of 67,600 vertices (an edge key a * n + b past 2^31) whose UVs are cut along
    one column: with its seams respected, no chart crosses the cut; without, one chart is the grid."""
    from uvtool.mesh import UVSet

    k = 260
    i, j = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
    V = np.stack([i.ravel(), j.ravel(), np.zeros(k * k)], 1) / k
    i, j = np.meshgrid(np.arange(k - 1), np.arange(k - 1), indexing="ij")
    a = (i * k + j).ravel()
    F = np.concatenate([np.stack([a, a + k, a + k + 1], 1), np.stack([a, a + k + 1, a + 1], 1)])
    right = V[F].mean(axis=1)[:, 0] > 0.5
    uv = UVSet(np.vstack([V[:, :2], V[:, :2] + [2.0, 0.0]]), F + len(V) * right[:, None])
    for respect in (True, False):
        cs = charts.segment(V, F, 66.0, uv=uv, respect_seams=respect)
        crossing = np.intersect1d(cs.labels[right], cs.labels[~right])
        assert (len(crossing) == 0) if respect else (cs.count == 1)


def test_chart_areas_are_each_charts_numpy_sum_bit_for_bit():
    """Charts of 0 to 600 faces (numpy's pairwise sum splits past 128 and unrolls by 8), faces
    in any order: every sum the very float ``area[faces].sum()`` gives."""
    rng = np.random.default_rng(7)
    area = rng.random(5000) * 10.0 ** rng.integers(-6, 3, 5000)
    meshes = []
    for n in [0, 1, 7, 8, 9, 127, 128, 129, 300, 600] + list(rng.integers(1, 40, 30)):
        faces = rng.choice(len(area), int(n), replace=False)
        meshes.append(charts.ChartMesh(np.zeros((0, 3)), np.zeros((int(n), 3), np.int64), faces, np.zeros(0, np.int64)))
    got = charts.chart_areas(meshes, area)
    assert [float(g) for g in got] == [float(area[m.faces].sum()) for m in meshes]
    assert len(charts.chart_areas([], area)) == 0


def test_distinct_rows_by_identity():
    from uvtool.unwrapping.chart_shapes import distinct

    a, b, c = np.zeros(3), np.zeros(3), np.ones(3)  # a and b are equal but not the same object
    first, inverse = distinct([a, b, a, c, b, a])
    assert first == [0, 1, 3] and inverse.tolist() == [0, 1, 0, 2, 1, 0]
    first, inverse = distinct([a, a, a], [b, c, b])  # rows compared on every column
    assert first == [0, 1] and inverse.tolist() == [0, 1, 0]
