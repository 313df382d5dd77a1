"""`uvtool info`: table and JSON output, every corpus file, errors and exit codes."""

import json
from pathlib import Path

import jsonschema
import pytest
from conftest import CORPUS, corpus_meshes

from uvtool.schemas import load_schema


def test_version_and_help(run):
    r = run("--version")
    assert r.exit_code == 0 and "uvtool, version" in r.stdout
    r = run("--help")
    assert r.exit_code == 0 and "Exit codes" in r.stdout
    r = run("info", "--help")
    assert r.exit_code == 0 and "Examples" in r.stdout


def test_info_json_of_the_cube(tmp_path, cube, run):
    from uvtool.io import write_mesh

    write_mesh(cube, str(tmp_path / "cube.obj"))
    r = run("info", str(tmp_path / "cube.obj"), "--json")
    assert r.exit_code == 0, r.output
    info = json.loads(r.stdout)
    jsonschema.validate(info, load_schema("info"))
    assert info["schema_version"] == "1.0"
    assert info["mesh"]["faces"] == 12 and info["mesh"]["genus"] == 0
    assert info["uv_sets"][0]["charts"] == 6 and info["uv_sets"][0]["seam_edges"] == 12
    assert info["uv_sets"][0]["inside_unit_square"] is True


def test_info_table(tmp_path, square, run):
    from uvtool.io import write_mesh

    write_mesh(square, str(tmp_path / "sq.obj"))
    r = run("info", str(tmp_path / "sq.obj"))
    assert r.exit_code == 0
    assert "boundary loops" in r.stdout and "UV set 0" in r.stdout and "1 charts" in r.stdout


def test_stdin_needs_format_and_works_with_it(tmp_path, square, run):
    from uvtool.io import write_mesh

    write_mesh(square, str(tmp_path / "sq.obj"))
    data = (tmp_path / "sq.obj").read_bytes()
    r = run("info", "-", input=data)
    assert r.exit_code == 2 and "needs --format" in r.stderr
    r = run("info", "-", "--format", "obj", "--json", input=data)
    assert r.exit_code == 0 and json.loads(r.stdout)["mesh"]["faces"] == 2


def test_bad_input_exit_1_without_traceback(tmp_path, run):
    (tmp_path / "bad.obj").write_text("v 1 2\nf 1 2 3\n")
    r = run("info", str(tmp_path / "bad.obj"))
    assert r.exit_code == 1
    assert r.stderr.startswith("Error: ") and "bad.obj" in r.stderr
    assert "Traceback" not in r.output


def test_debug_shows_traceback(tmp_path, run):
    (tmp_path / "bad.obj").write_text("garbage\n")
    r = run("--debug", "info", str(tmp_path / "bad.obj"))
    assert r.exit_code == 1 and "Traceback" in r.stderr


def test_usage_error_exit_2(run):
    r = run("info")
    assert r.exit_code == 2 and "Missing argument" in r.stderr
    r = run("info", "x.obj", "--no-such-option")
    assert r.exit_code == 2


@pytest.mark.slow
@pytest.mark.parametrize("name", corpus_meshes())
def test_every_corpus_file_loads_or_fails_cleanly(name, corpus, run):
    r = run("info", str(CORPUS / name), "--json")
    assert "Traceback" not in r.output
    if r.exit_code == 0:
        info = json.loads(r.stdout)
        jsonschema.validate(info, load_schema("info"))
        assert info["mesh"]["faces"] > 0
    else:
        assert r.exit_code == 1 and r.stderr.startswith("Error: ") and name in r.stderr


def test_info_describes_a_gltf_document(tmp_path, run):
    from gltf_scene import rich_scene

    path = tmp_path / "scene.glb"
    path.write_bytes(rich_scene())
    r = run("info", path, "--json")
    assert r.exit_code == 0
    info = json.loads(r.stdout)
    assert info["gltf"] == {"nodes": 8, "meshes": 2, "primitives_drawn": 4, "instanced_faces": 12, "animations": 1,
                            "skins": 1, "morph_targets": 2, "cameras": 1, "lights": 1, "images": 4,
                            "extensions": ["KHR_lights_punctual", "KHR_materials_emissive_strength",
                                           "KHR_texture_transform"]}
    lower = next(m for m in info["materials"] if m["name"] == "Lower")
    assert lower["slots"] == ["baseColorTexture", "metallicRoughnessTexture", "occlusionTexture", "emissiveTexture"]
    table = run("info", path).stdout
    assert "glTF document" in table and "animations 1" in table and "12 instanced faces" in table


def test_small_meshes_keep_info_and_project_free_of_heavy_imports(tmp_path):
    """`info` and `project` of a small mesh run without numba, scipy or trimesh (their imports
    cost more than the work; issue 11's start-up goals): the numpy paths take small jobs, and
    numba is imported only where the mesh is big enough to pay for it
    (connectivity.NUMBA_PAYS)."""
    import subprocess
    import sys

    spot = str(Path(__file__).resolve().parents[1] / "data" / "spot.obj")
    code = ("import sys; from uvtool.cli.main import cli\n"
            "for argv in ([\"info\", sys.argv[1]], [\"project\", \"spherical\", sys.argv[1], \"-o\", sys.argv[2]]):\n"
            "    cli(argv, prog_name=\"uvtool\", standalone_mode=False)\n"
            "print(sorted(m for m in (\"numba\", \"scipy\", \"trimesh\", \"igl\", \"xatlas\") if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code, spot, str(tmp_path / "s.glb")], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"


def test_info_is_the_same_when_a_big_job_takes_numbas_kernels():
    """Past connectivity.NUMBA_PAYS, info imports numba and takes its kernels (edge counting,
    union-find); the counts are those the numpy paths give, on corpus meshes with repeated
    faces, a bowtie vertex, an orientation conflict, a soup and non-manifold edges
    (threshold 0, so that they are big enough)."""
    import subprocess
    import sys

    names = ["double_sided.obj", "hourglass_ico.obj", "moebius.obj", "soup.stl", "triple_vierbein.obj"]
    code = ("import sys, json, uvtool.connectivity as c\n"
            "c.NUMBA_PAYS = int(sys.argv[1])\n"
            "from uvtool.io import read_mesh\n"
            "from uvtool.metrics.info import mesh_info\n"
            "print(json.dumps([mesh_info(read_mesh(p))['mesh'] for p in sys.argv[2:]], sort_keys=True))\n"
            "print('numba' in sys.modules)")
    out = {}
    for threshold in ("0", str(10**12)):
        out[threshold] = subprocess.run([sys.executable, "-c", code, threshold, *(str(CORPUS / n) for n in names)],
                                        capture_output=True, text=True, check=True).stdout.strip().splitlines()
    assert out["0"][-1] == "True" and out[str(10**12)][-1] == "False"
    assert out["0"][0] == out[str(10**12)][0]
