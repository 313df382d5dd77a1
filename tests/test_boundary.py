"""Boundary loops and edges of a chart (uvtool.unwrapping.boundary), by hand and against libigl,
and packing by outlines giving the very placements of packing by triangles."""

import igl
import numpy as np
import pytest

from uvtool.unwrapping.boundary import boundary_edges, boundary_loop


def _rotation_of(loop, expected):
    loop, expected = list(loop), list(expected)
    return len(loop) == len(expected) and any(loop == expected[k:] + expected[:k] for k in range(len(expected)))


def _grid(n, hole=None):
    """Faces of an n x n grid of squares (vertex i + (n + 1) j), counter-clockwise, without square ``hole``."""
    F = []
    for j in range(n):
        for i in range(n):
            if (i, j) == hole:
                continue
            a, b, c, d = i + (n + 1) * j, i + 1 + (n + 1) * j, i + 1 + (n + 1) * (j + 1), i + (n + 1) * (j + 1)
            F += [[a, b, c], [a, c, d]]
    return np.array(F)


def test_fan_loop_runs_round_the_rim_in_the_faces_orientation():
    F = np.array([[0, i, i % 6 + 1] for i in range(1, 7)])  # half-edges i -> i + 1 on the rim
    assert _rotation_of(boundary_loop(F), [1, 2, 3, 4, 5, 6])
    assert sorted(map(tuple, boundary_edges(F))) == [(i, i % 6 + 1) for i in range(1, 7)]


def test_the_longest_loop_of_a_grid_with_a_hole_is_its_rim():
    """A 3x3 grid with the middle square cut out: a rim of 12 vertices, a hole of 4."""
    F = _grid(3, hole=(1, 1))
    rim = [0, 1, 2, 3, 7, 11, 15, 14, 13, 12, 8, 4]  # counter-clockwise, as the faces run
    assert _rotation_of(boundary_loop(F), rim)
    assert len(boundary_edges(F)) == 12 + 4


def test_closed_and_empty_meshes_have_no_loop():
    tetrahedron = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    assert len(boundary_loop(tetrahedron)) == 0 and len(boundary_edges(tetrahedron)) == 0
    assert len(boundary_loop(np.zeros((0, 3), int))) == 0


def test_a_pinched_boundary_is_walked_through_the_pinch():
    """Two triangles sharing vertex 0 only: one walk of six half-edges, vertex 0 on it twice."""
    loop = boundary_loop(np.array([[0, 1, 2], [0, 3, 4]]))
    assert len(loop) == 6 and list(loop).count(0) == 2
    assert _rotation_of(loop, [0, 1, 2, 0, 3, 4])


@pytest.mark.parametrize("cut", [0.2, 0.6])
def test_loop_matches_libigl_on_sphere_caps_with_a_slot(cut):
    import trimesh

    s = trimesh.creation.icosphere(5)
    V, F = np.asarray(s.vertices), np.asarray(s.faces)
    c = V[F].mean(axis=1)
    F = F[(c[:, 2] > cut) & ~((np.abs(c[:, 0]) < 0.05) & (c[:, 2] > cut + 0.1))]  # a cap with a slot in it
    used, F = np.unique(F, return_inverse=True)
    F = F.reshape(-1, 3)
    ours, theirs = boundary_loop(F), igl.boundary_loop(F)
    assert sorted(ours) == sorted(theirs)
    edges = {tuple(e) for e in boundary_edges(F)}
    assert all((ours[i], ours[(i + 1) % len(ours)]) in edges for i in range(len(ours)))


def test_packing_by_outlines_places_charts_exactly_as_packing_by_triangles():
    """A one-to-one chart's texel extent in every column and row is its outline's."""
    from uvtool.seams import uv_charts
    from uvtool.connectivity import topology
    from uvtool.io import read_mesh
    from uvtool.unwrapping import unwrap
    from uvtool.unwrapping.pack import pack_charts

    from conftest import DATA

    m = unwrap(read_mesh(str(DATA / "spot.obj")), "auto", measure=False).mesh
    uv = m.uv(0)
    c = uv_charts(topology(m), uv)
    charts = []
    for k in range(c.count):
        faces = np.flatnonzero(c.labels == k)
        used, local = np.unique(uv.FUV[faces], return_inverse=True)
        charts.append((uv.UV[used], local.reshape(-1, 3), float(len(faces))))
    full = pack_charts(charts, resolution=256, padding=2)
    outline = pack_charts(charts, resolution=256, padding=2, one_to_one=True)
    assert full.texels_per_unit == outline.texels_per_unit
    assert all(np.array_equal(a, b) for a, b in zip(full.uv, outline.uv, strict=True))


def test_charts_of_no_uv_area_are_packed_inside_the_texture_apart_from_the_others():
    """A degenerate face folded onto itself (two corners on one UV: no boundary half-edge) and a
    point pack by their faces: inside [0,1]^2 and outside every other chart's texels (their
    outlines were empty and they landed 2^40 texels below the texture, taking a box with one
    collapsed edge from our charts to xatlas)."""
    from uvtool.unwrapping.pack import pack_charts

    square = (np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float), np.array([[0, 1, 2], [0, 2, 3]]), 1.0)
    folded = (np.array([[0.0, 0.0], [0.5, 0.0]]), np.array([[0, 1, 0]]), 0.0)
    point = (np.array([[0.3, 0.3]]), np.array([[0, 0, 0]]), 0.0)
    packed = pack_charts([square, folded, point, square], resolution=64, padding=2, one_to_one=True)
    for uv in packed.uv:
        assert np.isfinite(uv).all() and (uv >= 0).all() and (uv <= 1).all()
    a, b = packed.uv[0], packed.uv[3]
    for small in packed.uv[1:3]:  # at least the padding (2 texels) from both squares' boxes
        for sq in (a, b):
            gap = np.maximum(sq.min(axis=0) - small.max(axis=0), small.min(axis=0) - sq.max(axis=0)).max() * 64
            assert gap >= 2 - 1e-9


def test_a_box_with_a_collapsed_edge_gets_our_charts():
    import trimesh

    from uvtool import Mesh
    from uvtool.unwrapping import unwrap

    b = trimesh.creation.box()
    V = np.asarray(b.vertices).copy()
    V[1] = V[0]  # two faces degenerate
    r = unwrap(Mesh(V, np.asarray(b.faces)), "auto").report
    assert r["unwrap"]["chosen"] == "auto-charts"
    assert r["injectivity"]["flipped_faces"] == 0 and r["injectivity"]["overlapping_face_pairs"] == 0


def test_many_tiny_charts_warn_that_the_gaps_take_the_texture():
    """200 unit squares at 128 texels with padding 2: a few texels each, the gaps around them
    take much of the texture: a warning naming --resolution and --padding; at 1024, none."""
    import warnings

    from uvtool.errors import UVToolWarning
    from uvtool.unwrapping.pack import pack_charts

    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    charts = [(square.copy(), np.array([[0, 1, 2], [0, 2, 3]]), 1.0) for _ in range(200)]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        pack_charts(charts, resolution=128, padding=2, one_to_one=True)
        gaps = [str(w.message) for w in caught if issubclass(w.category, UVToolWarning)]
    assert len(gaps) == 1 and "--resolution" in gaps[0] and "--padding" in gaps[0] and "200 charts" in gaps[0]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        pack_charts(charts, resolution=1024, padding=2, one_to_one=True)
    assert not [w for w in caught if issubclass(w.category, UVToolWarning)]


def _random_fans(rng, count: int, most_faces: int):
    """``count`` fans (UV, F) of 1 to ``most_faces`` faces at any offset and scale; every 17th
    on a line (min_box's own fallback), every 23rd on a point."""
    for k in range(count):
        q = int(rng.integers(1, most_faces))
        UV = rng.random((q + 2, 2)) * rng.choice([1e-4, 1.0, 1e4]) + rng.normal(size=2) * 100
        if k % 17 == 0:
            UV[:, 1] = 2 * UV[:, 0]
        if k % 23 == 0:
            UV[:] = UV[0]
        yield UV, np.column_stack([np.zeros(q, np.int64), np.arange(1, q + 1), np.arange(2, q + 2)])


def test_the_charts_prepared_in_one_pass_are_the_per_chart_numpy_steps():
    """pack._shapes (one numba pass over all charts) gives, chart by chart, what the numpy
    steps give: moved to the origin, turned by min_box's angle, scaled to UV area = 3D area,
    as boundary edges (a, b, b) or as faces (charts of no UV area, or without a boundary, give
    their faces either way); on random fans, single faces, line-like and point-like charts,
    with and without turning."""
    from uvtool.geometry import double_areas
    from uvtool.unwrapping.chart_shapes import min_box, turned
    from uvtool.unwrapping.pack import _shapes

    rng = np.random.default_rng(6)
    charts = [(UV, F, float(rng.choice([0.0, rng.random() * 5]))) for UV, F in _random_fans(rng, 300, 30)]
    for rotate in (True, False):
        for one_to_one in (True, False):
            P, F, p_off, f_off, sizes = _shapes(charts, rotate, one_to_one)
            for k, (UV, Fk, area3d) in enumerate(charts):
                Q = UV - UV.min(axis=0)
                if rotate:
                    Q = turned(Q, min_box(Q)[0])
                uv_area = float(np.abs(double_areas(Q, Fk)).sum()) / 2
                density = np.sqrt(area3d / uv_area) if uv_area > 0 and area3d > 0 else 1.0
                outline = boundary_edges(Fk)[:, [0, 1, 1]] if one_to_one and uv_area > 0 else Fk
                want_F = outline if len(outline) else Fk
                want_P = (Q - Q.min(axis=0)) * density
                np.testing.assert_array_equal(P[p_off[k]:p_off[k + 1]], want_P)
                np.testing.assert_array_equal(F[f_off[k]:f_off[k + 1]], want_F)
                np.testing.assert_array_equal(sizes[k], want_P.max(axis=0))


def test_the_cut_measures_in_one_pass_are_the_per_chart_numpy_steps():
    """cuts._measures (UV area, min_box, turned extent of every chart, a few numba passes) is
    what the numpy steps give chart by chart, on fans at any offset and scale and line-like
    charts (min_box's own fallback)."""
    from types import SimpleNamespace

    from uvtool.geometry import double_areas
    from uvtool.unwrapping.cuts import CUT_MIN_FACES, _measures
    from uvtool.unwrapping.chart_shapes import min_box, turned

    charts = [(SimpleNamespace(F=F), UV) for UV, F in _random_fans(np.random.default_rng(10), 200, 60)]
    got = _measures(charts)
    assert len(got) == sum(len(c.F) >= CUT_MIN_FACES for c, _ in charts)
    for chart, UV in charts:
        if len(chart.F) < CUT_MIN_FACES:
            continue
        a2, angle, box, extent = got[id(chart)]
        assert a2 == float(np.abs(double_areas(UV, chart.F)).sum()) / 2
        assert (angle, box) == min_box(UV)
        np.testing.assert_array_equal(extent, np.ptp(turned(UV, angle), axis=0))


def test_charts_that_cannot_fit_name_what_to_change():
    """300 squares at 64 texels: with mip-safe level 3 each needs its own 8x8 block and a free
    block around it (an 8x8 grid of blocks): the error names the mip-safe level as well."""
    from uvtool.errors import MeshDataError
    from uvtool.unwrapping.pack import pack_charts

    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    charts = [(square.copy(), np.array([[0, 1, 2], [0, 2, 3]]), 1.0) for _ in range(300)]
    with pytest.raises(MeshDataError, match="mip-safe level 3 .*8x8 blocks.* or the mip-safe level"):
        pack_charts(charts, resolution=64, padding=2, mip_safe=3, one_to_one=True)
    with pytest.raises(MeshDataError, match=r"padding 2; raise the resolution or lower the padding$"):
        pack_charts(charts * 30, resolution=16, padding=2, one_to_one=True)
    # A padding that leaves no texel inside the border inset (half of it each side): named, not a numpy error.
    with pytest.raises(MeshDataError, match="padding 256 leaves no room in a 64x64 texture"):
        pack_charts(charts[:3], resolution=64, padding=256)
    with pytest.raises(MeshDataError, match="padding 8 and mip-safe level 3 .* leaves no room"):
        pack_charts(charts[:3], resolution=16, padding=8, mip_safe=3)

