"""The I/O front door: formats, sniffing, atomic writes, protected inputs, PLY/STL/OFF."""

import os

import numpy as np
import pytest

from uvtool import MeshReadError, MeshWriteError
from uvtool.io import read_mesh, write_mesh


def test_unsupported_and_missing(tmp_path):
    with pytest.raises(MeshReadError, match=r"unsupported extension '\.xyz'"):
        read_mesh(str(tmp_path / "a.xyz"))
    with pytest.raises(MeshReadError, match="cannot read"):
        read_mesh(str(tmp_path / "missing.obj"))
    with pytest.raises(MeshReadError, match="is a directory"):
        read_mesh(_dir_named(tmp_path, "d.obj"))


def _dir_named(tmp_path, name):
    d = tmp_path / name
    d.mkdir()
    return str(d)


def test_wrong_extension_is_named(tmp_path, square):
    write_mesh(square, str(tmp_path / "sq.glb"))
    os.rename(tmp_path / "sq.glb", tmp_path / "sq.obj")
    with pytest.raises(MeshReadError, match="look like GLB, not OBJ"):
        read_mesh(str(tmp_path / "sq.obj"))
    (tmp_path / "p.stl").write_text("ply\nformat ascii 1.0\n")
    with pytest.raises(MeshReadError, match="look like PLY"):
        read_mesh(str(tmp_path / "p.stl"))


@pytest.mark.parametrize("ext", ["ply", "stl", "off"])
def test_garbage_trimesh_formats(tmp_path, ext):
    p = tmp_path / f"g.{ext}"
    p.write_bytes(b"\x01\x02garbage" * 3)
    with pytest.raises(MeshReadError, match="g." + ext):
        read_mesh(str(p))


def test_binary_stl_is_read_as_trimesh_reads_it_with_corners_shared(tmp_path):
    """Binary STL by numpy: the surface trimesh's loader gives (a vertex per corner, in file
    order) with exactly equal corners made one vertex, numbered in order of first occurrence
    (two facets sharing an edge share its two vertices; a degenerate facet is kept), a header
    that starts with "solid" still binary, NaN refused with the same message, an empty one
    refused, and a size that does not say binary left to trimesh (ASCII: the next test)."""
    import io as stdio
    import struct

    import trimesh

    from uvtool.io import _binary_stl

    rng = np.random.default_rng(3)
    tri = rng.standard_normal((7, 3, 3)).astype(np.float32)
    tri[1, 0], tri[1, 2] = tri[0, 2], tri[0, 1]  # facet 1 shares facet 0's edge, reversed
    tri[4] = tri[3, 0]  # a facet of one point, three times
    tri[5, 1], tri[6, 1] = 0.0, -0.0  # the same point

    def binary(triangles, header=b"binary"):
        rows = b"".join(struct.pack("<12fH", *np.zeros(3), *t.ravel(), 0) for t in triangles)
        return header.ljust(80, b" ") + struct.pack("<I", len(triangles)) + rows

    for header in (b"binary", b"solid looks like ASCII but is not"):
        data = binary(tri, header)
        (tmp_path / "b.stl").write_bytes(data)
        mine = read_mesh(str(tmp_path / "b.stl"))
        theirs = trimesh.load(stdio.BytesIO(data), file_type="stl", process=False, force="mesh")
        corners = np.asarray(theirs.vertices, dtype=np.float64)[np.asarray(theirs.faces)]
        np.testing.assert_array_equal(mine.V[mine.F], corners)
        assert mine.V.dtype == np.float64 and mine.F.dtype == np.int64 and mine.name == "b"
        assert len(mine.V) == 21 - 2 - 3 - 1 and mine.F[:2].tolist() == [[0, 1, 2], [2, 3, 1]]
        assert mine.F[4].tolist() == [mine.F[3, 0]] * 3 and mine.F[6, 1] == mine.F[5, 1]
        assert mine.F.max() == len(mine.V) - 1 and (np.diff(np.maximum.accumulate(mine.F.ravel())) <= 1).all()
    bad = tri.copy()
    bad[2, 1, 0] = np.nan
    (tmp_path / "n.stl").write_bytes(binary(bad))
    with pytest.raises(MeshReadError, match="1 vertex position"):
        read_mesh(str(tmp_path / "n.stl"))
    (tmp_path / "e.stl").write_bytes(binary(tri[:0]))
    with pytest.raises(MeshReadError, match="no faces"):
        read_mesh(str(tmp_path / "e.stl"))
    assert _binary_stl(binary(tri)[:-1], "cut.stl") is None  # a size that does not say binary


def test_ply_off_read_without_merging_stl_with_corners_shared(tmp_path):
    (tmp_path / "t.off").write_text("OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n")
    m = read_mesh(str(tmp_path / "t.off"))
    assert m.F.tolist() == [[0, 1, 2], [0, 2, 3]]
    (tmp_path / "t.ply").write_text(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "property float s\nproperty float t\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0 0 0\n1 0 0 1 0\n0 1 0 0 1\n3 0 1 2\n"
    )
    m = read_mesh(str(tmp_path / "t.ply"))
    assert m.uv_sets and m.uv_sets[0].UV.tolist() == [[0, 0], [1, 0], [0, 1]]
    facet = "facet normal 0 0 1\nouter loop\nvertex {} {} 0\nvertex {} {} 0\nvertex {} {} 0\nendloop\nendfacet\n"
    (tmp_path / "t.stl").write_text("solid t\n" + facet.format(0, 0, 1, 0, 1, 1) + facet.format(0, 0, 1, 1, 0, 1)
                                    + "endsolid t\n")
    m = read_mesh(str(tmp_path / "t.stl"))  # ASCII STL: corners shared as in binary ones
    assert m.F.tolist() == [[0, 1, 2], [0, 2, 3]] and m.V[:, :2].tolist() == [[0, 0], [1, 0], [1, 1], [0, 1]]


def test_nan_in_ply_is_an_error(tmp_path):
    (tmp_path / "n.ply").write_text(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 nan\n1 0 0\n0 1 0\n3 0 1 2\n"
    )
    with pytest.raises(MeshReadError, match="NaN"):
        read_mesh(str(tmp_path / "n.ply"))


def test_writes_are_atomic_and_never_overwrite_inputs(tmp_path, square):
    src = tmp_path / "sq.obj"
    write_mesh(square, str(src))
    m = read_mesh(str(src))
    before = src.read_bytes()
    with pytest.raises(MeshWriteError, match="refusing to overwrite an input"):
        write_mesh(m, str(src))
    assert src.read_bytes() == before
    write_mesh(m, str(tmp_path / "out.glb"))
    assert sorted(os.listdir(tmp_path)) == ["out.glb", "sq.obj"]  # no temporary files left


def test_failed_write_leaves_nothing(tmp_path, square, monkeypatch):
    import uvtool.io as uio

    def boom(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(uio.os, "replace", boom)
    with pytest.raises(MeshWriteError, match="No space left"):
        write_mesh(square, str(tmp_path / "x.glb"))
    assert os.listdir(tmp_path) == []


def test_bad_output_paths(tmp_path, square):
    with pytest.raises(MeshWriteError, match="does not exist"):
        write_mesh(square, str(tmp_path / "nope" / "x.glb"))
    with pytest.raises(MeshWriteError, match="cannot write '.stl'"):
        write_mesh(square, str(tmp_path / "x.stl"))


def test_obj_bakes_texture_transform_into_uvs(tmp_path, square):
    from uvtool import Material, TextureTransform

    mesh = square.replace(materials=(Material(transform=TextureTransform(offset=(0.5, 0.0))),))
    write_mesh(mesh, str(tmp_path / "t.obj"))
    back = read_mesh(str(tmp_path / "t.obj"))
    np.testing.assert_allclose(back.uv_sets[0].UV, square.uv_sets[0].UV + [0.5, 0.0])
