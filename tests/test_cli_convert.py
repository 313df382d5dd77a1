"""`uvtool convert`: corner UVs survive OBJ <-> glTF round trips; outputs validate."""

import json

import numpy as np
import pytest
from conftest import DATA, assert_valid_gltf, corpus_file

from uvtool.io import read_mesh

ROUND_TRIPS = ["spot_triangulated.obj", "fuze.obj", "capsule.obj", "Duck.glb", "BoxTextured.glb", "maze.obj", "pizza.obj"]



def corners(mesh):
    order = np.argsort(mesh.face_materials, kind="stable")  # writers group faces by material
    return mesh.V[mesh.F][order], mesh.uv_sets[0].corners()[order]


@pytest.mark.slow
@pytest.mark.parametrize("name", ROUND_TRIPS)
def test_round_trip_keeps_every_corner_uv(tmp_path, corpus, name, validate_gltf, run):
    src = corpus_file(name)
    other = "glb" if src.suffix == ".obj" else "obj"
    mid, back = tmp_path / f"mid.{other}", tmp_path / f"back{src.suffix}"
    assert run("convert", src, mid).exit_code == 0
    assert run("convert", mid, back).exit_code == 0
    a, b = read_mesh(str(src)), read_mesh(str(back))
    (pa, ua), (pb, ub) = corners(a), corners(b)
    scale = np.abs(pa).max()
    np.testing.assert_allclose(pb, pa, rtol=0, atol=1e-6 * scale)
    np.testing.assert_allclose(ub, ua, rtol=0, atol=1e-6)
    glbs = [p for p in (mid, back) if p.suffix == ".glb"]
    assert_valid_gltf(validate_gltf(*glbs))


def test_texture_and_sampler_options(tmp_path, validate_gltf, run):
    out = tmp_path / "spot.gltf"
    r = run("convert", DATA / "spot.obj", out, "--texture", DATA / "spot_texture.png", "--wrap", "clamp,mirror",
            "--min-filter", "linear", "--mag-filter", "nearest")
    assert r.exit_code == 0, r.output
    doc = json.loads(out.read_text())
    assert doc["samplers"] == [{"wrapS": 33071, "wrapT": 33648, "magFilter": 9728, "minFilter": 9729}]
    assert (tmp_path / "spot_spot_texture.png").read_bytes()[:4] == b"\x89PNG"
    assert_valid_gltf(validate_gltf(out))


def test_bad_wrap_is_usage_error(tmp_path, run):
    r = run("convert", DATA / "spot.obj", tmp_path / "x.glb", "--wrap", "sideways")
    assert r.exit_code == 2 and "repeat, clamp or mirror" in r.stderr


def test_stdin_to_stdout(tmp_path, run):
    data = (DATA / "spot.obj").read_bytes()
    r = run("convert", "-", "-", "--format", "obj", "--to", "glb", input=data)
    assert r.exit_code == 0
    (tmp_path / "s.glb").write_bytes(r.stdout_bytes)
    assert len(read_mesh(str(tmp_path / "s.glb")).F) == 5856


def test_refuses_to_overwrite_input(tmp_path, run):
    src = tmp_path / "spot.obj"
    src.write_bytes((DATA / "spot.obj").read_bytes())
    r = run("convert", src, src)
    assert r.exit_code == 1 and "refusing to overwrite an input" in r.stderr
    assert src.read_bytes() == (DATA / "spot.obj").read_bytes()


def test_missing_texture_is_clear(tmp_path, run):
    r = run("convert", DATA / "spot.obj", tmp_path / "x.glb", "--texture", tmp_path / "none.png")
    assert r.exit_code == 1 and "none.png" in r.stderr and "cannot read image" in r.stderr


@pytest.mark.parametrize("name", ["spot_triangulated.obj", "fuze.obj", "Duck.glb"])
def test_ply_output_splits_corner_uvs_into_vertices(tmp_path, corpus, name, run):
    import trimesh

    src = corpus_file(name)
    out = tmp_path / "out.ply"
    res = run("convert", src, out)
    assert res.exit_code == 0, res.output
    a, b = read_mesh(str(src)), read_mesh(str(out))
    np.testing.assert_allclose(b.V[b.F], a.V[a.F], atol=1e-5 * np.abs(a.V).max())
    np.testing.assert_allclose(b.uv_sets[0].corners(), a.uv_sets[0].corners(), atol=1e-6)
    t = trimesh.load(out, process=False)  # another reader sees one UV per vertex
    assert t.visual.uv.shape == (len(t.vertices), 2)
    if a.materials and any(m.texture is not None for m in a.materials):
        assert "PLY holds no materials" in res.stderr
