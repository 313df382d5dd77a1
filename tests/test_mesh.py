"""The Mesh data model: dtypes, validation, immutability."""

import numpy as np
import pytest

from uvtool import Mesh, MeshDataError, UVSet


def test_dtypes_and_read_only(square):
    assert square.V.dtype == np.float64 and square.F.dtype == np.int64
    with pytest.raises(ValueError):
        square.V[0, 0] = 5


def test_inputs_are_not_frozen_or_copied_into():
    V = np.zeros((3, 3))
    m = Mesh(V, [[0, 1, 2]])
    V[0, 0] = 1.0  # the caller's array stays writable
    assert V.flags.writeable and m.F.dtype == np.int64


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(V=np.zeros((3, 2)), F=[[0, 1, 2]]), "shape"),
        (dict(V=np.zeros((3, 3)), F=[[0, 1, 3]]), "outside"),
        (dict(V=[[0, 0, 0], [1, 0, 0], [0, np.nan, 0]], F=[[0, 1, 2]]), "NaN"),
        (dict(V=np.zeros((3, 3)), F=[[0.0, 1.5, 2.0]]), "integers"),
        (dict(V=np.zeros((3, 3)), F=[[0, 1, 2]], uv_sets=(UVSet(np.zeros((1, 2)), [[0, 0, 0], [0, 0, 0]]),)), "UV set 0"),
    ],
)
def test_invalid_meshes(kwargs, message):
    with pytest.raises(MeshDataError, match=message):
        Mesh(**kwargs)


def test_uv_missing_suggests_commands():
    m = Mesh(np.eye(3), [[0, 1, 2]], name="tri")
    with pytest.raises(MeshDataError, match="uvtool project"):
        m.uv(0)


def test_replace_of_metadata_shares_the_checked_arrays_and_other_changes_are_checked():
    from uvtool import Mesh
    from uvtool.errors import MeshDataError

    m = Mesh(np.eye(3), np.array([[0, 1, 2]]), name="a")
    r = m.replace(name="b", source="/x.obj")
    assert (r.name, r.source, m.name, m.source) == ("b", "/x.obj", "a", None)
    assert r.V is m.V and r.F is m.F and r == m.replace(name="b", source="/x.obj")
    with pytest.raises(MeshDataError, match="index"):
        m.replace(F=np.array([[0, 1, 3]]))
    with pytest.raises(Exception):
        r.name = "c"  # still frozen
