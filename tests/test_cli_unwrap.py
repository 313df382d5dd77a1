"""`uvtool unwrap` and `uvtool pack` end to end."""

import json

import pytest
from conftest import DATA, assert_valid_gltf, corpus_file

from uvtool.io import read_mesh


def test_unwrap_auto_writes_valid_glb_and_report(tmp_path, validate_gltf, run):
    out, rep = tmp_path / "spot.glb", tmp_path / "r.json"
    r = run("unwrap", "auto", DATA / "spot.obj", "-o", out, "--report", rep, "--texture", DATA / "spot_texture.png")
    assert r.exit_code == 0, r.output
    report = json.loads(rep.read_text())
    assert report["unwrap"]["method"] == "auto" and report["unwrap"]["chosen"] == "auto-charts"
    assert "reason" in report["unwrap"] and report["injectivity"]["bijective"] is True
    assert report["uv_bounds"]["inside_unit_square"] is True
    assert_valid_gltf(validate_gltf(out))


@pytest.mark.slow
def test_xatlas_flags_reach_xatlas(tmp_path, run):
    r = run("unwrap", "xatlas", DATA / "spot.obj", "-o", tmp_path / "x.obj", "--max-chart-area", "0.02",
            "--no-rotate-charts-to-axis", "--brute-force", "--resolution", "256", "--padding", "1")
    assert r.exit_code == 0, r.output
    many = json.loads(r.stdout)["unwrap"]["charts"]
    r = run("unwrap", "xatlas", DATA / "spot.obj", "-o", tmp_path / "y.obj", "--resolution", "256")
    assert many > json.loads(r.stdout)["unwrap"]["charts"]  # a chart area cap makes more charts


def test_xatlas_atlas_past_the_resolution_reports_the_padding_it_keeps(tmp_path, run):
    """xatlas grows its atlas past --resolution when the charts need it (spot at 64: ~106 x 107)
    and the layout is scaled to the texture, padding too: the report says how many texels apart
    the charts are, and a warning when that lost more than a quarter of --padding."""
    r = run("unwrap", "xatlas", DATA / "spot.obj", "-o", tmp_path / "x.glb", "--resolution", "64", "--padding", "2")
    assert r.exit_code == 0, r.output
    info = json.loads(r.stdout)["unwrap"]
    size = max(info["atlas_width"], info["atlas_height"])
    assert size > 64 and info["padding_texels"] == pytest.approx(2 * 64 / size, abs=1e-3)
    assert info["padding_texels"] < 1.5 and "texels apart, not 2" in r.stderr and "--padding" in r.stderr


def test_mip_safe_and_padding_options(tmp_path, run):
    r = run("unwrap", "lscm", DATA / "spot.obj", "-o", tmp_path / "m.obj", "--resolution", "512", "--padding", "2",
            "--mip-safe", "2")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["texels"]["clashes_per_mip"][:3] == [0, 0, 0]
    r = run("unwrap", "lscm", DATA / "spot.obj", "-o", tmp_path / "m.obj", "--resolution", "500", "--mip-safe", "3")
    assert r.exit_code == 1 and "divisible" in r.stderr


def test_pack_existing_uvs(tmp_path, validate_gltf, run):
    out = tmp_path / "packed.glb"
    r = run("pack", DATA / "spot.obj", "-o", out, "--resolution", "512", "--padding", "3")
    assert r.exit_code == 0, r.output
    report = json.loads(r.stdout)
    assert report["pack"]["charts"] == 13 and report["uv_bounds"]["inside_unit_square"]
    assert report["texels"]["utilization"] > read_utilization(DATA / "spot.obj")
    assert_valid_gltf(validate_gltf(out))


def read_utilization(path):
    from uvtool.metrics import analyze

    return analyze(read_mesh(str(path)), resolution=512).report["texels"]["utilization"]


def test_pack_without_uvs_is_a_clear_error(tmp_path, corpus, run):
    r = run("pack", corpus / "hourglass_ico.obj", "-o", tmp_path / "b.glb")
    assert r.exit_code == 1 and "uvtool unwrap" in r.stderr


@pytest.mark.parametrize("method", ["harmonic", "arap", "slim"])
def test_libigl_methods_from_the_cli(tmp_path, method, run):
    r = run("unwrap", method, DATA / "spot.obj", "-o", tmp_path / "o.obj", "--resolution", "512")
    assert r.exit_code == 0, r.output
    rep = json.loads(r.stdout)
    assert rep["injectivity"]["bijective"] is True and rep["unwrap"]["chosen"] == method


def test_replacing_a_textured_uv_set_warns_and_says_what_to_do(tmp_path, corpus, run):
    src = corpus_file("Duck.glb")
    res = run("unwrap", "lscm", src, "-o", tmp_path / "a.glb", "--report", tmp_path / "a.json")
    assert res.exit_code == 0
    assert "UV set 0 was replaced, but the textures of" in res.stderr and "--source transfer" in res.stderr
    res = run("unwrap", "lscm", src, "-o", tmp_path / "b.glb", "--uv-set", "1", "--report", tmp_path / "b.json")
    assert res.exit_code == 0 and "was replaced" not in res.stderr
    res = run("project", "spherical", src, "-o", tmp_path / "c.glb", "--texture", corpus_file("fuze_uv.jpg"),
              "--report", tmp_path / "c.json")
    assert res.exit_code == 0 and "was replaced" not in res.stderr  # the new texture is meant for the new UVs
