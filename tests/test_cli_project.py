"""`uvtool project`: every method end to end, reports, transforms, validator-clean output."""

import json

import numpy as np
import pytest
import trimesh
from conftest import DATA, assert_valid_gltf

from uvtool import Mesh
from uvtool.io import read_mesh, write_mesh


@pytest.fixture(scope="module")
def sphere_obj(tmp_path_factory):
    s = trimesh.creation.uv_sphere(radius=1.0, count=[16, 32])
    p = tmp_path_factory.mktemp("s") / "sphere.obj"
    write_mesh(Mesh(np.asarray(s.vertices), np.asarray(s.faces), name="sphere"), str(p))
    return p


@pytest.mark.parametrize("method, extra", [
    ("planar", []), ("planar", ["--axis", "y", "--up", "x"]), ("spherical", ["--axis", "z"]),
    ("cylindrical", ["--axis", "0,0,1"]), ("cubemap", ["--layout", "cross", "--padding", "4"]), ("box", []),
    ("projective", ["--eye", "0,0,4", "--target", "0,0,0", "--fov", "45"]),
])
def test_every_method_writes_valid_gltf_and_a_report(tmp_path, sphere_obj, method, extra, validate_gltf, run):
    out, rep = tmp_path / "o.glb", tmp_path / "r.json"
    r = run("project", method, sphere_obj, "-o", out, "--report", rep, "--texture", DATA / "spot_texture.png", *extra)
    assert r.exit_code == 0, r.output
    report = json.loads(rep.read_text())
    assert report["method"] == method and report["schema_version"] == "1.0"
    for key in ("seam_edges", "duplicated_vertices", "folded_faces", "charts", "bounds"):
        assert key in report
    m = read_mesh(str(out))
    assert np.isfinite(m.uv_sets[0].UV).all()
    assert_valid_gltf(validate_gltf(out))


def test_split_vs_raw_spherical(tmp_path, sphere_obj, run):
    rep = tmp_path / "r.json"
    assert run("project", "spherical", sphere_obj, "-o", tmp_path / "a.glb", "--axis", "z", "--report", rep).exit_code == 0
    split = json.loads(rep.read_text())
    assert run("project", "spherical", sphere_obj, "-o", tmp_path / "b.glb", "--axis", "z", "--no-split",
               "--report", rep).exit_code == 0
    raw = json.loads(rep.read_text())
    assert split["folded_faces"] == 0 and raw["folded_faces"] > 0
    assert split["duplicated_vertices"] > 0 and raw["duplicated_vertices"] == 0
    m = read_mesh(str(sphere_obj))
    assert split["seam_edges"] > 0 and split["pole_corners"] == np.isclose(np.abs(m.V[m.F][..., 2]), 1).sum()


def test_fit_then_transform_leaves_unit_square_on_purpose(tmp_path, run):
    r = run("project", "planar", DATA / "spot.obj", "-o", tmp_path / "p.obj", "--axis", "z", "--fit",
            "--transform", "scale=10 offset=-4.5,-4.5")
    assert r.exit_code == 0, r.output
    report = json.loads(r.stdout)
    lo, hi = np.array(report["bounds"]["min"]), np.array(report["bounds"]["max"])
    assert (hi - lo).max() == pytest.approx(10.0)
    assert lo.min() == pytest.approx(-4.5) and hi.max() == pytest.approx(5.5)
    assert report["bounds"]["inside_unit_square"] is False


def test_transform_as_extension_keeps_uvs(tmp_path, validate_gltf, run):
    out = tmp_path / "p.gltf"
    r = run("project", "planar", DATA / "spot.obj", "-o", out, "--axis", "z", "--fit", "--texture",
            DATA / "spot_texture.png", "--transform", "scale=2 rotate=30", "--as-extension", "--wrap", "repeat")
    assert r.exit_code == 0, r.output
    doc = json.loads(out.read_text())
    ext = doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"]["KHR_texture_transform"]
    assert ext["scale"] == pytest.approx([2, 2]) and ext["rotation"] == pytest.approx(np.radians(30))
    uv = read_mesh(str(out)).uv_sets[0].UV
    assert uv.min() >= -1e-9 and uv.max() <= 1 + 1e-6  # the UVs stay fitted
    assert_valid_gltf(validate_gltf(out))


def test_matrix_transform(tmp_path, run):
    r = run("project", "planar", DATA / "spot.obj", "-o", tmp_path / "p.obj", "--axis", "z", "--fit",
            "--transform", "2,0,1, 0,2,0, 0,0,1")
    assert r.exit_code == 0, r.output
    b = json.loads(r.stdout)["bounds"]
    assert max(np.subtract(b["max"], b["min"])) == pytest.approx(2.0) and b["min"][0] >= 1.0


@pytest.mark.parametrize("args, code, message", [
    (["projective"], 2, "needs --eye and --target"),
    (["planar", "--as-extension"], 2, "needs --transform"),
    (["planar", "--transform", "scale=2", "--as-extension"], 1, "needs a textured material"),
    (["planar", "--transform", "1,2,3"], 1, "9 numbers"),
    (["spherical", "--center", "1,2"], 2, "three comma-separated"),
    (["planar", "--axis", "0,0,0"], 1, "non-zero"),
])
def test_bad_arguments(tmp_path, args, code, message, run):
    r = run("project", args[0], DATA / "spot.obj", "-o", tmp_path / "x.glb", *args[1:])
    assert r.exit_code == code, r.output
    assert message in r.stderr and "Traceback" not in r.output
    assert not (tmp_path / "x.glb").exists()


def test_eye_inside_the_mesh_is_reported(tmp_path, sphere_obj, run):
    r = run("project", "projective", sphere_obj, "-o", tmp_path / "x.glb", "--eye", "0,0,0", "--target", "0,0,1")
    assert r.exit_code == 0
    report = json.loads(r.stdout)
    assert report["behind_camera"] > 0 and "behind the camera" in r.stderr
