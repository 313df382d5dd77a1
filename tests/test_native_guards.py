"""Native code that can die on bad input, and what keeps every call of it safe.

==========================================  ==========================================================
native call                                  guard
==========================================  ==========================================================
xatlas (the whole mesh)                      isolated: a spawned worker (uvtool.isolation); a crash is an
                                             error naming it (test_unwrap.py::
                                             test_xatlas_known_crasher_is_a_clear_error)
igl.lscm, igl.slim_precompute/solve,         validated: chart_checks.is_manifold (every half-edge once, every
igl.cotmatrix, igl.vector_area_matrix        edge in <= 2 faces, every vertex used). Unguarded, igl.lscm
                                             segfaulted or hung here on a chart of three faces round one
                                             edge and hung on a triangle beside an unused vertex.
igl.boundary_loop, igl.harmonic,             validated: chart_checks.is_disk (manifold, one boundary loop,
igl.map_vertices_to_circle, igl.arap_*       Euler characteristic 1)
numba kernels (rasterisers, overlap test,    validated: faces with NaN, infinite or huge UVs (beyond
certificate, texel maps)                     geometry.UV_LIMIT) never reach them; positions beyond
                                             geometry.POSITION_LIMIT are refused when a Mesh is made
                                             (test_properties.py, test_hostile.py, and below)
Embree ray casts (bake --source ao)          validated: the same Mesh checks (finite positions within
                                             POSITION_LIMIT, indices in range)
==========================================  ==========================================================

Every chart below goes through each method's guarded entry point in one spawned
worker, so a crash or a hang fails the test instead of killing the suite.
"""

from __future__ import annotations

import numpy as np
import pytest

from uvtool import Mesh
from uvtool.errors import MeshDataError
from uvtool.isolation import run_isolated
from uvtool.unwrapping.param import METHODS


def hostile_charts():
    """(name, V, F) charts that no well-behaved mesh gives."""
    rng = np.random.default_rng(7)
    V = rng.standard_normal((8, 3))
    tri = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [5, 5, 5]])
    return [
        ("three faces round one edge", tri[:5], np.array([[0, 1, 2], [0, 1, 3], [0, 1, 4]])),
        ("a triangle beside an unused vertex", tri, np.array([[1, 2, 3]])),
        ("a face repeating a vertex", tri[:3], np.array([[0, 1, 1], [0, 1, 2]])),
        ("the same face twice", tri[:3], np.array([[0, 1, 2], [0, 1, 2]])),
        ("a face and its reverse", tri[:3], np.array([[0, 1, 2], [0, 2, 1]])),
        ("a closed tetrahedron", tri[:4] + [0, 0, 0.5], np.array([[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]])),
        ("a bow tie", np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]]),
         np.array([[0, 1, 2], [0, 3, 4]])),
        ("two separate triangles", np.vstack([tri[:3], tri[:3] + 3]), np.array([[0, 1, 2], [3, 4, 5]])),
        ("coincident vertices", np.zeros((3, 3)), np.array([[0, 1, 2]])),
        ("collinear vertices", np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]]), np.array([[0, 1, 2]])),
        ("a random soup", V, rng.integers(0, 8, (12, 3))),
    ]


def parametrize_all(method):
    """Each hostile chart through ``method``: 'uvs' (finite), or the name of what it raised."""
    from uvtool.unwrapping.param import ChartFailed, parametrize

    out = {}
    for name, V, F in hostile_charts():
        try:
            UV = parametrize(V, F, method, np.array([0.0, 0.0, 1.0]))
            out[name] = "uvs" if np.isfinite(UV).all() else "non-finite"
        except ChartFailed:
            out[name] = "ChartFailed"
        except Exception as exc:  # noqa: BLE001 (any clean exception is a result; only a death is not)
            out[name] = type(exc).__name__
    return out


@pytest.mark.parametrize("method", METHODS)
def test_hostile_charts_never_kill_or_hang_the_solvers(method):
    results = run_isolated(parametrize_all, method, timeout=120, what=method)
    assert set(results) == {name for name, _, _ in hostile_charts()}
    assert "non-finite" not in results.values()
    if method in ("lscm", "slim", "harmonic", "arap"):
        for name in ("three faces round one edge", "a triangle beside an unused vertex", "the same face twice"):
            assert results[name] == "ChartFailed", (name, results[name])


def test_positions_whose_products_overflow_are_refused():
    with pytest.raises(MeshDataError, match="beyond"):
        Mesh(np.array([[0.0, 0, 0], [1e200, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]]))
    Mesh(np.array([[0.0, 0, 0], [1e30, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]]))  # large is fine
