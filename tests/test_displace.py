"""`uvtool displace`: midpoint subdivision, heights from a map, seams kept closed."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import DATA, assert_valid_gltf, grid, run_cli

from uvtool import Mesh, UVSet, topology
from uvtool.errors import MeshDataError
from uvtool.mesh import CLAMP_TO_EDGE
from uvtool.texture.displace import displace, subdivide

# A 2 x 2 grey image (row 0 is the top, v = 1): heights TL 0, TR 1/3, BL 2/3, BR 1.
PIXELS = np.array([[[0] * 3, [85] * 3], [[170] * 3, [255] * 3]], np.uint8)


def expected_height(u, v):
    """Bilinear between texel centres at 0.25 and 0.75, clamped beyond them."""
    cu, cv = np.clip((u - 0.25) / 0.5, 0, 1), np.clip((v - 0.25) / 0.5, 0, 1)
    tl, tr, bl, br = 0.0, 1 / 3, 2 / 3, 1.0
    return (1 - cv) * ((1 - cu) * bl + cu * br) + cv * ((1 - cu) * tl + cu * tr)


def test_subdivision_splits_every_face_in_four_and_keeps_seams():
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    F = np.array([[0, 1, 2], [0, 2, 3]])
    FUV = np.array([[0, 1, 2], [3, 4, 5]])  # the diagonal is a seam: its two sides have their own UVs
    UV = np.array([[0, 0], [1, 0], [1, 1], [0, 0.5], [1, 0.5], [1, 1]], float)
    V2, F2, [(UV2, FUV2)] = subdivide(V, F, (UV, FUV))
    assert len(V2) == 4 + 5 and len(F2) == 8  # 5 edges, one midpoint each
    assert len(UV2) == 6 + 6  # each face's 3 UV edges (no UV edge shared across the seam)
    np.testing.assert_allclose(V2[F2[3]].mean(axis=0), V[F[0]].mean(axis=0))  # the middle face keeps the centroid
    np.testing.assert_allclose(UV2[FUV2[0]], [[0, 0], [0.5, 0], [0.5, 0.5]])


@pytest.mark.parametrize("midlevel", [0.0, 0.5])
def test_a_plane_lands_on_the_height_image_exactly(midlevel):
    V, F = grid(1)
    plane = Mesh(V, F, (UVSet(V[:, :2], F),))
    out = displace(plane, "image", 0.2, subdivisions=2, image=PIXELS, wrap=(CLAMP_TO_EDGE, CLAMP_TO_EDGE),
                   midlevel=midlevel).mesh
    assert len(out.F) == 2 * 16
    x, y, z = out.V.T
    np.testing.assert_allclose(z, 0.2 * (expected_height(x, y) - midlevel), atol=1e-12)
    np.testing.assert_allclose(out.V[:, :2], np.round(out.V[:, :2] * 4) / 4)  # vertices on the 1/4 lattice
    assert np.all(out.N[:, 2] > 0)  # normals recomputed from the displaced surface, still facing up


def test_seams_do_not_open(cube):
    """Every edge of the cube is a UV seam (each side has its own atlas cell) and the map
    is noise: vertices on both sides of a seam still move as one."""
    image = np.random.default_rng(0).integers(0, 256, (16, 16, 3), dtype=np.uint8)
    out = displace(cube, "image", 0.1, subdivisions=3, image=image).mesh
    topo = topology(out)
    assert topo.counts.boundary_edges == 0 and topo.counts.components == 1
    assert np.unique(np.round(out.V, 12), axis=0).shape[0] == len(out.V)  # no position duplicated
    assert topo.counts.genus == 0 and topo.counts.non_manifold_edges == 0
    assert np.ptp(np.linalg.norm(out.V - 0.5, axis=1)) > 0.01  # the surface did move, by varying amounts


def test_max_edge_sets_the_levels_and_huge_subdivisions_are_refused(cube):
    out = displace(cube, "noise", 0.01, max_edge=0.3)  # longest edge sqrt 2: 3 halvings reach 0.18
    assert out.report["subdivisions"] == 3 and len(out.mesh.F) == 12 * 64
    with pytest.raises(MeshDataError, match="over the limit"):
        displace(cube, "noise", 0.01, subdivisions=12)


def test_cli_writes_the_displaced_mesh_and_the_normal_mapped_pair(tmp_path, validate_gltf):
    hi, lo = tmp_path / "hi.glb", tmp_path / "lo.glb"
    r = run_cli("displace", DATA / "spot.obj", "-o", hi, "--map", "turbulence", "--height", "0.02", "--subdivide", "1",
                "--bake-normal", lo, "--resolution", "64")
    assert r.exit_code == 0, r.output
    report = json.loads(r.stdout)
    assert report["subdivisions"] == 1 and report["faces"] == 4 * 5856 and report["normal_map"] == str(lo)
    assert_valid_gltf(validate_gltf(hi, lo))
    data = lo.read_bytes()
    doc = json.loads(data[20 : 20 + int.from_bytes(data[12:16], "little")])
    assert "normalTexture" in doc["materials"][0]
    # A layout whose faces overlap: the bake refuses before either file is written, and names the flag that
    # lets it through (displace has it, as bake does).
    folded, hi2, lo2 = tmp_path / "folded.glb", tmp_path / "hi2.glb", tmp_path / "lo2.glb"
    assert run_cli("project", "planar", DATA / "spot.obj", "-o", folded).exit_code == 0  # front and back on one square
    args = ("displace", folded, "-o", hi2, "--map", "noise", "--height", "0.2", "--bake-normal", lo2, "--resolution", "64")
    r = run_cli(*args)
    assert r.exit_code == 1 and "--allow-shared-texels" in r.stderr and not hi2.exists() and not lo2.exists()
    r = run_cli(*args, "--allow-shared-texels")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["normal_map"] == str(lo2) and hi2.exists()
    r = run_cli("displace", DATA / "spot.obj", "-o", hi, "--map", "image:nope.png", "--height", "1")
    assert r.exit_code == 1 and "nope.png" in r.stderr
    r = run_cli("displace", DATA / "spot.obj", "-o", hi, "--map", "bogus", "--height", "1")
    assert r.exit_code == 2 and "height map" in r.stderr

