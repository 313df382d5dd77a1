"""Baking: rasterisation, procedural textures, gutters and mips with exact answers."""

import json

import numpy as np
import pytest

from uvtool import Mesh, UVSet
from uvtool.texture import procedural
from uvtool.texture.baker import bake_image as bake
from uvtool.texture.mips import dilate, leaks_per_level, linear_to_srgb, mip_chain, srgb_to_linear
from uvtool.texture.raster import rasterize

from conftest import DATA, assert_valid_gltf, grid, run_cli


def unit_square(n=4):
    """The unit square in z=0 with identity UVs."""
    V, F = grid(n)
    return Mesh(V, F, (UVSet(V[:, :2].copy(), F),))


def test_rasterize_covers_the_unit_square_once():
    m = unit_square()
    s = rasterize(m.uv_sets[0].UV, m.uv_sets[0].FUV, 32, 32, samples=4)
    assert (s.face >= 0).all()
    # Surface points reproduce texel-sample positions; row 0 is the top (v = 1).
    P = s.interpolate(m.V, m.F).reshape(32, 32, 4, 3)
    assert P[0, 0, 0, :2] == pytest.approx([0.25 / 32, 1 - 0.25 / 32])
    assert P[31, 31, 3, :2] == pytest.approx([1 - 0.25 / 32, 0.25 / 32])


def sliver_fan(k=300, seed=5):
    """UV corners (k, 3, 2) of slivers from a hub at (0.5, 0.5) to a circle: faces whose
    boxes are far wider than the texels they cover (a fan-triangulated cap)."""
    t = np.sort(np.random.default_rng(seed).random(k)) * 2 * np.pi
    rim = lambda a: 0.5 + 0.45 * np.stack([np.cos(a), np.sin(a)], axis=1)  # noqa: E731
    return np.stack([np.full((k, 2), 0.5), rim(t), rim(np.roll(t, -1))], axis=1)


def test_slivers_are_drawn_on_exactly_the_samples_inside_them():
    """Every sample of a 48x48 texture with 4 samples a texel against every sliver of a fan
    (numpy, the same inside test): the face drawn last that covers it, or none."""
    T = sliver_fan()
    W = H = 48
    s = rasterize(T.reshape(-1, 2), np.arange(3 * len(T)).reshape(-1, 3), W, H, samples=4)
    j, i, b, a = np.meshgrid(np.arange(H), np.arange(W), np.arange(2), np.arange(2), indexing="ij")
    px, py = (i + (a + 0.5) / 2).ravel(), (j + (b + 0.5) / 2).ravel()
    x, y = T[:, :, 0] * W, (1 - T[:, :, 1]) * H  # (k, 3) texel coordinates, row 0 at the top
    area = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (y[:, 1] - y[:, 0]) * (x[:, 2] - x[:, 0])
    w0 = ((x[:, 1, None] - px) * (y[:, 2, None] - py) - (y[:, 1, None] - py) * (x[:, 2, None] - px)) / area[:, None]
    w1 = ((x[:, 2, None] - px) * (y[:, 0, None] - py) - (y[:, 2, None] - py) * (x[:, 0, None] - px)) / area[:, None]
    tol = -1e-12 * np.abs(area)[:, None]
    inside = (w0 * np.abs(area)[:, None] >= tol) & (w1 * np.abs(area)[:, None] >= tol) & \
        ((1 - w0 - w1) * np.abs(area)[:, None] >= tol)
    last = np.where(inside.any(axis=0), len(T) - 1 - np.argmax(inside[::-1], axis=0), -1)
    np.testing.assert_array_equal(s.face.ravel(), last)
    assert (last >= 0).mean() > 0.5


def test_faces_stacked_deep_give_what_drawing_them_in_order_gives():
    """Large faces over one another (drawn last first, settled texels linked past): each
    sample's face is the last face over it, ``other`` the face before the last consecutive
    pair of strict claims, barycentrics those of its face, as a plain drawing in order."""
    from uvtool.texture.raster import INSIDE

    rng = np.random.default_rng(9)
    W, H, s = 16, 16, 2
    # Corners on a quarter-texel lattice, some past the edges: many samples lie exactly on an edge
    # (claimed, not strictly inside), where the order of claims decides ``other``.
    T = (rng.integers(-4, 4 * W + 4, (60, 3, 2)) / 4) / [W, H]
    T[:, :, 1] = 1 - T[:, :, 1]
    got = rasterize(T.reshape(-1, 2), np.arange(180).reshape(60, 3), W, H, s * s)
    face, other = np.full((H, W, s * s), -1), np.full((H, W, s * s), -1)
    strict = np.zeros((H, W, s * s), bool)
    bary = np.zeros((H, W, s * s, 3))
    for f in range(60):  # the plain drawing: every sample of every face, in order
        x, y = T[f, :, 0] * W, (1 - T[f, :, 1]) * H
        area = (x[1] - x[0]) * (y[2] - y[0]) - (y[1] - y[0]) * (x[2] - x[0])
        if area == 0:
            continue
        for j in range(H):
            for i in range(W):
                for k in range(s * s):
                    px, py = i + (k % s + 0.5) / s, j + (k // s + 0.5) / s
                    w0 = ((x[1] - px) * (y[2] - py) - (y[1] - py) * (x[2] - px)) / area
                    w1 = ((x[2] - px) * (y[0] - py) - (y[2] - py) * (x[0] - px)) / area
                    w = (w0, w1, 1.0 - w0 - w1)
                    if min(c * abs(area) for c in w) >= -1e-12 * abs(area):
                        inside = min(w) > INSIDE
                        if inside and strict[j, i, k]:
                            other[j, i, k] = face[j, i, k]
                        strict[j, i, k], face[j, i, k], bary[j, i, k] = inside, f, w
    np.testing.assert_array_equal(got.face, face)
    np.testing.assert_array_equal(got.other, other)
    np.testing.assert_array_equal(got.bary[face >= 0], bary[face >= 0])
    assert (other >= 0).mean() > 0.5


def test_rasterizing_in_runs_of_rows_side_by_side_changes_nothing():
    """Overlapping faces (last drawn wins, earlier strict claims kept in ``other``) drawn as
    1, 2, 3 or 7 runs of rows, as the threads split a band, each run drawing every face or
    only those :func:`_band_faces` keeps for it: the same arrays."""
    from uvtool.texture.raster import _band_faces, _raster

    rng = np.random.default_rng(3)
    T = rng.random((400, 1, 2)) + rng.normal(scale=0.05, size=(400, 3, 2))  # small faces, many overlaps
    T[7, 1] = np.nan  # a non-finite face: never drawn, whether kept or not
    results = []
    for chunks, filtered in [(1, False), (1, True), (2, False), (3, True), (7, False), (7, True)]:
        face, other = np.full((37, 64, 4), -1), np.full((37, 64, 4), -1)
        bary, strict = np.zeros((37, 64, 4, 3)), np.zeros((37, 64, 4), dtype=bool)
        cuts = np.linspace(11, 48, chunks + 1).astype(int)
        for a, b in zip(cuts[::-1][1:], cuts[::-1][:-1]):  # the runs in any order: they share no sample
            faces = np.empty(len(T), np.int64)
            faces = faces[:_band_faces(T, 64.0, a, b, faces)] if filtered else np.arange(len(T))
            if filtered:
                assert len(faces) < len(T) * (b - a + 8) / 64
            _raster(T, faces, 64, 64, 2, a, b, 11, face, bary, other, strict, True)
        results.append((face, other, bary))
    assert (results[0][0] >= 0).mean() > 0.5 and (results[0][1] >= 0).any()
    for face, other, bary in results[1:]:
        np.testing.assert_array_equal(face, results[0][0])
        np.testing.assert_array_equal(other, results[0][1])
        np.testing.assert_array_equal(bary, results[0][2])


def test_checker_on_a_planar_square_equals_the_analytic_checker():
    m = unit_square()
    r = bake(m, "checker", size=64, samples=1, padding=0, params={"frequency": 4.0})
    # Texel centres: the analytic checker of cell 1/4 in normalised units (diagonal sqrt 2, centred).
    i, j = np.meshgrid(np.arange(64), np.arange(64))
    x, y = (i + 0.5) / 64, 1 - (j + 0.5) / 64
    px, py = (x - 0.5) / np.sqrt(2), (y - 0.5) / np.sqrt(2)
    parity = (np.floor(px * 4) + np.floor(py * 4)).astype(int) & 1
    expected = np.where(parity[..., None] == 1, 0.9, 0.1)
    assert np.abs(r.image / 255.0 - expected).max() <= 0.5 / 255 + 1e-9


def test_the_png_started_beside_the_mip_chain_is_the_image_s_and_follows_it():
    import dataclasses

    from uvtool.io.images import encode_png

    m = unit_square()
    r = bake(m, "checker", size=64, samples=1, padding=0, png=True)
    assert r.encoding is not None and r.png().data == encode_png(r.image)
    flipped = dataclasses.replace(r, image=np.ascontiguousarray(r.image[::-1]))  # another image: encoded anew
    assert flipped.png().data == encode_png(flipped.image) != r.png().data
    assert bake(m, "checker", size=64, samples=1, padding=0).encoding is None  # not asked: none started


def test_perlin_noise_properties():
    rng = np.random.default_rng(0)
    lattice = rng.integers(-50, 50, (500, 3)).astype(float)
    assert np.abs(procedural.noise(lattice)).max() == 0.0
    P = rng.random((200000, 3)) * 20
    n = procedural.noise(P, seed=3)
    assert n.min() >= -1 and n.max() <= 1 and n.std() > 0.1
    # Continuous: a step of 1e-6 changes the value by O(1e-6).
    assert np.abs(procedural.noise(P + 1e-6, seed=3) - n).max() < 1e-4
    assert not np.allclose(procedural.noise(P, seed=4), n)  # the seed matters
    assert np.abs(procedural.noise(P, fade="hermite") - procedural.noise(P)).max() > 0


def test_noise_is_perlins_reference_improved_noise():
    """Against a transcription of Perlin's reference code (2002): nested hashes of
    the cube's corners, grad()'s branches, trilinear lerps of the fade; numpy over
    points, so it shares no code with the kernel. uvtool picks the direction by
    hash % 12 (the twelve edge midpoints), the reference by hash & 15 (four of
    them twice): the transcription takes uvtool's choice."""
    rng = np.random.default_rng(5)
    P = np.concatenate([rng.random((20000, 3)) * 600 - 300, rng.random((2000, 3)) * 3])
    p = procedural.permutation(7)

    def grad(h, x, y, z):  # the reference's branches
        h = h % 12
        u = np.where(h < 8, x, y)
        v = np.where(h < 4, y, np.where((h == 12) | (h == 14), x, z))
        return np.where(h & 1, -u, u) + np.where(h & 2, -v, v)

    ijk = np.floor(P).astype(np.int64) & 255
    x, y, z = (P - np.floor(P)).T
    u, v, w = (t * t * t * (t * (t * 6 - 15) + 10) for t in (x, y, z))
    X, Y, Z = ijk.T
    A, B = p[X] + Y, p[X + 1] + Y
    AA, AB, BA, BB = p[A] + Z, p[A + 1] + Z, p[B] + Z, p[B + 1] + Z
    lerp = lambda t, a, b: a + t * (b - a)  # noqa: E731
    ref = lerp(w, lerp(v, lerp(u, grad(p[AA], x, y, z), grad(p[BA], x - 1, y, z)),
                       lerp(u, grad(p[AB], x, y - 1, z), grad(p[BB], x - 1, y - 1, z))),
               lerp(v, lerp(u, grad(p[AA + 1], x, y, z - 1), grad(p[BA + 1], x - 1, y, z - 1)),
                       lerp(u, grad(p[AB + 1], x, y - 1, z - 1), grad(p[BB + 1], x - 1, y - 1, z - 1))))
    np.testing.assert_allclose(procedural.noise(P, seed=7), ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("fade", ["quintic", "hermite"])
def test_noise_gradient_is_the_derivative_of_the_noise(fade):
    """The gradient from the same eight corners against central differences of the value (step 1e-6);
    the value is the plain noise's, bit for bit."""
    P = np.random.default_rng(1).random((5000, 3)) * 10 - 5
    value, grad = procedural.noise_gradient(P, seed=2, fade=fade)
    np.testing.assert_array_equal(value, procedural.noise(P, seed=2, fade=fade))
    h = 1e-6
    for k in range(3):
        d = np.zeros(3)
        d[k] = h
        fd = (procedural.noise(P + d, seed=2, fade=fade) - procedural.noise(P - d, seed=2, fade=fade)) / (2 * h)
        np.testing.assert_allclose(grad[:, k], fd, atol=1e-6)
    assert np.abs(grad).max() > 1  # not vanishing
    t, g = procedural.turbulence_gradient(P, octaves=3, seed=2)
    np.testing.assert_allclose(t, procedural.turbulence(P, octaves=3, seed=2), rtol=1e-15)
    fd = (procedural.turbulence(P + [h, 0, 0], 3, 2) - procedural.turbulence(P - [h, 0, 0], 3, 2)) / (2 * h)
    np.testing.assert_allclose(g[:, 0], fd, atol=1e-5)


def test_a_noise_bump_bakes_the_normals_of_its_exact_gradient():
    """normal:noise and normal:turbulence take the analytic gradient; the central differences
    they replace (still used for the other solids) agree with it."""
    from uvtool.texture import normalmap
    from uvtool.texture.sources import Context, _height_gradient, parse_source, solid

    m = unit_square(8)
    rng = np.random.default_rng(4)
    P = rng.random((2000, 3)) - 0.5

    class Samples:
        def interpolate(self, values, corners):
            return P

    for name in ("noise", "turbulence"):
        params = {"frequency": 3.0, "seed": 5, "octaves": 3}
        ctx = Context(P, m.V, m.F, m.uv_sets[0], params)
        exact = _height_gradient(parse_source(name), Samples(), ctx)
        fd = normalmap.solid_gradient(lambda Q, name=name: solid(name, Q, params).mean(axis=1), P, step=1e-6)
        np.testing.assert_allclose(exact, fd, atol=2e-4)


def test_tangent_colours_are_the_composition_of_bump_basis_change_and_encoding():
    """One pass per sample (no intermediate normalisations) against encode(to_tangent_space(
    bumped_normals(N_i, g, h), T_i, w, N_i)) in numpy steps, with singular bases (zero
    tangents, tangents along the normal) and mirrored ones (w = -1) among the samples."""
    from uvtool.texture import normalmap
    from uvtool.texture.raster import Samples

    rng = np.random.default_rng(11)
    n, m, k = 300, 200, 5000
    N = normalmap.unit(rng.normal(size=(n, 3)))
    T = np.column_stack([rng.normal(size=(n, 3)), np.where(rng.random(n) < 0.3, -1.0, 1.0)])
    T[:10, :3] = 0.0
    T[10:20, :3] = N[10:20] * 2.0
    FN = rng.integers(0, n, (m, 3))
    FT = FN.copy()
    FT[:40] = rng.integers(0, 20, (40, 3))  # faces whose tangents are all singular
    face = rng.integers(0, m, k)
    bary = rng.dirichlet([1, 1, 1], k)
    grad = rng.normal(size=(k, 3)) * 5
    S = Samples(face.reshape(1, k, 1), bary.reshape(1, k, 1, 3))
    got = normalmap.tangent_colours(S, N, FN, T, FT, grad, 0.3)
    Ni = S.interpolate(N, FN)
    Ti = S.interpolate(T[:, :3], FT)
    want = normalmap.encode(normalmap.to_tangent_space(normalmap.bumped_normals(Ni, grad, 0.3), Ti, T[FT[face, 0], 3], Ni))
    flat = np.all(want == normalmap.FLAT, axis=1)
    assert 100 < flat.sum() < k - 1000
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)


def test_stripes_width():
    P = np.column_stack([np.linspace(0, 1, 100001), np.zeros(100001), np.zeros(100001)])
    c = procedural.stripes(P, frequency=4, width=0.25, smooth=0.0, c0=(0, 0, 0), c1=(1, 1, 1))
    assert c[:, 0].mean() == pytest.approx(0.25, abs=1e-3)


def test_mip_of_a_constant_is_that_constant():
    img = np.full((64, 64, 3), 0.37)
    for level in mip_chain(img):
        np.testing.assert_allclose(level, 0.37, atol=1e-12)
    assert len(mip_chain(img)) == 7


def test_mip_halving_is_the_mean_of_two_by_two_blocks():
    from uvtool.texture.mips import _halve

    rng = np.random.default_rng(2)
    for shape in [(64, 16, 3), (8, 1, 3), (1, 8, 3), (2, 2, 3), (4, 8, 1), (4, 4, 4)]:
        a = rng.random(shape)
        hh, ww = max(shape[0] // 2, 1), max(shape[1] // 2, 1)
        ref = a.reshape(hh, shape[0] // hh, ww, shape[1] // ww, -1).mean(axis=(1, 3))
        np.testing.assert_allclose(_halve(a), ref, rtol=1e-15, atol=0)
        if shape[2] == 3:
            np.testing.assert_array_equal(_halve(a), ref)
    assert _halve(np.array([[[1.0], [3.0]], [[5.0], [7.0]]]))[0, 0, 0] == 4.0


def test_mips_average_in_linear_light():
    img = np.zeros((2, 2, 3))
    img[0, 0] = img[1, 1] = 1.0  # half white, half black
    top = mip_chain(img)[1][0, 0, 0]
    assert top == pytest.approx(float(linear_to_srgb(0.5)))  # 0.735, not the naive 0.5
    assert srgb_to_linear(linear_to_srgb(np.array([0.2])))[0] == pytest.approx(0.2)


def test_dilation_and_leaks():
    filled = np.zeros((8, 8), bool)
    filled[2:4, 2:4] = True
    img = np.where(filled[..., None], 1.0, 0.0) * np.ones(3)
    out, mask = dilate(img, filled, 2)
    # Texels within Euclidean distance 2 of the square are filled.
    jj, ii = np.mgrid[0:8, 0:8]
    dx = np.maximum(np.maximum(2 - ii, ii - 3), 0)
    dy = np.maximum(np.maximum(2 - jj, jj - 3), 0)
    np.testing.assert_array_equal(mask, np.hypot(dx, dy) <= 2)
    np.testing.assert_allclose(out[mask], 1.0)
    # Undilated: level 1 blocks lie inside the chart, level 2 blocks mix in background.
    assert leaks_per_level(filled.astype(float), filled)[:3] == [0, 0, 1]
    # Dilated by 2: the level-2 block still reaches the corner (0, 0), which no round filled.
    assert leaks_per_level(filled.astype(float), mask)[:3] == [0, 0, 1]


@pytest.mark.parametrize("padding", [1, 2, 4, 7])
def test_dilation_takes_a_nearest_filled_texel(padding):
    """Against scipy's exact Euclidean distance transform on random charts: the same
    texels filled, each with the colour of a filled texel at the least distance."""
    from scipy.ndimage import distance_transform_edt

    rng = np.random.default_rng(padding)
    filled = rng.random((60, 70)) < 0.02
    filled[20:30, 10:40] = True
    img = np.zeros((60, 70, 2))
    img[..., 0], img[..., 1] = np.mgrid[0:60, 0:70]  # each texel's colour names it
    img[~filled] = -1
    out, mask = dilate(img, filled, padding)
    dist = distance_transform_edt(~filled)
    np.testing.assert_array_equal(mask, filled | (dist <= padding))
    grown = mask & ~filled
    src = out[grown].astype(int)
    assert (filled[src[:, 0], src[:, 1]]).all()
    jj, ii = np.nonzero(grown)
    np.testing.assert_allclose(np.hypot(src[:, 0] - jj, src[:, 1] - ii), dist[grown])
    np.testing.assert_array_equal(out[filled], img[filled])
    assert (out[~mask] == -1).all()


def test_bake_cli_writes_valid_glb(tmp_path, validate_gltf):
    out = tmp_path / "b.glb"
    r = run_cli(*["bake", str(DATA / "spot.obj"), "-o", str(out), "--source", "noise", "--resolution", "100",
                                 "--mip-dir", str(tmp_path / "mips")])
    assert r.exit_code == 0, r.output
    report = json.loads(r.stdout)
    assert report["resolution"] == 128 and report["mip_levels"] == 8  # 100 rounded up to a power of two
    assert len(list((tmp_path / "mips").iterdir())) == 8
    assert_valid_gltf(validate_gltf(out))
    doc = json.loads(out.read_bytes()[20 : 20 + int.from_bytes(out.read_bytes()[12:16], "little")])
    assert doc["samplers"][0]["minFilter"] == 9987


def test_bake_without_uvs_suggests_unwrap(corpus):
    r = run_cli(*["bake", str(corpus / "hourglass_ico.obj"), "-o", "/tmp/x.glb", "--source", "checker"])
    assert r.exit_code == 1 and "uvtool unwrap" in r.stderr


@pytest.mark.slow
def test_transfer_onto_the_identical_layout_reproduces_the_source():
    """Away from chart borders every texel comes back within 1/255."""
    from uvtool.io import read_mesh
    from uvtool.io.images import read_image

    mesh = read_mesh(str(DATA / "spot.obj"))
    image = read_image(str(DATA / "spot_texture.png"))
    src = image.pixels()[..., :3]
    h = src.shape[0]
    r = bake(mesh, "transfer", size=h, samples=1, padding=0, image=image)
    cov = rasterize(mesh.uv_sets[0].UV, mesh.uv_sets[0].FUV, h, h).face[..., 0] >= 0
    from scipy.ndimage import binary_erosion

    interior = binary_erosion(cov, iterations=2)
    diff = np.abs(r.image.astype(int) - src.astype(int))[interior]
    assert interior.sum() > 0.3 * h * h and diff.max() <= 1


@pytest.mark.slow
def test_transfer_onto_a_new_layout_matches_at_surface_points(tmp_path):
    """Sample surface points: the new texture at their new UV equals the old texture at their old UV."""
    from uvtool.io import read_mesh
    from uvtool.io.images import read_image
    from uvtool.texture.transfer import sample_bilinear
    from uvtool.unwrapping import unwrap

    mesh = read_mesh(str(DATA / "spot.obj"))
    image = read_image(str(DATA / "spot_texture.png"))
    new_uv = unwrap(mesh, "auto").uv
    target = mesh.replace(uv_sets=(new_uv,))
    r = bake(target, "transfer", size=1024, samples=1, padding=4, source_mesh=mesh, image=image)
    rng = np.random.default_rng(0)
    faces = rng.integers(0, len(mesh.F), 400)
    b = rng.dirichlet([4, 4, 4], 400)  # interior points, away from chart borders
    old = (b[:, :, None] * mesh.uv_sets[0].UV[mesh.uv_sets[0].FUV[faces]]).sum(axis=1)
    new = (b[:, :, None] * new_uv.UV[new_uv.FUV[faces]]).sum(axis=1)
    expected = sample_bilinear(image.pixels(), old)
    got = sample_bilinear(r.image, new)
    # Two resamplings (source texels -> baked texels -> samples): within a few levels on smooth regions.
    assert np.median(np.abs(got - expected)) < 2 / 255
    assert np.mean(np.abs(got - expected) < 0.05) > 0.95


def test_transfer_needs_the_same_faces():
    from uvtool.errors import MeshDataError
    from uvtool.io import read_mesh

    mesh = read_mesh(str(DATA / "spot.obj"))
    with pytest.raises(MeshDataError, match="same faces"):
        bake(mesh, "transfer", size=16, source_mesh=unit_square())
    with pytest.raises(MeshDataError, match="no base-colour texture"):
        bake(mesh, "transfer", size=16)


@pytest.mark.slow
def test_bake_transfer_cli(tmp_path, validate_gltf):
    unwrapped = tmp_path / "auto.glb"
    assert run_cli(*["unwrap", "auto", str(DATA / "spot.obj"), "-o", str(unwrapped)]).exit_code == 0
    out = tmp_path / "t.glb"
    r = run_cli(*["bake", str(unwrapped), "-o", str(out), "--source", f"image:{DATA / 'spot_texture.png'}",
                                 "--from", str(DATA / "spot.obj"), "--resolution", "256"])
    assert r.exit_code == 0, r.output
    assert_valid_gltf(validate_gltf(out))
    r = run_cli(*["bake", str(unwrapped), "-o", str(out), "--source", "checker", "--from",
                                 str(DATA / "spot.obj")])
    assert r.exit_code == 2 and "--source transfer" in r.stderr
    r = run_cli(*["bake", str(unwrapped), "-o", str(out), "--source", "chequer"])
    assert r.exit_code == 2 and "unknown source 'chequer'" in r.stderr


def test_image_limits_and_bad_images(tmp_path):
    from PIL import Image as PILImage

    from uvtool.errors import MeshReadError
    from uvtool.io.images import read_image

    PILImage.new("RGB", (300, 200)).save(tmp_path / "big.png")
    with pytest.raises(MeshReadError, match="300x200, over the limit of 50000 pixels"):
        read_image(str(tmp_path / "big.png"), max_pixels=50_000)
    assert read_image(str(tmp_path / "big.png")).pixels().shape == (200, 300, 3)
    (tmp_path / "bad.png").write_bytes(b"\x89PNG\r\n\x1a\n garbage")
    with pytest.raises(MeshReadError, match="not a readable image"):
        read_image(str(tmp_path / "bad.png"))
    with pytest.raises(MeshReadError, match="cannot read image"):
        read_image(str(tmp_path / "missing.png"))
    r = run_cli(*["bake", str(DATA / "spot.obj"), "-o", str(tmp_path / "o.glb"), "--source",
                                 f"image:{tmp_path / 'big.png'}", "--max-image-pixels", "1000"])
    assert r.exit_code == 1 and "over the limit" in r.stderr and "Traceback" not in r.output


def _two_quads(second_uv_offset):
    """Two unit quads, 3D-apart (x = 0..1 and x = 2..3); the second's UVs shifted by
    ``second_uv_offset`` (0: both cover [0,1]^2, so every texel is claimed twice)."""
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0], [3, 0, 0], [3, 1, 0], [2, 1, 0]], float)
    F = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]])
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    UV = np.vstack([uv, uv * [0.5, 1] + [second_uv_offset, 0]]) if second_uv_offset else np.vstack([uv, uv])
    if second_uv_offset:
        UV[:4] *= [0.5, 1]
    return Mesh(V, F, (UVSet(UV, F),))


def test_contested_texels_are_counted_and_refused():
    from uvtool.errors import MeshDataError

    # Both quads fill the texture: each of the 8 x 8 texel centres is claimed by two points whose positions
    # differ, except the 8 on the quads' diagonal, which lie on an edge (not strictly inside): 56.
    with pytest.raises(MeshDataError, match="56 texels are claimed by several surface points"):
        bake(_two_quads(0), "position", size=8, samples=1, mipmaps=False)
    r = bake(_two_quads(0), "position", size=8, samples=1, mipmaps=False, allow_shared_texels=True)
    assert r.info["contested_texels"] == 56
    # Side by side (u in [0, 0.5] and [0.5, 1]): the shared column edge is claimed once, nothing contested.
    assert bake(_two_quads(0.5), "position", size=8, samples=4, mipmaps=False).info["contested_texels"] == 0
    # The same surface points claiming a texel twice do not compete: a solid on a doubled face is fine.
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0]], float)
    F = np.array([[0, 1, 2], [0, 1, 2]])
    twice = Mesh(V, F, (UVSet(np.array([[0, 0], [1, 0], [1, 1]], float), F),))
    assert bake(twice, "checker", size=8, samples=1, mipmaps=False).info["contested_texels"] == 0


def test_tiling_transform_bake_is_refused_with_the_way_out(tmp_path):
    out = tmp_path / "t.glb"
    r = run_cli("bake", DATA / "spot.obj", "-o", out, "--source", "checker", "--resolution", "64", "--wrap",
                "mirror,repeat", "--transform", "scale=4")
    assert r.exit_code == 1 and not out.exists()
    assert "texels are claimed by several surface points" in r.stderr and "--allow-shared-texels" in r.stderr


def test_a_huge_source_image_is_box_averaged_to_four_times_the_bake(tmp_path):
    """A 512² source for a 32² bake is sampled as 128² (its 4x4 box averages): a checkerboard
    of single pixels becomes flat grey, as a viewer's mips would show it, and costs 1/16 of the memory."""
    from PIL import Image as PILImage

    px = (np.indices((512, 512)).sum(axis=0) % 2 * 255).astype(np.uint8)
    path = tmp_path / "fine.png"
    PILImage.fromarray(np.repeat(px[..., None], 3, axis=2)).save(path)
    V, F = grid(4)
    mesh = Mesh(V, F, (UVSet(V[:, :2], F),))
    from uvtool.io.images import read_image

    r = bake(mesh, f"image:{path}", size=32, samples=1, padding=0, mipmaps=False, image=read_image(str(path)))
    assert r.info["source_pixels"] == [128, 128]
    assert np.abs(r.image.astype(float) - 128).max() <= 2  # 0/255 averaged (in sRGB, as Pillow's reduce does)
