"""Property tests of the stages (hypothesis): random small meshes with degenerate,
duplicate, non-finite-UV and huge-coordinate faces through project, unwrap,
analyze and bake. Each stage returns a result whose report is strict JSON, or
raises a UVToolError (the CLI's "Error: ..." with exit 1): never another
exception."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uvtool import Mesh, UVSet, analyze, bake, project, unwrap
from uvtool.errors import UVToolError

# 25 examples a test in the suite (fixed: derandomised); `make fuzz` runs UVTOOL_PROPERTY_EXAMPLES=500.
SETTINGS = settings(max_examples=int(os.environ.get("UVTOOL_PROPERTY_EXAMPLES", 25)), deadline=None,
                    suppress_health_check=[HealthCheck.too_slow], derandomize=True)

coordinate = st.one_of(st.floats(-10, 10, allow_nan=False), st.sampled_from([0.0, 1e-12, 1e12, -1e15, 1e30]))
uv_value = st.one_of(st.floats(-3, 3, allow_nan=False), st.sampled_from([float("nan"), float("inf"), 1e20, -1e13]))


@st.composite
def meshes(draw, with_uvs: bool = True) -> Mesh:
    n = draw(st.integers(3, 10))
    V = np.array(draw(st.lists(st.tuples(coordinate, coordinate, coordinate), min_size=n, max_size=n)))
    m = draw(st.integers(1, 14))
    F = np.array(draw(st.lists(st.tuples(*[st.integers(0, n - 1)] * 3), min_size=m, max_size=m)))
    if draw(st.booleans()):  # a duplicate face
        F = np.vstack([F, F[:1]])
    uv_sets = ()
    if with_uvs:
        UV = np.array(draw(st.lists(st.tuples(uv_value, uv_value), min_size=n, max_size=n)))
        uv_sets = (UVSet(UV, F),)
    return Mesh(V, F, uv_sets, name="random")


def _strict(report: dict) -> None:
    json.dumps(report, allow_nan=False)


def _either(fn):
    """A result, or a UVToolError: nothing else may escape."""
    try:
        return fn()
    except UVToolError:
        return None


@SETTINGS
@given(meshes(with_uvs=False), st.sampled_from(["planar", "spherical", "cylindrical", "cubemap", "box"]))
def test_project(mesh, method):
    r = _either(lambda: project(mesh, method))
    if r is not None:
        _strict(r.report)
        assert np.isfinite(r.mesh.uv(0).UV).all()


@SETTINGS
@given(meshes())
def test_analyze(mesh):
    r = _either(lambda: analyze(mesh, resolution=64))
    if r is not None:
        _strict(r.report)


@pytest.mark.slow
@SETTINGS
@given(meshes(with_uvs=False), st.sampled_from(["auto", "lscm", "planar"]))
def test_unwrap(mesh, method):
    r = _either(lambda: unwrap(mesh, method))
    if r is not None:
        _strict(r.report)
        inj = r.report["injectivity"]
        if method == "auto":  # auto either refuses or gives a usable layout
            assert inj["flipped_faces"] == inj["overlapping_face_pairs"] == 0


@SETTINGS
@given(meshes(), st.sampled_from(["checker", "uvgrid", "noise"]))
def test_bake(mesh, source):
    r = _either(lambda: bake(mesh, source, resolution=16, samples=1, allow_shared_texels=True))
    if r is not None:
        _strict(r.report)
        assert r.texture.image.shape[:2] == (16, 16)
