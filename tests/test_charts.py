"""Chart growth: roughness and the smoothed normals rough surfaces grow on."""

import numpy as np
import pytest
import trimesh

import uvtool.unwrapping.charts as charts
from uvtool import Mesh, unwrap
from uvtool.connectivity import topology
from uvtool.geometry import cross_normals


def _sphere(subdivisions: int, noise: float):
    s = trimesh.creation.icosphere(subdivisions=subdivisions)
    V = np.asarray(s.vertices) * (1 + noise * np.random.default_rng(0).standard_normal((len(s.vertices), 1)))
    return V, np.asarray(s.faces, dtype=np.int64)


def _roughness(V, F):
    n = cross_normals(V, F)
    areas = np.linalg.norm(n, axis=1)
    start, nbr = charts.face_adjacency(topology(V, F).Fw)
    return charts.roughness(start, nbr, n / areas[:, None], areas)


def _hinge(degrees: float):
    """Two unit right triangles sharing the edge 0-1, at ``degrees`` from each other."""
    t = np.radians(degrees)
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -np.cos(t), np.sin(t)]])
    return V, np.array([[0, 1, 2], [0, 3, 1]])


def test_roughness_by_hand():
    """A flat grid: every normal equals its neighbours' mean, 0 degrees. Two
    equal triangles at 30 degrees: each one's mean with its neighbour lies
    halfway, 15 degrees. At 90 degrees they are across a crease, which does
    not count: 0 (a box is not rough)."""
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    assert _roughness(V, np.array([[0, 1, 3], [0, 3, 2]])) == 0.0
    assert _roughness(*_hinge(30.0)) == pytest.approx(15.0, abs=1e-9)
    assert _roughness(*_hinge(90.0)) == 0.0


def test_smooth_and_noisy_spheres():
    assert _roughness(*_sphere(5, 0.0)) < 1.0
    assert _roughness(*_sphere(5, 0.02)) > charts.ROUGH_DEGREES


def test_a_rough_surface_grows_charts_on_smoothed_normals(monkeypatch):
    V, F = _sphere(5, 0.02)
    smoothed = charts.segment(V, F)
    assert smoothed.smoothing == charts.SMOOTHING_ITERATIONS
    monkeypatch.setattr(charts, "ROUGH_DEGREES", np.inf)
    raw = charts.segment(V, F)
    assert raw.smoothing == 0
    assert smoothed.count * 10 < raw.count  # measured: 15 against 1,498


def test_the_unwrap_of_a_rough_surface_is_valid_and_says_it_smoothed():
    V, F = _sphere(4, 0.02)  # 5,120 faces, roughness 11.5
    r = unwrap(Mesh(V, F), "auto")
    assert r.info["normal_smoothing"] == charts.SMOOTHING_ITERATIONS
    assert r.info["roughness_degrees"] > charts.ROUGH_DEGREES
    inj = r.report["injectivity"]
    assert inj["flipped_faces"] == inj["overlapping_face_pairs"] == inj["zero_area_uv_faces"] == 0
