"""glTF/GLB reading and writing: hand-built documents, round trips, the Khronos validator."""

import base64
import json
import struct

import numpy as np
import pytest

from uvtool import Material, MeshReadError, TextureTransform, UVSet
from uvtool.io import read_mesh, write_mesh
from uvtool.io.gltf_write import pack_glb
from uvtool.mesh import CLAMP_TO_EDGE, MIRRORED_REPEAT, Sampler

from conftest import assert_valid_gltf, corpus_file


def tiny_png() -> bytes:
    import io

    from PIL import Image

    buf = io.BytesIO()
    Image.new("RGB", (8, 8), (0, 128, 255)).save(buf, format="PNG")
    return buf.getvalue()


def gltf_doc(nodes, extra_attrs=None, mode=None, indices=True):
    """A one-triangle glTF with data-URI buffer: positions, TEXCOORD_0/1, indices."""
    P = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    T0 = np.array([[0, 0], [1, 0], [0, 1]], np.float32)  # glTF space (v down)
    T1 = np.array([[0.5, 0.5], [1, 0.5], [0.5, 1]], np.float32)
    I = np.array([0, 1, 2], np.uint16)
    blob = P.tobytes() + T0.tobytes() + T1.tobytes() + I.tobytes() + b"\x00\x00"
    views = [
        {"buffer": 0, "byteOffset": 0, "byteLength": 36},
        {"buffer": 0, "byteOffset": 36, "byteLength": 24},
        {"buffer": 0, "byteOffset": 60, "byteLength": 24},
        {"buffer": 0, "byteOffset": 84, "byteLength": 6},
    ]
    accessors = [
        {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
        {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"},
        {"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC2"},
        {"bufferView": 3, "componentType": 5123, "count": 3, "type": "SCALAR"},
    ]
    prim = {"attributes": {"POSITION": 0, "TEXCOORD_0": 1, "TEXCOORD_1": 2}}
    if indices:
        prim["indices"] = 3
    if mode is not None:
        prim["mode"] = mode
    return {
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
        "bufferViews": views,
        "accessors": accessors,
        "meshes": [{"primitives": [prim]}],
        "nodes": nodes,
        "scenes": [{"nodes": [0]}],
        "scene": 0,
    }


def load_doc(tmp_path, doc, name="t.gltf"):
    p = tmp_path / name
    p.write_text(json.dumps(doc))
    return read_mesh(str(p))


def test_texcoords_flip_v_and_all_sets_are_read(tmp_path):
    m = load_doc(tmp_path, gltf_doc([{"mesh": 0}]))
    assert len(m.uv_sets) == 2
    np.testing.assert_allclose(m.uv_sets[0].corners()[0], [[0, 1], [1, 1], [0, 0]])
    np.testing.assert_allclose(m.uv_sets[1].corners()[0], [[0.5, 0.5], [1, 0.5], [0.5, 0]])


def test_node_hierarchy_transforms_apply(tmp_path):
    # parent: translate (10, 0, 0); child: scale 2 about x via matrix, plus TRS rotation 90 deg about z.
    s = np.sqrt(0.5)
    nodes = [
        {"children": [1], "translation": [10, 0, 0]},
        {"mesh": 0, "rotation": [0, 0, s, s], "scale": [2, 2, 2]},
    ]
    m = load_doc(tmp_path, gltf_doc(nodes))
    np.testing.assert_allclose(m.V, [[10, 0, 0], [10, 2, 0], [8, 0, 0]], atol=1e-6)


def test_mirroring_transform_flips_winding(tmp_path):
    m = load_doc(tmp_path, gltf_doc([{"mesh": 0, "scale": [-1, 1, 1]}]))
    assert m.F.tolist() == [[2, 1, 0]]


def test_nodes_scaled_to_zero_are_read_with_their_normals(tmp_path, validate_gltf):
    """A node scaled to 0 along an axis (valid glTF, how animations hide parts) has no inverse:
    reading it was an error (LinAlgError). Its normals now follow the adjugate: a triangle in
    the xy plane flattened in z keeps its +Z normals, one scaled to a point gets zero normals
    (the writer gives them the face's normal), and the file converts to a valid GLB."""
    from uvtool.io.gltf_read import _normal_matrix

    M = np.array([[2.0, 1, 0], [0, 1, 3], [1, 0, 1]])
    np.testing.assert_allclose(_normal_matrix(M), np.linalg.inv(M))  # the inverse where there is one
    for scale, normal in (([1, 1, 0], [0, 0, 1]), ([0, 0, 0], [0, 0, 0])):
        doc = gltf_doc([{"mesh": 0, "scale": scale}])
        blob = base64.b64decode(doc["buffers"][0]["uri"].split(",")[1]) + np.tile([0, 0, 1], 3).astype(np.float32).tobytes()
        doc["buffers"][0] = {"byteLength": len(blob),
                             "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}
        doc["bufferViews"].append({"buffer": 0, "byteOffset": len(blob) - 36, "byteLength": 36})
        doc["accessors"].append({"bufferView": 4, "componentType": 5126, "count": 3, "type": "VEC3"})
        doc["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = 4
        m = load_doc(tmp_path, doc)
        np.testing.assert_array_equal(m.N, np.tile(normal, (3, 1)))
        write_mesh(m, str(tmp_path / "z.glb"))
        assert_valid_gltf(validate_gltf(tmp_path / "z.glb"))


def test_non_finite_and_overflowing_node_transforms_are_clear_errors(tmp_path):
    """A NaN or infinite matrix entry, or two nodes of scale 1e200 whose product passes float64,
    names the node; a finite transform too large for the positions names them. Neither leaks
    numpy's 'overflow encountered in det' / 'invalid value in matmul' warnings (the fuzzer's)."""
    import warnings

    cases = [([{"mesh": 0, "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, float("inf")]}], "node 0's transform"),
             ([{"children": [1], "scale": [1e200] * 3}, {"mesh": 0, "scale": [1e200] * 3}], "node 1's transform"),
             ([{"mesh": 0, "scale": [1e200] * 3}], "vertex positions are NaN, infinite or beyond")]
    for nodes, message in cases:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # any RuntimeWarning fails the test
            with pytest.raises(MeshReadError, match=message):
                load_doc(tmp_path, gltf_doc(nodes))


def test_non_indexed_and_strip(tmp_path):
    m = load_doc(tmp_path, gltf_doc([{"mesh": 0}], indices=False))
    assert m.F.tolist() == [[0, 1, 2]]
    m = load_doc(tmp_path, gltf_doc([{"mesh": 0}], mode=5))
    assert m.F.tolist() == [[0, 1, 2]]


def test_glb_round_trip_keeps_corner_uvs_and_materials(tmp_path, cube, validate_gltf):
    from uvtool.mesh import Image

    mat = Material(name="m", texture=Image(tiny_png()), sampler=Sampler(CLAMP_TO_EDGE, MIRRORED_REPEAT))
    mesh = cube.replace(materials=(mat,))
    out = tmp_path / "cube.glb"
    write_mesh(mesh, str(out))
    back = read_mesh(str(out))
    np.testing.assert_allclose(back.V[back.F], mesh.V[mesh.F], atol=1e-7)
    np.testing.assert_allclose(back.uv_sets[0].corners(), mesh.uv_sets[0].corners(), atol=1e-7)
    assert back.materials[0].sampler.wrap_s == CLAMP_TO_EDGE and back.materials[0].sampler.wrap_t == MIRRORED_REPEAT
    assert back.materials[0].texture.data == mat.texture.data
    # Seams split: 6 sides x 4 corners = 24 vertices, like the glTF sample Box.
    doc = json.loads(out.read_bytes()[20 : 20 + struct.unpack("<I", out.read_bytes()[12:16])[0]])
    assert doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]]["count"] == 24
    assert_valid_gltf(validate_gltf(out))


def test_gltf_with_companions_and_texture_transform(tmp_path, square, validate_gltf):
    from uvtool.mesh import Image

    t = TextureTransform(offset=(0.25, 0.0), rotation=0.3, scale=(2.0, 0.5))
    mesh = square.replace(materials=(Material(texture=Image(tiny_png(), name="albedo"), transform=t),))
    written = write_mesh(mesh, str(tmp_path / "sq.gltf"))
    assert sorted(p.rsplit("/", 1)[1] for p in written) == ["sq.bin", "sq.gltf", "sq_albedo.png"]
    doc = json.loads((tmp_path / "sq.gltf").read_text())
    ext = doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"]["KHR_texture_transform"]
    assert ext == {"offset": [0.25, 0.0], "rotation": 0.3, "scale": [2.0, 0.5]}
    assert doc["extensionsUsed"] == ["KHR_texture_transform"]
    assert read_mesh(str(tmp_path / "sq.gltf")).materials[0].transform == t
    assert_valid_gltf(validate_gltf(tmp_path / "sq.gltf"))


def test_many_uv_sets_and_normals_are_written(tmp_path, square, validate_gltf):
    N = np.array([[0, 0, 2.0], [0, 0, 0]])  # one non-unit and one zero normal: both fixed
    mesh = square.replace(uv_sets=square.uv_sets * 2, N=N, FN=np.array([[0, 0, 0], [0, 1, 0]]))
    write_mesh(mesh, str(tmp_path / "n.glb"))
    back = read_mesh(str(tmp_path / "n.glb"))
    assert len(back.uv_sets) == 2
    np.testing.assert_allclose(np.linalg.norm(back.N, axis=1), 1, atol=1e-6)
    np.testing.assert_allclose(back.N, np.tile([0, 0, 1], (len(back.N), 1)), atol=1e-6)
    assert_valid_gltf(validate_gltf(tmp_path / "n.glb"))


def test_normals_too_long_or_short_to_square_keep_their_direction(tmp_path, square, validate_gltf):
    """A normal whose components square past float64's range (1e300: its length is 1.7e300, not
    inf) keeps its direction in the GLB (written as NaN before: the validator's errors); one of
    length 5e-200 counts as zero there (under 1e-12: the face's normal instead) but keeps its
    direction in geometry.unit, and geometry.lengths agrees with np.linalg.norm where squaring
    is safe."""
    from uvtool.geometry import lengths, unit

    N = np.array([[1e300, 1e300, 1e300], [-3e-200, 0.0, 4e-200], [0.0, 0.0, 1.0]])
    mesh = square.replace(N=N, FN=np.array([[0, 1, 2], [0, 2, 2]]))
    write_mesh(mesh, str(tmp_path / "n.glb"))
    want = np.array([[3 ** -0.5] * 3, [-0.6, 0.0, 0.8], [0.0, 0.0, 1.0]])
    back = read_mesh(str(tmp_path / "n.glb"))
    gap = np.linalg.norm(back.N[:, None, :] - want[None], axis=2)  # each written normal against each wanted one
    assert (gap.min(axis=1) < 1e-6).all() and gap[:, 0].min() < 1e-6  # the long one's direction is there
    assert_valid_gltf(validate_gltf(tmp_path / "n.glb"))
    np.testing.assert_allclose(unit(N), [[3 ** -0.5] * 3, [-0.6, 0.0, 0.8], [0, 0, 1]], rtol=1e-12)
    v = np.random.default_rng(0).standard_normal((100, 3))
    np.testing.assert_array_equal(lengths(v), np.linalg.norm(v, axis=1))
    assert lengths(np.zeros((2, 3))).tolist() == [0.0, 0.0]


def test_large_mesh_uses_uint32_indices(tmp_path, validate_gltf):
    from uvtool import Mesh

    n = 70_000
    V = np.column_stack([np.arange(n, dtype=float), np.arange(n) % 7, np.zeros(n)])
    F = np.column_stack([np.arange(n - 2), np.arange(1, n - 1), np.arange(2, n)])
    write_mesh(Mesh(V, F, (UVSet(V[:, :2] / n, F),)), str(tmp_path / "big.glb"))
    assert len(read_mesh(str(tmp_path / "big.glb")).V) == n
    assert_valid_gltf(validate_gltf(tmp_path / "big.glb"))


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda b: b[:30], "truncated"),
        (lambda b: b[:4] + struct.pack("<I", 1) + b[8:], "version 1"),
        (lambda b: b[:20] + b"{not json" + b[29:], "not glTF JSON"),
    ],
)
def test_bad_glb(tmp_path, square, mutate, message):
    from uvtool.io.gltf_write import build_gltf

    data = pack_glb(*build_gltf(square)[:2])
    p = tmp_path / "bad.glb"
    p.write_bytes(mutate(data))
    with pytest.raises(MeshReadError, match=message):
        read_mesh(str(p))


def test_out_of_range_gltf_indices(tmp_path):
    doc = gltf_doc([{"mesh": 0}])
    doc["accessors"][0]["count"] = 2
    with pytest.raises(MeshReadError, match="outside"):
        load_doc(tmp_path, doc)


def test_corpus_glbs_validate_after_rewrite(tmp_path, corpus, validate_gltf):
    outs = []
    for name in ["Duck.glb", "BoxTextured.glb", "CesiumMilkTruck.glb"]:
        with pytest.warns() if name.startswith("Cesium") else _nullcontext():
            m = read_mesh(str(corpus_file(name)))
        outs.append(tmp_path / name)
        write_mesh(m, str(outs[-1]))
    assert_valid_gltf(validate_gltf(*outs))


class _nullcontext:
    def __enter__(self):
        return self

    def __exit__(self, *a):
        return False
