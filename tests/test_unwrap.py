"""Unwrapping: every method gives valid charts; packing keeps padding and mip safety;
scale invariance; xatlas isolation; auto's fallback."""

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from uvtool import Mesh
from uvtool.io import read_mesh
from uvtool.metrics import analyze
from uvtool.unwrapping import auto as auto_mod
from uvtool.unwrapping import repack, unwrap, valid_layout
from uvtool.unwrapping import UnwrapOptions
from uvtool.unwrapping.xatlas_adapter import PackOptions, UnwrapFailed, run_xatlas

from conftest import DATA, corpus_file


@pytest.fixture(scope="module")
def spot():
    return read_mesh(str(DATA / "spot.obj"))


@pytest.fixture(scope="module")
def bumpy():
    s = trimesh.creation.icosphere(subdivisions=3)
    V = np.asarray(s.vertices) * (1 + 0.3 * np.sin(4 * np.asarray(s.vertices)[:, :1]))
    return Mesh(V, np.asarray(s.faces, dtype=np.int64), name="bumpy")


def report_of(mesh, uv, resolution=1024):
    return analyze(Mesh(mesh.V, mesh.F, (uv,)), resolution=resolution).report


@pytest.mark.parametrize("method", ["lscm", "harmonic", "arap", "slim", "auto"])
def test_methods_give_valid_layouts(spot, method):
    res = unwrap(spot, method, UnwrapOptions(resolution=512, padding=2))
    uv, info = res.uv, res.info
    r = report_of(spot, uv, 512)
    ok, why = valid_layout(r)
    assert ok, why
    assert r["texels"]["clashes_per_mip"][0] == 0
    assert info["chosen"] in ("lscm", "harmonic", "arap", "slim", "auto-charts")
    if method == "auto":
        assert r["distortion"]["stretch_l2"] < 1.03


def test_xatlas_result_is_aspect_corrected_and_valid(bumpy):
    res = unwrap(bumpy, "xatlas", UnwrapOptions(resolution=512, padding=2))
    uv, info = res.uv, res.info
    r = report_of(bumpy, uv, 512)
    assert valid_layout(r)[0]
    # The longer atlas side spans [0, 1]; the other is scaled by height/width, not stretched.
    hi = np.array(r["uv_bounds"]["max"])
    assert hi.max() <= 1.0 and hi.max() > 0.9
    assert info["atlas_width"] > 0 and info["atlas_height"] > 0


def chart_boundary_points(mesh, uv, step):
    """Dense samples of every chart's boundary edges in UV (edges with no twin of the
    same UV indices), with their chart ids."""
    r = analyze(Mesh(mesh.V, mesh.F, (uv,)), resolution=16)
    chart = r.per_face["chart"]
    T = uv.UV[uv.FUV]
    E = np.sort(np.stack([uv.FUV, uv.FUV[:, [1, 2, 0]]], axis=2), axis=2).reshape(-1, 2)
    _, inverse, counts = np.unique(E, axis=0, return_inverse=True, return_counts=True)
    border = (counts[inverse.ravel()] == 1).reshape(-1, 3)
    pts, ids = [], []
    for j in range(3):
        keep = border[:, j]
        a, b = T[keep, j], T[keep, (j + 1) % 3]
        n = np.maximum(np.ceil(np.linalg.norm(b - a, axis=1) / step).astype(int), 1)
        t = np.concatenate([np.linspace(0, 1, k + 1) for k in n])
        f = np.repeat(np.arange(len(a)), n + 1)
        pts.append(a[f] + (b[f] - a[f]) * t[:, None])
        ids.append(chart[keep][f])
    return np.vstack(pts), np.concatenate(ids)


@pytest.mark.parametrize("padding", [2, 5])
def test_packing_keeps_padding_between_charts_and_from_the_border(bumpy, padding):
    R = 256
    uv = unwrap(bumpy, "lscm", UnwrapOptions(angle_limit=30, resolution=R, padding=padding)).uv
    step = 0.05 / R
    P, ids = chart_boundary_points(bumpy, uv, step)
    gap = padding / R - 2 * step
    assert len(np.unique(ids)) > 10
    for c in np.unique(ids):
        assert cKDTree(P[ids == c]).count_neighbors(cKDTree(P[ids != c]), gap) == 0, c
    assert P.min() >= gap and P.max() <= 1 - gap


def test_mip_safe_level_has_no_clashes(bumpy):
    uv = unwrap(bumpy, "lscm", UnwrapOptions(resolution=256, padding=1, mip_safe=3)).uv
    clashes = report_of(bumpy, uv, 256)["texels"]["clashes_per_mip"]
    assert clashes[:4] == [0, 0, 0, 0]


@pytest.mark.slow
@pytest.mark.parametrize("method", ["auto", "lscm", "xatlas"])
def test_scale_and_translation_invariance(bumpy, method):
    a = unwrap(bumpy, method, UnwrapOptions(resolution=256)).uv
    small = Mesh(bumpy.V * 1e-6, bumpy.F)
    far = Mesh(bumpy.V + [1e6, -2e6, 5e5], bumpy.F)
    for other in (small, far):
        b = unwrap(other, method, UnwrapOptions(resolution=256)).uv
        np.testing.assert_allclose(b.UV[b.FUV], a.UV[a.FUV], atol=1e-6)


@pytest.mark.slow
def test_xatlas_known_crasher_is_a_clear_error():
    """xatlas 0.0.11 segfaults on this sphere; a later xatlas may unwrap it (then the result must be valid).
    The crash path itself is tested with a worker that kills itself (test_isolation.py)."""
    s = trimesh.creation.icosphere(subdivisions=6)
    try:
        r = run_xatlas(np.asarray(s.vertices), np.asarray(s.faces, dtype=np.int64), timeout=120)
    except UnwrapFailed as exc:
        assert "crashed" in str(exc) or "did not finish" in str(exc)
    else:
        assert np.isfinite(r.uv.UV).all()


def test_xatlas_timeout(bumpy):
    with pytest.raises(UnwrapFailed, match="did not finish within"):
        run_xatlas(bumpy.V, bumpy.F, pack=PackOptions(bruteForce=True, resolution=4096), timeout=0.05)


def test_auto_falls_back_and_says_why(bumpy, monkeypatch):
    real = auto_mod.unwrap_charts

    def broken(V, F, method, options, **kwargs):
        if method == "slim":
            raise UnwrapFailed("simulated failure of our charts")
        return real(V, F, method, options, **kwargs)

    monkeypatch.setattr(auto_mod, "unwrap_charts", broken)
    res = unwrap(bumpy, "auto", UnwrapOptions(resolution=256))
    uv, info = res.uv, res.info
    assert info["chosen"] == "xatlas"
    assert "simulated failure" in info["reason"]
    assert valid_layout(report_of(bumpy, uv, 256))[0]


def test_repack_keeps_chart_shapes(spot):
    res = repack(spot, 0, UnwrapOptions(resolution=512, padding=2))
    uv, info = res.uv, res.info
    before = analyze(spot, resolution=64)
    after = analyze(Mesh(spot.V, spot.F, (uv,)), resolution=512)
    # Rotation and one uniform scale per chart keep every face's angle distortion.
    np.testing.assert_allclose(after.per_face["conformal"], before.per_face["conformal"], rtol=1e-9)
    assert after.report["uv_bounds"]["inside_unit_square"]
    assert after.report["texels"]["clashes_per_mip"][0] == 0
    assert info["charts"] == before.report["charts"]["count"]


BROKEN = ["moebius.obj", "soup.stl", "double_sided.obj", "triple_vierbein.obj", "hourglass_ico.obj",
          "zero_area_face.obj", "box.obj", "capsule.obj", "inverted_triangles.obj", "cycloidal.ply"]


@pytest.mark.slow
@pytest.mark.parametrize("name", BROKEN)
def test_defective_corpus_meshes(corpus, name):
    mesh = read_mesh(str(corpus_file(name)))
    try:
        res = unwrap(mesh, "auto", UnwrapOptions(resolution=1024))
        uv = res.uv
    except UnwrapFailed as exc:  # allowed: a clear error
        assert str(exc)
        return
    r = report_of(mesh, uv)
    assert r["injectivity"]["flipped_faces"] == 0 and r["injectivity"]["overlapping_face_pairs"] == 0
    assert r["uv_bounds"]["inside_unit_square"] and r["injectivity"]["nonfinite_uv_faces"] == 0


def test_unwrap_reports_progress_by_faces(spot):
    seen = []
    unwrap(spot, "auto", UnwrapOptions(resolution=256), progress=lambda stage, done, total: seen.append((stage, done, total)))
    stages = [s for s, _, _ in seen]
    assert stages[0] == "unwrapping (auto-charts)" and stages[-1] == "measuring"
    faces = [(d, t) for s, d, t in seen if s == "parametrising charts"]
    assert faces[0] == (0, len(spot.F)) and faces[-1] == (len(spot.F), len(spot.F))
    assert all(a[0] <= b[0] for a, b in zip(faces, faces[1:]))


def test_small_parts_beside_a_rough_surface_start_on_their_own_shape():
    """A noisy sphere makes auto grow and map charts on smoothed positions; 40 small boxes beside it collapse
    under that smoothing. Mapped on their collapsed shape they came back torn (L2 ~6, utilization 0.02)."""
    rng = np.random.default_rng(7)
    s = trimesh.creation.icosphere(subdivisions=4)
    Vs = [np.asarray(s.vertices) * (1 + 0.03 * rng.standard_normal((len(s.vertices), 1)))]
    Fs, n = [np.asarray(s.faces)], len(Vs[0])
    for _ in range(40):
        b = trimesh.creation.box(extents=rng.uniform(0.02, 0.06, 3))
        Vs.append(np.asarray(b.vertices) + rng.uniform(-3, 3, 3))
        Fs.append(np.asarray(b.faces) + n)
        n += len(b.vertices)
    r = unwrap(Mesh(np.vstack(Vs), np.vstack(Fs)), "auto", UnwrapOptions(resolution=512)).report
    assert r["unwrap"]["normal_smoothing"] > 0  # the rough-surface path is the one under test
    assert r["distortion"]["stretch_l2"] < 1.3 and r["texels"]["utilization"] > 0.4, (
        r["distortion"]["stretch_l2"], r["texels"]["utilization"])
