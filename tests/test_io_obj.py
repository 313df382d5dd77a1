"""OBJ reading and writing on hand-written files with known answers."""

import warnings
from pathlib import Path

import numpy as np
import pytest
from PIL import Image as PILImage

from uvtool import MeshReadError, UVToolWarning
from uvtool.io import read_mesh, write_mesh


def write(tmp_path, text, name="m.obj"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def test_quad_with_uvs_and_normals(tmp_path):
    path = write(
        tmp_path,
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n"
        "f 1/1/1 2/2/1 3/3/1 4/4/1\n",
    )
    m = read_mesh(path)
    assert m.F.tolist() == [[0, 1, 2], [0, 2, 3]]
    assert m.uv_sets[0].FUV.tolist() == [[0, 1, 2], [0, 2, 3]]
    assert m.FN.tolist() == [[0, 0, 0], [0, 0, 0]]
    assert m.uv_sets[0].UV[2].tolist() == [1.0, 1.0]


def test_ngon_fan_and_negative_indices(tmp_path):
    # Negative indices count back from the last vertex defined *before* the face.
    path = write(tmp_path, "v 0 0 0\nv 1 0 0\nv 2 1 0\nv 1 2 0\nv 0 1 0\nf -5 -4 -3 -2 -1\nv 5 5 5\n")
    m = read_mesh(path)
    assert m.F.tolist() == [[0, 1, 2], [0, 2, 3], [0, 3, 4]]
    assert len(m.V) == 6


def test_corner_forms(tmp_path):
    path = write(tmp_path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\n")
    m = read_mesh(path)
    assert not m.uv_sets and m.FN.tolist() == [[0, 0, 0]]
    path = write(tmp_path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.5\nf 1/1 2/1 3/1\n")
    m = read_mesh(path)
    assert m.uv_sets[0].UV.tolist() == [[0.5, 0.0]]  # a missing v defaults to 0


def test_corner_uvs_are_kept_not_merged(tmp_path):
    # Two faces share vertex 1 and 3 but use different vt there: a seam.
    path = write(
        tmp_path,
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt .5 0\nvt .5 1\nvt 0 1\nvt .6 0\nvt .6 1\nvt 1 1\n"
        "f 1/1 2/2 3/3\nf 1/4 3/6 4/7\n",
    )
    m = read_mesh(path)
    assert m.uv_sets[0].FUV.tolist() == [[0, 1, 2], [3, 5, 6]]


def test_mtllib_and_map_kd(tmp_path):
    PILImage.new("RGB", (4, 2), (255, 0, 0)).save(tmp_path / "tex.png")
    (tmp_path / "m.mtl").write_text("newmtl red\nKd 0.8 0.8 0.8\nmap_Kd -s 1 1 1 tex.png\nnewmtl blue\nKd 0 0 1\nd 0.5\n")
    path = write(
        tmp_path,
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
        "usemtl red\nf 1/1 2/2 3/3\nusemtl blue\nf 2/2 4/1 3/3\n",
    )
    m = read_mesh(path)
    assert [mat.name for mat in m.materials] == ["red", "blue"]
    assert m.FM.tolist() == [0, 1]
    assert m.materials[0].texture.pixels().shape == (2, 4, 3)
    assert m.materials[0].base_color == (1.0, 1.0, 1.0, 1.0)  # the texture replaces Kd
    assert m.materials[1].base_color == (0.0, 0.0, 1.0, 0.5)


def test_missing_mtllib_is_a_warning(tmp_path):
    path = write(tmp_path, "mtllib nope.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n")
    with pytest.warns(UVToolWarning, match="nope.mtl not found"):
        m = read_mesh(path)
    assert len(m.F) == 1


@pytest.mark.parametrize(
    "text, message",
    [
        ("v 0 0 0\nv 1 0 0\nf 1 2 3\n", "reference a vertex that does not exist"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n", "does not exist"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/2 2/1 3/1\n", "texture coordinate that does not exist"),
        ("v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "NaN or infinite"),
        ("v 0 0 0\nv 1 0 x\nv 0 1 0\nf 1 2 3\n", "line 2"),
        ("v 0 0 0\nv 1 0 0\n", "no faces"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "fewer than 3 corners"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 a 3\n", "cannot read face corner 'a'"),
        ("", "empty file"),
    ],
)
def test_bad_obj_gives_clear_error(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(MeshReadError, match=message) as err:
        read_mesh(path)
    assert "m.obj" in str(err.value)


def test_binary_garbage(tmp_path):
    p = tmp_path / "g.obj"
    p.write_bytes(bytes(range(256)) * 10)
    with pytest.raises(MeshReadError, match="binary data"):
        read_mesh(str(p))


def test_write_read_round_trip(tmp_path, square):
    out = tmp_path / "sq.obj"
    write_mesh(square, str(out))
    back = read_mesh(str(out))
    np.testing.assert_allclose(back.V, square.V)
    assert back.F.tolist() == square.F.tolist()
    np.testing.assert_allclose(back.uv_sets[0].corners(), square.uv_sets[0].corners())


def test_box_obj_with_negative_indices(corpus):
    """trimesh cannot read it (IndexError); the file has 26 v, 9 vt, 36 faces of which 12 quads."""
    m = read_mesh(str(corpus / "box.obj"))
    assert len(m.V) == 26 and len(m.F) == 48 and len(m.uv_sets[0].UV) == 9


_TRICKY = {
    "crlf and tabs": "v\t0 0 0\r\nv 1 0 0\r\nv 0 1 0 \r\nvt 0 0 0\r\nvt 1 0 0\r\nvt 0 1 0\r\nf\t1/1 2/2 3/3\r\n",
    "colours and w": "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nv 1 1 0 1 1 1\nf 1 2 3\nf 2 4 3\n",
    "mixed corners": "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvn 0 0 1\nf 1/1/1 2//1 3\nf 2/1 4/1 3/1\n",
    "short vt lines": "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.5\nvt 0.25 1\nvt 1 1 0\nf 1/1 2/2 3/3\n",
    "interleaved and negative": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 1 1 0\nf 2 -1 3\n# v 9 9 9\nf 1 2 -2\n",
    "materials": "mtllib none.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nusemtl a b\nf 2 4 3\n"
                 "usemtl c\nf 1 2 4\nusemtl a b\nf 1 4 3\n",
    "ngons, no final break": "v 0 0 0\nv 1 0 0\nv 2 1 0\nv 1 2 0\nv 0 1 0\nf 1 2 3 4 5\nf 5 4 3",
    "blank and comment lines": "\n# f 1 2 3\n\nv 0 0 0\n\nv 1 0 0\nv 0 1 0\n\n\nf 1 2 3\n\n",
}


@pytest.mark.parametrize("text", _TRICKY.values(), ids=_TRICKY.keys())
def test_bytes_scan_reads_as_the_line_reader(tmp_path, text, monkeypatch):
    """The vectorised scan of the common file and the line-by-line reader give the same mesh."""
    from uvtool.io import obj_lines

    def mesh_of(path):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the missing material library
            m = read_mesh(path)
        return [m.V, m.F, m.N, m.FN, m.face_materials, [x.name for x in m.materials],
                *(a for uv in m.uv_sets for a in (uv.UV, uv.FUV))]

    path = write(tmp_path, text)
    fast = mesh_of(path)
    assert obj_lines.scan_bytes(Path(path).read_bytes()) is not None  # the byte scan read it
    monkeypatch.setattr(obj_lines, "scan_bytes", lambda data: None)
    slow = mesh_of(path)
    assert len(fast) == len(slow)
    for a, b in zip(fast, slow):
        assert (a is None and b is None) or (isinstance(a, list) and a == b) or np.array_equal(a, b)


def test_bytes_scan_takes_odd_files_to_the_line_reader(tmp_path):
    from uvtool.io import obj_lines

    assert obj_lines.scan_bytes(b"v 0 0 0\n v 1 0 0\n") is None  # indented
    assert obj_lines.scan_bytes(b"v 0 0 0\rv 1 0 0\r") is None  # old Mac line breaks
    assert obj_lines.scan_bytes(b"v 0 0 \\\n0\n") is None  # continued line
    # ... which reads them: indented lines and a continued face.
    m = read_mesh(write(tmp_path, "  v 0 0 0\n v 1 0 0\nv 0 1 0\n\tf 1 2 \\\n3\n"))
    assert m.F.tolist() == [[0, 1, 2]] and m.V[1].tolist() == [1.0, 0.0, 0.0]
    scan = obj_lines.scan_bytes(b"v 1 2 3\nvt 4 5\nf 1/1 1/1 1/1 1/1\n")
    assert scan.v.text.split() == [b"1", b"2", b"3"] and scan.vt.tokens.tolist() == [2] and scan.f.tokens.tolist() == [4]
    assert scan.counts.tolist() == [[1, 1, 0]]
