"""Vertex normals and MikkTSpace tangents: hand-computed frames and agreement
with the reference implementation (mikktspace-wasm)."""

from __future__ import annotations

import numpy as np
import pytest

from uvtool.io import read_mesh
from uvtool.texture.tangents import mikktspace, vertex_normals

from conftest import corpus_file


def test_vertex_normals_of_a_cube_corner_are_the_diagonal(cube):
    N = vertex_normals(cube.V, cube.F)
    c = cube.V - cube.V.mean(axis=0)
    np.testing.assert_allclose(N, c / np.linalg.norm(c, axis=1, keepdims=True), atol=1e-12)


def test_planar_square_has_tangent_x_and_sign_plus(square):
    uv = square.uv(0)
    N = np.tile([0.0, 0.0, 1.0], (len(square.V), 1))
    T, FT = mikktspace(square.V, square.F, N, square.F, uv.UV, uv.FUV)
    np.testing.assert_allclose(T[FT.ravel()], np.tile([1.0, 0.0, 0.0, 1.0], (FT.size, 1)), atol=1e-12)


def test_mirrored_and_rotated_layouts():
    # One triangle in the XY plane; u along -x (mirrored) gives tangent -x and w = -1;
    # UVs rotated by 90 degrees (u along +y) give tangent +y and w = +1.
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    F = np.array([[0, 1, 2]])
    N = np.tile([0.0, 0, 1], (3, 1))
    T, FT = mikktspace(V, F, N, F, np.array([[1.0, 0], [0, 0], [1, 1]]), F)
    np.testing.assert_allclose(T[FT[0]], [[-1, 0, 0, -1]] * 3, atol=1e-12)
    T, FT = mikktspace(V, F, N, F, np.array([[0.0, 0], [0, -1], [1, 0]]), F)
    np.testing.assert_allclose(T[FT[0]], [[0, 1, 0, 1]] * 3, atol=1e-12)


def test_opposite_orientations_at_one_vertex_get_two_frames():
    # Two faces share all three corner indices of a vertex but one is mirrored in UV.
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0]])
    F = np.array([[0, 1, 2], [0, 2, 3]])
    UV = np.array([[0.0, 0], [1, 0], [0, 1], [1, 0]])  # face 1 maps x -> -u: mirrored
    N = np.tile([0.0, 0, 1], (4, 1))
    T, FT = mikktspace(V, F, N, F, UV, F)
    assert FT[0, 0] != FT[1, 0] and T[FT[0, 0], 3] == 1 and T[FT[1, 0], 3] == -1


def test_degenerate_uv_face_gets_a_unit_perpendicular_tangent():
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    F = np.array([[0, 1, 2]])
    N = np.tile([0.0, 0, 1], (3, 1))
    T, FT = mikktspace(V, F, N, F, np.zeros((3, 2)), F)
    np.testing.assert_allclose(np.linalg.norm(T[:, :3], axis=1), 1)
    np.testing.assert_allclose(T[:, :3] @ [0, 0, 1], 0, atol=1e-12)


@pytest.mark.parametrize("name", ["spot_triangulated.obj", "fuze.obj"])
def test_agrees_with_the_reference_implementation(corpus, mikktspace_ref, name):
    m = read_mesh(corpus_file(name))
    uv = m.uv(0)
    if m.N is None:
        N, FN = vertex_normals(m.V, m.F), m.F
    else:
        N, FN = m.N, m.FN
    N = N / np.linalg.norm(N, axis=1, keepdims=True)
    T, FT = mikktspace(m.V, m.F, N, FN, uv.UV, uv.FUV)
    ref = mikktspace_ref(m.V[m.F].reshape(-1, 3), N[FN].reshape(-1, 3), uv.UV[uv.FUV].reshape(-1, 2))
    ours = T[FT.ravel()]
    # Compare corners of faces with a proper UV and 3D area (the reference fills degenerate ones from neighbours).
    P, W = m.V[m.F], uv.UV[uv.FUV]
    a3 = np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1)
    e1, e2 = W[:, 1] - W[:, 0], W[:, 2] - W[:, 0]
    a2 = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    good = np.repeat((a3 > 1e-6 * np.median(a3)) & (a2 > 1e-6 * np.median(a2)), 3)
    assert good.mean() > 0.99
    np.testing.assert_array_equal(ours[good, 3], ref[good, 3])
    cos = np.sum(ours[good, :3] * ref[good, :3], axis=1)
    assert cos.min() > 0.9999, np.sort(cos)[:10]


def test_frames_are_reused_only_for_equal_inputs(square):
    """The writer asks for the frames a bake computed: equal arrays give the very same
    (read-only) result; any difference recomputes."""
    uv = square.uv(0)
    N = np.tile([0.0, 0.0, 1.0], (len(square.V), 1))
    T1, FT1 = mikktspace(square.V, square.F, N, square.F, uv.UV, uv.FUV)
    T2, FT2 = mikktspace(square.V.copy(), square.F.copy(), N.copy(), square.F.copy(), uv.UV.copy(), uv.FUV.copy())
    assert T2 is T1 and FT2 is FT1 and not T1.flags.writeable
    T3, _ = mikktspace(square.V, square.F, N, square.F, uv.UV * [-1.0, 1.0], uv.FUV)  # mirrored: w = -1
    assert T3 is not T1 and (T3[:, 3] == -1).all() and (T1[:, 3] == 1).all()


def test_frames_do_not_depend_on_how_the_passes_are_split(monkeypatch):
    """The passes over faces, vertices, half-edges and groups are split over the threads
    (each group summed by one thread, corners in order; each vertex's normal and corner
    joins by one thread): uneven splits into many ranges give the very same normals and
    frames as one range. The mesh has a hub (a fan of 60 faces, longer
    rows than SHORT_ROW), a UV seam, mirrored faces and faces of zero UV area."""
    import uvtool.texture.tangents as tangents

    k = 60
    ring = np.column_stack([np.cos(np.linspace(0, 2 * np.pi, k, endpoint=False)),
                            np.sin(np.linspace(0, 2 * np.pi, k, endpoint=False)), np.zeros(k)])
    V = np.vstack([[0.0, 0.0, 0.3], ring])
    F = np.array([[0, 1 + i, 1 + (i + 1) % k] for i in range(k)])
    UV = np.vstack([[0.5, 0.5], 0.5 + 0.4 * ring[:, :2], 0.5 + 0.4 * ring[:1, :2]])  # one seam corner
    FUV = F.copy()
    FUV[-1, 2] = k + 1
    UV[5] = UV[4]  # a face with zero UV area
    UV[31:41, 0] = 1.0 - UV[31:41, 0]  # some faces mirrored
    N = np.asarray(tangents.vertex_normals(V, F))
    one = tangents._mikktspace(V, F, N, F, UV, FUV)

    def split(rows, fn, least=1):
        bounds = sorted({0, rows, *np.random.default_rng(rows).integers(0, rows + 1, 6).tolist()})
        for lo, hi in zip(bounds[:-1], bounds[1:]):
            fn(lo, hi)

    monkeypatch.setattr(tangents, "over_rows", split)
    np.testing.assert_array_equal(tangents.vertex_normals(V, F), N)
    many = tangents._mikktspace(V, F, N, F, UV, FUV)
    assert (one[0][:, 3] == -1).any() and (one[0][:, 3] == 1).any()
    np.testing.assert_array_equal(many[0], one[0])
    np.testing.assert_array_equal(many[1], one[1])
