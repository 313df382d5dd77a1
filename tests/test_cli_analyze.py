"""`uvtool analyze`: report file and schema, per-face output, gates and exit codes."""

import json

import jsonschema
import numpy as np
import pytest
from conftest import CORPUS, DATA, corpus_meshes

from uvtool.schemas import load_schema


def test_report_to_stdout_validates(run):
    r = run("analyze", DATA / "spot.obj", "--resolution", "256")
    assert r.exit_code == 0, r.output
    report = json.loads(r.stdout)
    jsonschema.validate(report, load_schema("report"))
    assert report["mesh"]["faces"] == 5856 and report["charts"]["count"] == 13
    assert len(report["texels"]["clashes_per_mip"]) == 9  # 256 ... 1


def test_gate_exit_3_after_writing_the_report(tmp_path, run):
    out = tmp_path / "r.json"
    r = run("analyze", DATA / "spot.obj", "-o", out, "--resolution", "64",
            "--fail-if", "distortion.stretch_l2 > 1.1 or injectivity.flipped_faces > 0")
    assert r.exit_code == 3
    assert "quality gate failed" in r.stderr and "stretch_l2" in r.stderr
    assert json.loads(out.read_text())["schema_version"] == "1.1"
    r = run("analyze", DATA / "spot.obj", "-o", out, "--resolution", "64", "--fail-if", "mesh.faces < 10")
    assert r.exit_code == 0


def test_bad_gate_is_usage_error_before_any_work(tmp_path, run):
    r = run("analyze", DATA / "spot.obj", "-o", tmp_path / "r.json", "--fail-if", "distortion.nope > 1")
    assert r.exit_code == 2 and "no key" in r.stderr
    assert not (tmp_path / "r.json").exists()


@pytest.mark.parametrize("ext", ["csv", "npz"])
def test_per_face_output(tmp_path, ext, run):
    pf = tmp_path / f"faces.{ext}"
    r = run("analyze", DATA / "spot.obj", "-o", tmp_path / "r.json", "--per-face", pf, "--resolution", "64")
    assert r.exit_code == 0, r.output
    if ext == "npz":
        with np.load(pf) as data:
            assert data["s1"].shape == (5856,) and data["flipped"].dtype == bool
    else:
        lines = pf.read_text().splitlines()
        assert lines[0].startswith("face,area_3d,area_uv,s1,s2") and len(lines) == 5857


def test_mesh_without_uvs_suggests_commands(corpus, run):
    r = run("analyze", CORPUS / "hourglass_ico.obj")
    assert r.exit_code == 1
    assert "no UVs" in r.stderr and "uvtool project" in r.stderr and "uvtool unwrap" in r.stderr


def test_schema_command(run):
    r = run("schema", "report")
    assert r.exit_code == 0 and json.loads(r.stdout)["title"] == "uvtool analyze report"


@pytest.mark.slow
@pytest.mark.parametrize("name", corpus_meshes())
def test_every_corpus_file_analyzes_or_fails_cleanly(name, corpus, run):
    r = run("analyze", CORPUS / name, "--resolution", "64")
    assert "Traceback" not in r.output
    if r.exit_code == 0:
        jsonschema.validate(json.loads(r.stdout), load_schema("report"))
    else:
        assert r.exit_code == 1 and r.stderr.startswith("Error: ")
