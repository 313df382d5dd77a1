"""Vertex splitting along seams and chart finding."""

import numpy as np
import pytest

from uvtool import UVSet
from uvtool.seams import split_vertices, uv_charts
from uvtool.connectivity import topology

from conftest import random_mesh


def test_doc_example():
    s = split_vertices(np.array([[0, 1, 2], [2, 1, 3]]), np.array([[0, 1, 2], [4, 1, 3]]))
    assert s.vmap.tolist() == [0, 1, 2, 2, 3]
    assert s.amaps[0].tolist() == [0, 1, 2, 4, 3]
    assert s.F2.tolist() == [[0, 1, 2], [3, 1, 4]]


@pytest.mark.parametrize("seed", range(5))
def test_split_invariants_on_random_meshes(seed):
    m = random_mesh(seed)
    uv = m.uv_sets[0]
    V0, F0 = m.V.copy(), m.F.copy()
    s = split_vertices(m.F, uv.FUV)
    V2, UV2 = m.V[s.vmap], uv.UV[s.amaps[0]]
    np.testing.assert_array_equal(V2[s.F2], m.V[m.F])
    np.testing.assert_array_equal(UV2[s.F2], uv.UV[uv.FUV])
    # Each output vertex is one distinct (vertex, uv) corner.
    assert len(s.vmap) == len({(a, b) for a, b in zip(m.F.ravel(), uv.FUV.ravel())})
    assert (np.diff(s.vmap) >= 0).all()
    np.testing.assert_array_equal(m.V, V0)
    np.testing.assert_array_equal(m.F, F0)


@pytest.mark.parametrize("seed", range(40))
def test_split_matches_the_sorted_corner_tuples(seed):
    """Against the definition: output vertices are the distinct (vertex, attr...) corner
    tuples in sorted order; several attribute arrays, unused vertices, shared and split ones."""
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(1, 30)), int(rng.integers(1, 40))
    F = rng.integers(0, n, (m, 3))
    attrs = [F.copy() if rng.random() < 0.4 else rng.integers(0, int(rng.integers(1, 6)), (m, 3))
             for _ in range(int(rng.integers(0, 4)))]
    s = split_vertices(F, *attrs)
    tuples = sorted({t for t in zip(F.ravel().tolist(), *(a.ravel().tolist() for a in attrs))})
    assert s.vmap.tolist() == [t[0] for t in tuples]
    for k, amap in enumerate(s.amaps):
        assert amap.tolist() == [t[1 + k] for t in tuples]
    slot = {t: i for i, t in enumerate(tuples)}
    assert s.F2.ravel().tolist() == [slot[t] for t in zip(F.ravel().tolist(), *(a.ravel().tolist() for a in attrs))]


def test_per_vertex_attributes_split_nothing(square):
    s = split_vertices(square.F, square.F)
    assert s.vmap.tolist() == [0, 1, 2, 3] and (s.F2 == square.F).all()


def test_cube_charts_and_seams(cube):
    t = topology(cube.V, cube.F).counts
    assert t.genus == 0 and t.orientation_conflicts == 0
    c = uv_charts(topology(cube), cube.uv_sets[0])
    assert c.count == 6
    assert len(c.seam_edges) == 12  # every cube edge, none of the 6 diagonals
    assert len(set(c.labels[[0, 6]])) == 1  # the two triangles of side 0 share a chart


def test_charts_ignore_how_vertices_are_stored(cube):
    """A glTF-style copy (three vertices per face, UVs per vertex) has the same charts."""
    V = cube.V[cube.F.ravel()]
    UV = cube.uv_sets[0].UV[cube.uv_sets[0].FUV.ravel()]
    F = np.arange(36).reshape(12, 3)
    c = uv_charts(topology(V, F), UVSet(UV, F))
    assert c.count == 6 and len(c.seam_edges) == 12


def test_one_chart_without_seams(square):
    c = uv_charts(topology(square), square.uv_sets[0])
    assert c.count == 1 and len(c.seam_edges) == 0
