"""`uvtool seams`: counts on known layouts, the split output, welding, polylines."""

import json

import numpy as np
from conftest import CORPUS, DATA

from uvtool.io import read_mesh, write_mesh


def test_cube_seams(tmp_path, cube, run):
    write_mesh(cube, str(tmp_path / "cube.obj"))
    r = run("seams", tmp_path / "cube.obj", "--json", "--seams-out", tmp_path / "s.json", "-o", tmp_path / "split.obj")
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["charts"] == 6 and s["seam_edges"] == 12
    assert s["length_3d"] == np.float64(12.0)
    # Each of the 12 unit edges appears twice in UV; cells are 0.8/3 wide and 0.8/2 high.
    assert abs(s["length_uv"] - (12 * 0.8 / 3 + 12 * 0.8 / 2)) < 1e-12
    assert s["split_vertices"] == 24 and s["duplicated_vertices"] == 16
    split = read_mesh(str(tmp_path / "split.obj"))
    assert len(split.V) == 24 and (split.uv_sets[0].FUV == split.F).all()
    np.testing.assert_allclose(split.V[split.F], cube.V[cube.F])
    lines = json.loads((tmp_path / "s.json").read_text())["polylines"]
    assert sum(len(line) - 1 for line in lines) == 12


def test_weld_merges_duplicates(tmp_path, corpus, run):
    r = run("seams", CORPUS / "Duck.glb", "--json", "--weld")
    s = json.loads(r.stdout)
    assert r.exit_code == 0 and s["welded_vertices"] == 122  # Duck stores vertices split by normal too
    assert s["charts"] == 10


def test_no_uvs_is_a_clear_error(corpus, run):
    r = run("seams", CORPUS / "hourglass_ico.obj")
    assert r.exit_code == 1 and "no UVs" in r.stderr and "uvtool project" in r.stderr


def test_table_output(run):
    r = run("seams", DATA / "spot.obj")
    assert r.exit_code == 0 and "seam_edges" in r.stdout
