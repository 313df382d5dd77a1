"""Hostile input: references confined to the asset's folder, malformed glTF structure met with
clear errors, outputs that never replace an input or a device, streams that never mix."""

import json
import os
import shutil
import stat
import struct

import pytest

from uvtool.errors import MeshReadError
from uvtool.io import read_mesh

from conftest import DATA, VENDORED_CORPUS, run_cli

TRIANGLE = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0)


def gltf(folder, name, uri="tri.bin", **extra):
    """A one-triangle .gltf whose buffer is ``uri``; ``extra`` replaces top-level members."""
    doc = {"asset": {"version": "2.0"}, "buffers": [{"uri": uri, "byteLength": 36}],
           "bufferViews": [{"buffer": 0, "byteLength": 36}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}], "nodes": [{"mesh": 0}],
           "scenes": [{"nodes": [0]}]}
    doc.update(extra)
    path = folder / name
    path.write_text(json.dumps(doc))
    return path


@pytest.fixture
def asset(tmp_path):
    inside, outside = tmp_path / "asset", tmp_path / "outside"
    inside.mkdir()
    outside.mkdir()
    (inside / "tri.bin").write_bytes(TRIANGLE)
    (outside / "tri.bin").write_bytes(TRIANGLE)
    return inside, outside


def test_references_stay_in_the_assets_folder(asset, run):
    inside, outside = asset
    assert len(read_mesh(str(gltf(inside, "ok.gltf"))).F) == 1
    os.symlink(outside / "tri.bin", inside / "link.bin")
    cases = {"../outside/tri.bin": "outside the asset's folder", str(outside / "tri.bin"): "outside the asset's folder",
             "link.bin": "outside the asset's folder", "file:///etc/passwd": "file: URI",
             "https://example.invalid/tri.bin": "https: URI"}
    for uri, words in cases.items():
        path = gltf(inside, "bad.gltf", uri)
        with pytest.raises(MeshReadError, match=words) as info:
            read_mesh(str(path))
        assert uri in str(info.value)
        r = run("info", path)
        assert r.exit_code == 1 and words in r.stderr and "unexpected" not in r.stderr
    path = gltf(inside, "wide.gltf", "../outside/tri.bin")
    assert run("info", path, "--allow-dir", outside).exit_code == 0
    assert len(read_mesh(str(path), allow_dirs=[str(outside)]).F) == 1


def test_obj_material_libraries_and_textures_are_confined(tmp_path):
    inside, outside = tmp_path / "asset", tmp_path / "outside"
    inside.mkdir()
    outside.mkdir()
    (outside / "m.mtl").write_text("newmtl m\nKd 1 0 0\n")
    obj = inside / "a.obj"
    obj.write_text("mtllib ../outside/m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl m\nf 1 2 3\n")
    with pytest.raises(MeshReadError, match="material library '../outside/m.mtl' is outside"):
        read_mesh(str(obj))
    (inside / "m.mtl").write_text("newmtl m\nmap_Kd /etc/hostname\n")
    obj.write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl m\nf 1 2 3\n")
    with pytest.raises(MeshReadError, match="texture '/etc/hostname' is outside"):
        read_mesh(str(obj))


@pytest.mark.parametrize("doc, words", [
    ('{"asset":{"version":"2.0"},"x":' + "[" * 100000 + "]" * 100000 + "}", "nested too deeply"),
    ('{"asset":{"version":"2.0"},"meshes":"oops","nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}]}', "malformed glTF"),
    ('{"asset":"2.0"}', "malformed glTF"),
])
def test_malformed_json_is_a_clear_error(tmp_path, doc, words, run):
    path = tmp_path / "x.gltf"
    path.write_text(doc)
    r = run("info", path)
    assert r.exit_code == 1 and words in r.stderr and "unexpected" not in r.stderr


def test_node_graphs_must_be_trees_and_indices_real(asset):
    inside, _ = asset
    bomb = [{"children": [k + 1, k + 1]} for k in range(40)] + [{"mesh": 0}]  # 2^40 instances as a DAG
    with pytest.raises(MeshReadError, match="reached twice"):
        read_mesh(str(gltf(inside, "bomb.gltf", nodes=bomb)))
    with pytest.raises(MeshReadError, match="reached twice"):
        read_mesh(str(gltf(inside, "cycle.gltf", nodes=[{"children": [1]}, {"children": [0], "mesh": 0}])))
    with pytest.raises(MeshReadError, match="node index -1"):
        read_mesh(str(gltf(inside, "neg.gltf", scenes=[{"nodes": [-1]}])))


def test_declared_sizes_are_checked_before_allocating(asset):
    inside, _ = asset
    huge = [{"componentType": 5126, "count": 10**15, "type": "VEC3"}]
    with pytest.raises(MeshReadError, match="more than any file can hold"):
        read_mesh(str(gltf(inside, "huge.gltf", accessors=huge)))
    stride = [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}]
    views = [{"buffer": 0, "byteLength": 36, "byteStride": 2}]
    with pytest.raises(MeshReadError, match="byteStride 2"):
        read_mesh(str(gltf(inside, "stride.gltf", accessors=stride, bufferViews=views)))


def test_devices_and_pipes_are_not_read(tmp_path):
    with pytest.raises(MeshReadError, match="not a regular file"):
        read_mesh("/dev/zero", format="obj")


def test_outputs_never_replace_inputs(tmp_path, run):
    mesh = tmp_path / "spot.obj"
    shutil.copy(DATA / "spot.obj", mesh)
    before = mesh.read_bytes()
    for args in (["analyze", mesh, "-o", mesh], ["project", "planar", mesh, "-o", tmp_path / "p.glb", "--report", mesh]):
        r = run(*args)
        assert r.exit_code == 1 and "refusing to overwrite" in r.stderr, r.output
    assert mesh.read_bytes() == before
    for name in ("fuze.obj", "fuze.obj.mtl", "fuze_uv.jpg"):
        shutil.copy(VENDORED_CORPUS / name, tmp_path / name)
    shutil.copy(tmp_path / "fuze.obj.mtl", tmp_path / "b.mtl")
    body = (tmp_path / "fuze.obj").read_text().replace("mtllib ./fuze.obj.mtl", "mtllib b.mtl")
    (tmp_path / "a.obj").write_text(body)
    r = run("convert", tmp_path / "a.obj", tmp_path / "b.obj")  # b.obj's b.mtl is what a.obj reads
    assert r.exit_code == 1 and "b.mtl: refusing to overwrite" in r.stderr
    assert not (tmp_path / "b.obj").exists() and not [p for p in os.listdir(tmp_path) if p.startswith("b_")]
    assert not [p for p in os.listdir(tmp_path) if p.endswith(".uvtool-tmp")]


def test_device_outputs_are_written_in_place_and_files_get_the_umask(tmp_path, run):
    r = run("analyze", DATA / "spot.obj", "-o", "/dev/null", "--resolution", "16")
    assert r.exit_code == 0 and stat.S_ISCHR(os.stat("/dev/null").st_mode)
    old = os.umask(0o022)
    try:
        assert run("analyze", DATA / "spot.obj", "-o", tmp_path / "r.json", "--resolution", "16").exit_code == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(tmp_path / "r.json").st_mode) == 0o644


def test_streams_never_share_stdout(tmp_path, run):
    for args in (["project", "planar", DATA / "spot.obj", "-o", "-", "--to", "glb", "--report", "-"],
                 ["bake", DATA / "spot.obj", "-o", "-", "--to", "glb", "--source", "checker", "--report", "-"]):
        r = run(*args)
        assert r.exit_code == 2 and "both write to standard output" in r.stderr
    r = run("bake", DATA / "spot.obj", "-o", "-", "--to", "glb", "--source", "checker", "--resolution", "16")
    assert r.exit_code == 0 and r.stdout_bytes[:4] == b"glTF"
    r = run("project", "planar", DATA / "spot.obj", "-o", "-")
    assert r.exit_code == 2 and "--to" in r.stderr


def _png_header(w, h):
    import zlib

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)) + chunk(b"IEND", b"")


def test_uvtools_pixel_limit_is_the_one_that_applies():
    from uvtool.io.images import image_from_bytes

    bomb = _png_header(20000, 20000)  # 400M pixels: over uvtool's default and over Pillow's own limit
    with pytest.raises(MeshReadError, match="over the limit of 268435456 pixels"):
        image_from_bytes(bomb, "bomb")
    with pytest.raises(MeshReadError, match="over the limit of 1000 pixels"):
        image_from_bytes(_png_header(40, 40), "small", max_pixels=1000)
    with pytest.raises(MeshReadError) as info:  # raised past Pillow's 179M: only the missing data stops it
        image_from_bytes(bomb, "bomb", max_pixels=500_000_000)
    assert "over the limit" not in str(info.value) and "ecompression" not in str(info.value)


def test_max_memory_turns_a_runaway_allocation_into_a_clear_error(tmp_path):
    import resource

    def data_kb():
        return next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmData"))

    before = resource.getrlimit(resource.RLIMIT_DATA)
    limit = f"{data_kb() // 1024 + 600}M"  # this process's data plus 600 MB: an 8192^2 bake needs several GB
    r = run_cli("--max-memory", limit, "bake", DATA / "spot.obj", "-o", tmp_path / "big.glb", "--source", "marble",
                "--resolution", "8192")
    assert r.exit_code == 1 and "out of memory" in r.output and "--max-memory" in r.output
    assert "Traceback" not in r.output
    assert resource.getrlimit(resource.RLIMIT_DATA) == before  # restored: the CLI also runs in-process
    r = run_cli("--max-memory", limit, "bake", DATA / "spot.obj", "-o", tmp_path / "small.glb", "--source", "marble",
                "--resolution", "64")
    assert r.exit_code == 0, r.output
    assert run_cli("--max-memory", "lots", "info", DATA / "spot.obj").exit_code == 2


@pytest.mark.parametrize("call", ["unwrap-auto", "unwrap-lscm", "project-planar", "project-spherical"])
def test_a_library_mesh_without_faces_is_refused_clearly(call):
    """The CLI's readers refuse a file without faces; a Mesh built in code reaches the stages
    directly, and is met with a MeshDataError, not numpy's (eigenvalues of an empty plane fit)."""
    import numpy as np

    import uvtool
    from uvtool.errors import MeshDataError
    from uvtool.mesh import Mesh

    mesh = Mesh(np.random.default_rng(0).random((3, 3)), np.zeros((0, 3), np.int64))
    stage, method = call.split("-")
    with pytest.raises(MeshDataError, match="no faces"):
        getattr(uvtool, stage)(mesh, method)
