"""Projections with exact answers: similarity, conformality, the OpenGL cube table,
the spherical area law, no folds after splitting, and bad input."""

import math

import numpy as np
import pytest
import trimesh

from uvtool import MeshDataError, topology
from uvtool.projection import methods as proj
from uvtool.geometry import double_areas


def sphere(subdiv=4):
    s = trimesh.creation.icosphere(subdivisions=subdiv)
    return np.asarray(s.vertices), np.asarray(s.faces, dtype=np.int64)


def uv_sphere(rows=24, cols=48):
    s = trimesh.creation.uv_sphere(radius=1.0, count=[rows, cols])  # poles on z
    return np.asarray(s.vertices), np.asarray(s.faces, dtype=np.int64)


def open_cylinder(r=0.7, h=2.0, sections=64, rings=8):
    ang = 2 * np.pi * np.arange(sections) / sections
    z = np.linspace(0, h, rings + 1)
    V = np.array([[r * np.cos(a), r * np.sin(a), zz] for zz in z for a in ang])
    F = []
    for i in range(rings):
        for j in range(sections):
            a, b = i * sections + j, i * sections + (j + 1) % sections
            F += [[a, b, b + sections], [a, b + sections, a + sections]]
    return V, np.array(F)


def jacobian_singular_values(V, F, UV, FUV):
    """Per face s1 >= s2 of the map surface -> UV, from each face's local 2D frame."""
    P = V[F]
    e1, e2 = P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]
    x = e1 / np.linalg.norm(e1, axis=1, keepdims=True)
    n = np.cross(e1, e2)
    y = np.cross(n / np.linalg.norm(n, axis=1, keepdims=True), x)
    X = np.stack([np.stack([(e1 * x).sum(1), (e1 * y).sum(1)], 1), np.stack([(e2 * x).sum(1), (e2 * y).sum(1)], 1)], 2)
    T = UV[FUV]
    U = np.stack([T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]], 2)
    J = U @ np.linalg.inv(X)
    return np.linalg.svd(J, compute_uv=False)


def test_planar_map_of_a_plane_is_a_similarity():
    rng = np.random.default_rng(0)
    # A flat mesh in a tilted plane, random triangulation of random points.
    pts = rng.random((40, 2))
    from scipy.spatial import Delaunay

    F = Delaunay(pts).simplices.astype(np.int64)
    R, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    V = np.column_stack([pts, np.zeros(40)]) @ R.T + [3, -1, 2]
    p = proj.planar(V, F, axis="auto")
    s = jacobian_singular_values(V, F, p.uv.UV, p.uv.FUV)
    np.testing.assert_allclose(s, 1.0, atol=1e-9)  # isometry: world units kept
    # Distances between any two vertices are kept.
    D3 = np.linalg.norm(V[:, None] - V[None], axis=2)
    D2 = np.linalg.norm(p.uv.UV[:, None] - p.uv.UV[None], axis=2)
    np.testing.assert_allclose(D2, D3, atol=1e-9)
    assert (double_areas(p.uv.UV, F) > 0).sum() in (0, len(F))  # one orientation throughout


def test_planar_axis_conventions():
    V = np.array([[1.0, 2.0, 3.0]])
    F = np.zeros((1, 3), dtype=np.int64)
    assert proj.planar(V, F, axis="z").uv.UV.tolist() == [[1.0, 2.0]]
    assert proj.planar(V, F, axis="y").uv.UV.tolist() == [[1.0, -3.0]]  # top view: u = x, v = -z
    np.testing.assert_allclose(proj.planar(V, F, axis="x").uv.UV, [[-3.0, 2.0]])  # seen from +x: u = -z
    np.testing.assert_allclose(proj.planar(V, F, axis="z", up="x").uv.UV, [[-2.0, 1.0]])


def test_cylindrical_map_of_a_cylinder_is_conformal():
    V, F = open_cylinder()
    p = proj.cylindrical(V, F, axis="z")
    s = jacobian_singular_values(V, F, p.uv.UV, p.uv.FUV)
    # Scaled by the radius the map is an isometry of the unrolled cylinder up to
    # the chord/arc ratio of the 64-gon: s1/s2 = 1 within that.
    chord = 2 * math.sin(math.pi / 64) / (2 * math.pi / 64)
    np.testing.assert_allclose(s[:, 0] / s[:, 1], 1 / chord, rtol=1e-9)
    np.testing.assert_allclose(s * 2 * np.pi * 0.7, [[1 / chord, 1]] * len(F), rtol=1e-9)
    assert p.params["radius"] == pytest.approx(0.7)
    assert (double_areas(p.uv.UV, p.uv.FUV) > 0).all()


def test_cylindrical_auto_axis_finds_the_long_axis():
    V, F = open_cylinder(r=0.5, h=4.0)
    p = proj.cylindrical(V, F)
    assert abs(abs(p.params["axis"][2]) - 1) < 1e-9


def opengl_table(d):
    """The ARB_texture_cube_map table, written out case by case."""
    rx, ry, rz = d
    ax, ay, az = abs(rx), abs(ry), abs(rz)
    if ax >= ay and ax >= az:
        face, sc, tc, ma = (0, -rz, -ry, ax) if rx > 0 else (1, rz, -ry, ax)
    elif ay >= az:
        face, sc, tc, ma = (2, rx, rz, ay) if ry > 0 else (3, rx, -rz, ay)
    else:
        face, sc, tc, ma = (4, rx, -ry, az) if rz > 0 else (5, -rx, -ry, az)
    return face, ((sc / ma + 1) / 2, (tc / ma + 1) / 2)


def test_cube_coords_match_the_opengl_table():
    from uvtool.projection.cubemap import cube_coords

    axes = np.vstack([np.eye(3), -np.eye(3)])
    face, st = cube_coords(axes)
    assert face.tolist() == [0, 2, 4, 1, 3, 5]
    np.testing.assert_allclose(st, 0.5)
    rng = np.random.default_rng(1)
    d = rng.normal(size=(2000, 3))
    face, st = cube_coords(d)
    for k in range(len(d)):
        f, (s, t) = opengl_table(d[k])
        assert face[k] == f
        assert st[k] == pytest.approx((s, t), abs=1e-12)
    # Corners of a face: +X looking at (1, 1, 1) has sc = -1, tc = -1 -> (0, 0).
    f, st1 = cube_coords(np.array([[1.0, 0.999, 0.999]]))
    assert f[0] == 0 and st1[0] == pytest.approx((0.0005, 0.0005))


def test_cross_layout_is_continuous_across_neighbours():
    from uvtool.projection.cubemap import face_coords, layout_uv

    # A direction on the +Z/+X edge lands on the shared cell border of the cross.
    d = np.array([[1.0, 0.3, 1.0]])
    a = layout_uv(np.array([4]), face_coords(d, np.array([4])), "cross")
    b = layout_uv(np.array([0]), face_coords(d, np.array([0])), "cross")
    np.testing.assert_allclose(a, b, atol=1e-12)
    d = np.array([[0.2, 1.0, 1.0]])  # +Z/+Y edge
    a = layout_uv(np.array([4]), face_coords(d, np.array([4])), "cross")
    b = layout_uv(np.array([2]), face_coords(d, np.array([2])), "cross")
    np.testing.assert_allclose(a, b, atol=1e-12)


def test_cubemap_of_a_sphere_has_six_charts_and_no_folds():
    from uvtool.seams import uv_charts

    V, F = sphere(4)
    p = proj.cubemap(V, F, inset=2 / 1024)
    assert (double_areas(p.uv.UV, p.uv.FUV) > 0).all()
    assert uv_charts(topology(V, F), p.uv).count == 6
    # Triangles across a cube edge overhang their cell by at most about one triangle.
    assert p.uv.UV.min() >= -0.03 and p.uv.UV.max() <= 1.03
    assert 0 < p.overhang_faces < len(F) // 10


def test_cubemap_clamps_and_counts_corners_behind_their_cube_face():
    """A square through the centre (the corpus's double_sided.obj): each triangle takes
    -X (its centroid's major axis; ties go to x), and its corner at x = +1 is a right
    angle or more from -X's axis: no projection on -X reaches it. It used to land at
    u ~ 1.6e11; it is clamped to the cell's border and counted."""
    assert proj.cubemap(*sphere(3)).behind_cube_face == 0
    V = np.array([[-1.0, 0.0, 1.0], [1.0, 0.0, 1.0], [-1.0, 0.0, -1.0], [1.0, 0.0, -1.0]])
    F = np.array([[2, 1, 0], [2, 3, 1]])
    p = proj.cubemap(V, F, center=(0.0, 0.0, 0.0))
    assert p.behind_cube_face == 2 and "right angle" in p.notes[0]
    W = p.uv.UV[p.uv.FUV]
    # Face 0, on -X (3x2 layout: column 1, top row): (-1, 0, -1) has sc = z = -1, tc = -y = 0,
    # ma = 1 -> (s, t) = (0, 0.5) -> (u, v) = ((1 + 0) / 3, 1 - 0.5 / 2); (1, 0, 1) is behind
    # (ma = -1): s = clip(+inf) = 1, t = 0.5 -> (2 / 3, 0.75); (-1, 0, 1): sc = 1, ma = 1 -> (2 / 3, 0.75).
    np.testing.assert_allclose(W[0], [[1 / 3, 0.75], [2 / 3, 0.75], [2 / 3, 0.75]], atol=1e-12)
    assert np.isfinite(p.uv.UV).all() and 0.0 <= p.uv.UV.min() and p.uv.UV.max() <= 1.0


def test_spherical_area_law():
    """Equirectangular: A_uv / A_3d is proportional to 1 / cos(latitude)."""
    V, F = sphere(5)
    p = proj.spherical(V, F, center=(0, 0, 0), axis="z")
    a3 = double_areas(V, F)
    auv = double_areas(p.uv.UV, p.uv.FUV)
    c = V[F].mean(axis=1)
    lat = np.arcsin(c[:, 2] / np.linalg.norm(c, axis=1))
    keep = np.abs(lat) < np.radians(50)  # away from the poles, where faces are large in latitude
    ratio = (a3 / auv)[keep] / np.cos(lat[keep])
    # Analytically 2 pi^2 (uv area 1 over 4 pi) for an exact sphere: faces are flat, so within 1%.
    np.testing.assert_allclose(ratio, 2 * np.pi**2, rtol=1e-2)


@pytest.mark.parametrize("make, axis", [(sphere, "z"), (sphere, "y"), (uv_sphere, "z")])
def test_split_spherical_map_of_a_closed_sphere_never_folds(make, axis):
    V, F = make()
    p = proj.spherical(V, F, center=(0, 0, 0), axis=axis)
    area = double_areas(p.uv.UV, p.uv.FUV)
    C = p.uv.corners()
    span = C[:, :, 0].max(axis=1) - C[:, :, 0].min(axis=1)
    if make is uv_sphere:  # poles are vertices: every triangle can be unfolded
        assert (area > 0).all()
    else:  # an icosphere's pole may sit inside a triangle, which must wrap around it
        assert (area <= 0).sum() <= 2
    assert (span < 0.5).all()  # no triangle spans the cut
    raw = proj.spherical(V, F, center=(0, 0, 0), axis=axis, split=False)
    assert (double_areas(raw.uv.UV, raw.uv.FUV) <= 0).sum() > 0  # the raw map folds at the cut


def test_wrap_case_167e_to_179w():
    # A triangle from 167E to 179W straddles the cut (u 0.964 .. 1.003 after the shift).
    lon = np.radians([167.0, -179.0, 173.0])
    lat = np.radians([0.0, 0.0, 10.0])
    # About z, longitude is measured from +x towards +y; the cut is at -x (180 degrees).
    V = np.column_stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)])
    V = np.vstack([V, [[0, 0, -1.0]]])  # a fourth vertex so the centre stays at 0
    F = np.array([[0, 1, 2]])
    p = proj.spherical(V, F, center=(0, 0, 0), axis="z")
    u = p.uv.corners()[0, :, 0]
    assert u.max() - u.min() == pytest.approx(14 / 360)
    assert u.tolist() == pytest.approx([(167 + 180) / 360, 1 + 1 / 360, (173 + 180) / 360])


def test_pole_corners_take_their_faces_longitude():
    V, F = uv_sphere(8, 16)
    p = proj.spherical(V, F, center=(0, 0, 0), axis="z")
    assert p.pole_corners > 0
    C = p.uv.corners()
    pole = np.isclose(np.abs(V[F][:, :, 2]), 1.0)
    for f in np.flatnonzero(pole.any(axis=1)):
        others = C[f, ~pole[f], 0]
        assert C[f, pole[f], 0] == pytest.approx(others.mean())


def test_box_projection_sides():
    from uvtool.seams import uv_charts

    b = trimesh.creation.box()
    V, F = np.asarray(b.vertices), np.asarray(b.faces, dtype=np.int64)
    p = proj.box(V, F)
    assert (double_areas(p.uv.UV, p.uv.FUV) > 0).all()  # no side is mirrored
    assert uv_charts(topology(V, F), p.uv).count == 6
    assert len(p.uv.UV) == 24


def test_projective_camera():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 5.0]])
    F = np.array([[0, 1, 2], [0, 1, 3]])
    p = proj.projective(V, F, eye=(0, 0, 2), target=(0, 0, 0), fov=90)
    # tan(45) = 1: x=1 at depth 2 -> ndc 0.5 -> u 0.75.
    np.testing.assert_allclose(p.uv.UV[:3], [[0.5, 0.5], [0.75, 0.5], [0.5, 0.75]])
    assert p.behind_camera == 1 and np.isfinite(p.uv.UV).all()
    assert 0 <= p.uv.UV[3].min() and p.uv.UV[3].max() <= 1


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda V, F: proj.planar(V, F, axis="0,0,0"), "non-zero"),
        (lambda V, F: proj.planar(V, F, axis="w"), "x, y, z"),
        (lambda V, F: proj.planar(V, F, axis="z", up="z"), "parallel"),
        (lambda V, F: proj.spherical(V * [0, 0, 1], F, axis="z"), "on the axis"),
        (lambda V, F: proj.cylindrical(V * [0, 0, 1], F, axis="z"), "on the axis"),
        (lambda V, F: proj.projective(V, F, eye=(0, 0, 1), target=(0, 0, 1)), "same point"),
        (lambda V, F: proj.projective(V, F, eye=(0, 0, 1), target=(0, 0, 0), fov=180), "fov"),
        (lambda V, F: proj.projective(V, F, eye=(0, 0, 1), target=(0, 0, 0), up="z"), "parallel"),
    ],
)
def test_bad_parameters(call, message):
    V, F = sphere(1)
    with pytest.raises(MeshDataError, match=message):
        call(V, F)


@pytest.mark.parametrize("method", ["planar", "spherical", "cylindrical", "cubemap", "box"])
def test_zero_area_faces_and_points_at_the_centre_stay_finite(method):
    V = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    F = np.array([[0, 1, 2], [1, 3, 4], [0, 0, 3]])
    fn = getattr(proj, method)
    kwargs = {"center": (0, 0, 0)} if method in ("spherical", "cylindrical", "cubemap") else {}
    if method == "cylindrical":
        kwargs["axis"] = "z"
    p = fn(V, F, **kwargs)
    assert np.isfinite(p.uv.UV).all()


def test_faces_pierced_by_the_axis_are_counted_and_named():
    """A triangle around the y axis (corners at 0, 120, 240 degrees) is pierced; one beside it is not;
    one with a corner on the axis is a pole face, not pierced."""
    c, s = np.cos(np.radians([0, 120, 240])), np.sin(np.radians([0, 120, 240]))
    around = np.column_stack([c, np.zeros(3), s])
    beside = around + [3.0, 0.0, 0.0]
    touching = np.array([[0.0, 0.5, 0.0], [1.0, 0.5, 0.0], [1.0, 0.5, 1.0]])
    V = np.vstack([around, beside, touching])
    F = np.array([[0, 1, 2], [3, 4, 5], [6, 7, 8]])
    for method in (proj.spherical, proj.cylindrical):
        p = method(V, F, center=[0.0, 0.0, 0.0], axis="y")
        assert p.pierced_faces == 1
        assert any("pierced by the axis" in n for n in p.notes)
