"""Ambient occlusion bakes against known answers.

With cosine-weighted directions, the directions project uniformly onto the unit
disk (Malley), so the occluded share of a hemisphere is an area of that disk.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import _need, grid

from uvtool import Mesh, UVSet
from uvtool.texture.baker import bake_image

try:
    import embreex  # noqa: F401
except ImportError:
    embreex = None


@pytest.fixture(autouse=True)
def _embree():
    _need(embreex is not None, "embreex is not installed (make install adds uvtool[ao])")


def ao(mesh: Mesh, size: int, rays: int, **params) -> np.ndarray:
    r = bake_image(mesh, f"ao:{rays}", size=size, samples=1, padding=0, mipmaps=False, params=params)
    return r.image[..., 0].astype(float) / 255.0


def test_open_plane_is_one_everywhere():
    V, F = grid(8)
    mesh = Mesh(V, F, (UVSet(V[:, :2], F),))
    img = ao(mesh, 16, 64)
    assert img.min() == 1.0


def test_floor_beside_a_wall_matches_the_disk_area():
    """A floor point at distance x from a wall, hits within D occluding: the rays
    towards the wall with horizontal component sin(theta) cos(phi) > a = x / D are
    the disk points X > a, so AO = 1 - (acos a - a sqrt(1 - a^2)) / pi."""
    V, F = grid(16)  # the floor [0,1]^2 at z = 0, UVs = (x, y)
    wall_V = np.array([[0, -10, 0], [0, 11, 0], [0, 11, 20], [0, -10, 20]], float)
    wall_F = np.array([[0, 1, 2], [0, 2, 3]]) + len(V)
    UV = np.vstack([V[:, :2], np.full((4, 2), 2.0)])  # the wall lies outside the texture: it occludes, is not baked
    mesh = Mesh(np.vstack([V, wall_V]), np.vstack([F, wall_F]), (UVSet(UV, np.vstack([F, wall_F])),))
    D = 0.6
    img = ao(mesh, 32, 256, ao_distance=D)
    x = (np.arange(32) + 0.5) / 32
    a = np.minimum(x / D, 1.0)
    expected = 1.0 - (np.arccos(a) - a * np.sqrt(1.0 - a * a)) / np.pi
    measured = img.mean(axis=0)  # image columns are x; rows (y) are repeats of the same answer
    assert np.abs(measured - expected).max() < 0.02, np.round(measured - expected, 3)


def test_bottom_of_a_hemispherical_bowl_is_one_half():
    """From the bottom of a bowl (the lower half of a unit sphere, seen from inside), a
    ray at polar angle theta meets the sphere again at height cos(2 theta): it leaves
    through the rim when theta < 45 degrees, a cosine-weighted share sin^2 45 = 1/2."""
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=5)
    V, F = np.asarray(s.vertices), np.asarray(s.faces)
    keep = (V[F][:, :, 2] <= 1e-9).all(axis=1)
    F = F[keep][:, ::-1]  # normals point inwards
    UV = (V[:, :2] + 1.0) / 2.0
    mesh = Mesh(V, F, (UVSet(UV, F),))
    img = ao(mesh, 33, 2048)
    centre = img[16, 16]  # texel centre (0.5, 0.5): the bowl's bottom
    assert centre == pytest.approx(0.5, abs=0.04)


def _box(inward: bool = True):
    """The unit cube's 12 triangles, facing in (or out)."""
    import trimesh

    box = trimesh.creation.box()
    V, F = np.asarray(box.vertices, float), np.asarray(box.faces)
    return V, (F[:, ::-1] if inward else F)


def test_rays_inside_a_closed_box_never_leave_whatever_the_packet():
    """Inside a closed cube every ray hits a wall; 5 and 13 rays leave packets part-filled."""
    from uvtool.texture.occlusion import Occluder, ambient_occlusion

    V, F = _box()
    occluder = Occluder(V, F)
    rng = np.random.default_rng(3)
    P = rng.uniform(-0.4, 0.4, (200, 3))
    N = rng.normal(size=(200, 3))
    for rays in (1, 5, 13, 64):
        assert ambient_occlusion(occluder, V, P, N, N / np.linalg.norm(N, axis=1, keepdims=True), rays).max() == 0.0


def test_packets_of_four_and_of_eight_agree_exactly():
    """The same rays traced four or eight at a time (CPUs without AVX get four) give the same answers, and a
    ray counts as open exactly when it misses: points above the box see the box below them only."""
    from uvtool.texture import embree
    from uvtool.texture.occlusion import Occluder, ambient_occlusion

    V, F = _box(inward=False)
    occluder = Occluder(V, F)
    rng = np.random.default_rng(4)
    P = np.column_stack([rng.uniform(-2, 2, (500, 2)), rng.uniform(0.6, 1.5, 500)])
    N = rng.normal(size=(500, 3))
    N[:50] = (0.0, 0.0, 2.0)  # facing away from the box: open
    G = N / np.linalg.norm(N, axis=1, keepdims=True)
    eight = ambient_occlusion(occluder, V, P, N, G, 37, distance=10.0, seed=9)
    occluder.scene.width, occluder.packet = 4, embree.packet_function(4)
    four = ambient_occlusion(occluder, V, P, N, G, 37, distance=10.0, seed=9)
    assert np.array_equal(eight, four)
    assert (eight[:50] == 1.0).all() and 0.0 < eight.min() < 1.0


def test_embree_missing_is_a_clear_error(monkeypatch):
    import builtins

    from uvtool.errors import MeshDataError
    from uvtool.texture import embree

    real = builtins.__import__

    def no_embreex(name, *args, **kwargs):
        if name.startswith("embreex"):
            raise ImportError(name)
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_embreex)
    embree._library.cache_clear()
    try:
        with pytest.raises(MeshDataError, match=r"uvtool\[ao\]"):
            embree.Scene(*_box())
    finally:
        embree._library.cache_clear()


def test_cli_bakes_ao_into_the_occlusion_slot(tmp_path, validate_gltf):
    import json

    from conftest import DATA, assert_valid_gltf, run_cli

    out = tmp_path / "ao.glb"
    r = run_cli("bake", DATA / "spot.obj", "-o", out, "--source", "ao:16", "--resolution", "64", "--ao-distance", "0.3")
    assert r.exit_code == 0, r.output
    report = json.loads(r.stdout)
    assert report["target"] == "occlusion" and report["kind"] == "data"
    assert report["ao"] == {"rays_per_texel": 16, "distance": 0.3}
    assert_valid_gltf(validate_gltf(out))
    data = out.read_bytes()
    doc = json.loads(data[20 : 20 + int.from_bytes(data[12:16], "little")])
    assert "occlusionTexture" in doc["materials"][0]
