"""Lossless glTF editing: a command changes what it is for and keeps the rest.

The scene of :func:`gltf_scene.rich_scene` has every feature (hierarchy, skin,
morph target, animation, instancing, camera, light, five texture slots, JPEG,
an image stored twice); :func:`gltf_scene.structure` compares files by content,
so a vertex split or renumbered accessors compare equal and anything else
that changed shows.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest
from conftest import assert_valid_gltf, corpus_file
from gltf_scene import rich_scene, structure

from uvtool.errors import MeshReadError, UVToolWarning
from uvtool.io import read_mesh, write_mesh


@pytest.fixture
def scene(tmp_path):
    path = tmp_path / "scene.glb"
    path.write_bytes(rich_scene())
    return path


def differences(a, b, path=""):
    """Paths where two :func:`structure` values differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = [f"{path}/{k}" for k in set(a) ^ set(b)]
        for k in set(a) & set(b):
            out += differences(a[k], b[k], f"{path}/{k}")
        return sorted(out)
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path} (length {len(a)} -> {len(b)})"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in differences(x, y, f"{path}[{i}]")]
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        same = np.shape(a) == np.shape(b) and np.array_equal(a, b)
        return [] if same else [path]
    return [] if a == b else [path]


def stored_once(s: dict) -> dict:
    """``structure`` with the stored images as a set (the writer stores each content once)."""
    assert s["images_stored"], "no images"
    return s | {"images_stored": sorted(set(s["images_stored"]))}


def test_scene_fixture_is_valid(scene, validate_gltf):
    assert_valid_gltf(validate_gltf(scene))


@pytest.mark.parametrize("ext", ["glb", "gltf"])
def test_round_trip_changes_nothing(tmp_path, scene, ext, run, validate_gltf):
    out = tmp_path / f"out.{ext}"
    res = run("convert", scene, out)
    assert res.exit_code == 0, res.output
    assert "Warning" not in res.stderr
    assert_valid_gltf(validate_gltf(out))
    before, after = structure(str(scene)), structure(str(out))
    assert differences(stored_once(before), stored_once(after)) == []
    # the red PNG was stored twice: once now; the JPEG is still the same JPEG bytes
    assert len(after["images_stored"]) == 3
    jpeg = [m for m in after["materials"] if m["name"] == "Lower"][0]["emissiveTexture"]["image"]
    assert jpeg == before["materials"][0]["emissiveTexture"]["image"] and jpeg["mime"] == "image/jpeg"


def test_unknown_extension_is_copied_and_nothing_renumbered(tmp_path, run):
    src = tmp_path / "u.glb"
    src.write_bytes(rich_scene(unknown_extension=True))
    out = tmp_path / "out.glb"
    assert run("convert", src, out).exit_code == 0
    doc = _json(out)
    assert doc["materials"][2]["extensions"]["EXT_uvtool_unknown"] == {"someIndex": 0, "note": "kept as is"}
    assert "EXT_uvtool_unknown" in doc["extensionsUsed"]
    src_doc = _json(src)
    assert len(doc["accessors"]) == len(src_doc["accessors"])  # indices it might hold still mean the same
    assert differences(structure(str(src)), structure(str(out))) == []


@pytest.mark.parametrize("command", [("project", "cylindrical", "--axis", "y"), ("unwrap", "auto")])
def test_new_uvs_change_only_texcoords(tmp_path, scene, command, run, validate_gltf):
    out = tmp_path / "out.glb"
    res = run(*command, scene, "-o", out, "--report", tmp_path / "r.json")
    assert res.exit_code == 0, res.output
    assert_valid_gltf(validate_gltf(out))
    before, after = structure(str(scene)), structure(str(out))
    changed = differences(stored_once(before), stored_once(after))
    assert changed and all(d.endswith("/corners/TEXCOORD_0") for d in changed), changed
    # joints, weights, colours and morph deltas followed any vertex split (compared corner by corner
    # above); still one skin, and the two box nodes draw one mesh
    doc, src = _json(out), _json(scene)
    if command[0] == "project":  # the projection's cut runs through the tube: its vertices were split
        lower = doc["meshes"][0]["primitives"][0]
        assert lower.get("mode", 4) == 4
        assert doc["accessors"][lower["attributes"]["JOINTS_0"]]["count"] > \
            len({i for i in _indices(scene, 0, 0)})
    assert [n.get("mesh") for n in doc["nodes"]] == [n.get("mesh") for n in src["nodes"]]
    assert len(doc["meshes"]) == 2
    # the box is drawn twice: a world-space projection lays its instances apart, and the warning says
    # which is kept; unwrap lays the mesh out once
    assert ("Box is drawn by 2 nodes" in res.stderr) == (command[0] == "project")


def test_new_uvs_match_the_command(tmp_path, scene, run):
    """The UVs written into the primitives are the command's, corner for corner: the same
    as the flattening OBJ writer (tested on its own) stores."""
    out, flat = tmp_path / "out.glb", tmp_path / "flat.obj"
    for target in (out, flat):
        res = run("project", "cylindrical", scene, "-o", target, "--axis", "y", "--report", tmp_path / "r.json")
        assert res.exit_code == 0, res.output
    a, b = read_mesh(str(out)), read_mesh(str(flat))
    # the second box instance (node BoxB) draws the first one's UVs: only the OBJ has its own
    box_b = next(p for p in a.document.primitives if p.node == 5)
    first = np.ones(len(a.F), bool)
    first[box_b.face0 : box_b.face1] = False
    oa, ob = (np.argsort(m.face_materials, kind="stable") for m in (a, b))  # the OBJ groups faces by material
    np.testing.assert_allclose(a.V[a.F][oa], b.V[b.F][ob], atol=1e-6)
    keep = first[oa]
    np.testing.assert_allclose(a.uv_sets[0].corners()[oa][keep], b.uv_sets[0].corners()[ob][keep], atol=1e-6)
    assert not np.allclose(a.uv_sets[0].corners()[oa][~keep], b.uv_sets[0].corners()[ob][~keep], atol=1e-6)


@pytest.fixture
def unwrapped(tmp_path, scene, run):
    """The scene after `unwrap auto` (its own layout overlaps: the cube's faces share [0,1]^2)."""
    out = tmp_path / "unwrapped.glb"
    assert run("unwrap", "auto", scene, "-o", out, "--report", tmp_path / "u.json").exit_code == 0
    return out


def test_bake_fills_its_slot_and_keeps_the_others(tmp_path, unwrapped, run, validate_gltf):
    scene = unwrapped
    out = tmp_path / "out.glb"
    res = run("bake", scene, "-o", out, "--source", "checker", "--resolution", "32", "--report", tmp_path / "r.json")
    assert res.exit_code == 0, res.output
    assert_valid_gltf(validate_gltf(out))
    before, after = structure(str(scene)), structure(str(out))
    changed = differences(stored_once(before), stored_once(after))
    assert all("/baseColorTexture" in d or "/baseColorFactor" in d or d.startswith("/images_stored") for d in changed)
    lower = after["materials"][0]
    for slot in ("emissiveTexture", "occlusionTexture"):
        assert lower[slot] == before["materials"][0][slot]
    assert lower["pbrMetallicRoughness"]["metallicRoughnessTexture"] == \
        before["materials"][0]["pbrMetallicRoughness"]["metallicRoughnessTexture"]
    assert lower["pbrMetallicRoughness"]["metallicFactor"] == 0.2  # what the bake does not fill stays
    baked = {m["pbrMetallicRoughness"]["baseColorTexture"]["image"]["sha"] for m in after["materials"]}
    assert len(baked) == 1  # one bake, one image, every material
    assert after["materials"][2]["pbrMetallicRoughness"]["baseColorFactor"] == [1.0, 1.0, 1.0, 1.0]
    # the second box draws the first one's texels: baked once, from the first instance
    assert json.loads((tmp_path / "r.json").read_text())["instanced_faces_skipped"] == 12


def test_normal_map_bake_adds_tangents_beside_the_base_colour(tmp_path, unwrapped, run, validate_gltf):
    scene = unwrapped
    out = tmp_path / "out.glb"
    res = run("bake", scene, "-o", out, "--source", "normal:noise", "--resolution", "32", "--report",
              tmp_path / "r.json")
    assert res.exit_code == 0, res.output
    assert_valid_gltf(validate_gltf(out))
    before, after = structure(str(scene)), structure(str(out))
    assert after["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] == \
        before["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]
    assert all("normalTexture" in m for m in after["materials"])
    assert all("TANGENT" in p["corners"] for m in after["meshes"] for p in m["primitives"])
    for m0, m1 in zip(before["meshes"], after["meshes"]):
        for p0, p1 in zip(m0["primitives"], m1["primitives"]):
            for name in ("POSITION", "JOINTS_0", "WEIGHTS_0", "COLOR_0"):
                if name in p0["corners"]:
                    np.testing.assert_array_equal(p0["corners"][name], p1["corners"][name])


def test_changed_vertices_write_a_flat_mesh_and_say_what_is_lost(tmp_path, scene, run):
    out = tmp_path / "out.glb"
    res = run("seams", scene, "-o", out)
    assert res.exit_code == 0, res.output
    assert "not kept" in res.stderr
    for lost in ("8 nodes", "1 animation", "1 skin", "1 camera", "morph targets", "occlusionTexture",
                 "KHR_lights_punctual"):
        assert lost in res.stderr, lost


def test_obj_output_says_what_is_lost(tmp_path, scene, run):
    res = run("convert", scene, tmp_path / "out.obj")
    assert res.exit_code == 0
    assert "OBJ holds one flattened mesh" in res.stderr and "1 animation" in res.stderr


def test_plain_documents_write_without_warnings(tmp_path, corpus):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = read_mesh(str(corpus_file("Duck.glb")))
        write_mesh(m, str(tmp_path / "duck.glb"))


@pytest.mark.parametrize("name", ["Duck.glb", "BoxTextured.glb", "CesiumMilkTruck.glb"])
def test_corpus_round_trip_is_lossless(tmp_path, corpus, name, run, validate_gltf):
    src = corpus_file(name)
    out = tmp_path / name
    assert run("convert", src, out).exit_code == 0
    assert_valid_gltf(validate_gltf(out))
    after = structure(str(out))
    assert differences(stored_once(structure(str(src))), stored_once(after)) == []


def test_truck_keeps_its_nodes_and_stores_its_image_once(tmp_path, corpus, run):
    src = corpus_file("CesiumMilkTruck.glb")
    out = tmp_path / "truck.glb"
    assert run("convert", src, out).exit_code == 0
    doc = _json(out)
    assert len(doc["nodes"]) == 5 and len(doc["animations"]) == 1 and len(doc["images"]) == 1
    assert out.stat().st_size < 1.01 * src.stat().st_size


def test_compressed_geometry_is_refused_by_name(tmp_path):
    doc = json.loads(_json_bytes(rich_scene()))
    doc["extensionsRequired"] = ["KHR_draco_mesh_compression"]
    path = tmp_path / "draco.gltf"
    path.write_text(json.dumps({**doc, "buffers": [{"byteLength": 4, "uri": "data:,0000"}]}))
    with pytest.raises(MeshReadError, match="requires KHR_draco_mesh_compression, which uvtool cannot read"):
        read_mesh(str(path))


def test_broken_references_outside_the_meshes_fall_back_with_a_warning(tmp_path):
    glb = rich_scene()
    doc = json.loads(_json_bytes(glb))
    doc["animations"][0]["samplers"][0]["output"] = 999
    path = tmp_path / "broken.glb"
    path.write_bytes(_with_json(glb, doc))
    with pytest.warns(UVToolWarning, match="cannot be kept"):
        m = read_mesh(str(path))
    assert m.document is None
    write_mesh(m, str(tmp_path / "out.glb"))  # the meshes alone


# -- helpers ----------------------------------------------------------------------


def _indices(path, mesh: int, prim: int) -> np.ndarray:
    from uvtool.io.gltf_read import _Reader, _split_container

    doc, glb = _split_container(path.read_bytes(), str(path))
    return _Reader(doc, glb, str(path), str(path.parent)).raw(doc["meshes"][mesh]["primitives"][prim]["indices"])[:, 0]


def _json_bytes(glb: bytes) -> bytes:
    n = int.from_bytes(glb[12:16], "little")
    return glb[20 : 20 + n]


def _json(path) -> dict:
    data = path.read_bytes()
    return json.loads(_json_bytes(data)) if data[:4] == b"glTF" else json.loads(data)


def _with_json(glb: bytes, doc: dict) -> bytes:
    from uvtool.io.gltf_write import pack_glb

    n = int.from_bytes(glb[12:16], "little")
    binary = glb[20 + n + 8 :]
    return pack_glb(doc, binary)


# -- real viewers play the animation of an edited file ------------------------------

THREE = Path.home() / ".cache/render_glb/node_modules/three"
BPY = Path(os.environ.get("UVTOOL_BPY", Path.home() / ".cache/uvtool-bench/bpy-venv/bin/python"))


@pytest.fixture
def edited(tmp_path, scene, run):
    """The scene with new UVs (a cylindrical cut splits the tube) and a baked texture."""
    mid, out = tmp_path / "mid.glb", tmp_path / "edited.glb"
    assert run("project", "cylindrical", scene, "-o", mid, "--axis", "y", "--report", tmp_path / "r.json").exit_code == 0
    assert run("bake", mid, "-o", out, "--source", "uvgrid", "--resolution", "64", "--report",
               tmp_path / "b.json").exit_code == 0
    return out


def test_threejs_plays_the_animation(tmp_path, edited):
    chromium = shutil.which("chromium")
    if not (chromium and THREE.is_dir() and shutil.which("node")):
        pytest.skip("three.js and chromium not set up (../shared/tools/setup_render.sh)")
    script = Path(__file__).parent / "js" / "render_frames.mjs"
    res = subprocess.run(["node", str(script), str(edited), str(tmp_path / "frames.png"), "--times", "0,1"],
                         capture_output=True, text=True, timeout=120, env={**os.environ, "THREE_DIR": str(THREE)})
    r = json.loads(res.stdout)
    assert r["ok"], r
    (clip,) = r["clips"]
    assert clip["name"] == "Bend" and clip["duration"] == 2
    f0, f1 = r["frames"]
    np.testing.assert_allclose(np.subtract(f1["nodes"]["BoxA"], f0["nodes"]["BoxA"]), [0, 0.5, 0], atol=1e-6)
    assert f1["bbox"]["max"][2] > f0["bbox"]["max"][2] + 0.1  # the skin bends the tube, the morph bulges it


def test_blender_plays_the_animation(edited):
    if not BPY.exists():
        pytest.skip(f"no Python with bpy at {BPY} (set UVTOOL_BPY)")
    res = subprocess.run([str(BPY), str(Path(__file__).parent / "blender_check.py"), str(edited), "--frames", "1,25"],
                         capture_output=True, text=True, timeout=300)
    r = json.loads(res.stdout.strip().splitlines()[-1])
    assert r["actions"] == ["Bend"]
    strip = r["objects"]["Strip"]
    assert strip["vertex_groups"] == 2 and strip["shape_keys"] == 2 and strip["uv_layers"] == ["UVMap"]
    assert {m["name"] for m in strip["materials"]} == {"Lower", "Upper"}
    assert r["objects"]["BoxA"]["vertices"] == r["objects"]["BoxB"]["vertices"] == 24
    f1, f25 = r["frames"]
    assert f25["locations"]["BoxA"][2] == pytest.approx(f1["locations"]["BoxA"][2] + 0.5, abs=1e-4)  # Blender is Z-up
    assert f25["bounds"]["Strip"][0][0] < f1["bounds"]["Strip"][0][0] - 0.3  # the bend


def test_roughness_bake_changes_only_its_slot(tmp_path, unwrapped, run, validate_gltf):
    out = tmp_path / "out.glb"
    res = run("bake", unwrapped, "-o", out, "--source", "turbulence", "--target", "roughness", "--resolution", "32",
              "--report", tmp_path / "r.json")
    assert res.exit_code == 0, res.output
    assert_valid_gltf(validate_gltf(out))
    changed = differences(stored_once(structure(str(unwrapped))), stored_once(structure(str(out))))
    assert changed and all("metallicRoughnessTexture" in d or "roughnessFactor" in d or d.startswith("/images_stored")
                           for d in changed), changed


def test_instances_are_unwrapped_and_measured_once(tmp_path, scene, run):
    out = tmp_path / "out.glb"
    res = run("unwrap", "auto", scene, "-o", out, "--report", tmp_path / "r.json")
    assert res.exit_code == 0, res.output
    assert "drawn by 2 nodes" not in res.stderr  # both boxes got the first one's UVs
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["unwrap"]["instanced_faces"] == 12 and report["mesh"]["instanced_faces"] == 12
    assert report["injectivity"]["overlapping_face_pairs"] == 0  # the two boxes' identical layouts are one
    m = read_mesh(str(out))
    box_a, box_b = (next(p for p in m.document.primitives if p.node == n) for n in (4, 5))
    np.testing.assert_array_equal(m.uv_sets[0].corners()[box_a.face0 : box_a.face1],
                                  m.uv_sets[0].corners()[box_b.face0 : box_b.face1])
    res = run("analyze", out, "--per-face", tmp_path / "pf.csv", "-o", tmp_path / "a.json")
    assert res.exit_code == 0
    assert len((tmp_path / "pf.csv").read_text().splitlines()) == len(m.F) + 1  # a row for every face drawn


def test_mutated_scenes_are_written_back_or_refused_clearly(tmp_path):
    """Values anywhere in the feature scene's JSON set to hostile ones (negative, huge, wrong types):
    reading and writing back (GLB and .gltf) give a file or a UVToolError, never another exception."""
    import copy
    import random

    from uvtool.errors import UVToolError
    from uvtool.io.gltf_write import pack_glb

    glb = rich_scene()
    n = int.from_bytes(glb[12:16], "little")
    doc0, binary = json.loads(glb[20 : 20 + n]), glb[20 + n + 8 :]

    def leaves(o, p=()):
        if isinstance(o, dict):
            for k, v in o.items():
                yield from leaves(v, p + (k,))
        elif isinstance(o, list):
            for i, v in enumerate(o):
                yield from leaves(v, p + (i,))
        else:
            yield p

    paths = list(leaves(doc0))
    rng = random.Random(7)
    for case in range(150):
        doc = copy.deepcopy(doc0)
        for _ in range(rng.randint(1, 3)):
            *head, last = rng.choice(paths)
            o = doc
            for k in head:
                o = o[k] if isinstance(o, (dict, list)) and (k in o if isinstance(o, dict) else k < len(o)) else None
            if isinstance(o, dict) or (isinstance(o, list) and last < len(o)):
                o[last] = rng.choice([-1, 0, 1, 2, 99, 10**9, "x", None, [], {}, 3.5, True])
        path = tmp_path / "m.glb"
        path.write_bytes(pack_glb(doc, binary))
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                m = read_mesh(str(path))
                for ext in ("glb", "gltf"):
                    write_mesh(m, str(tmp_path / f"out.{ext}"))
        except UVToolError:
            pass
        except Exception as exc:  # noqa: BLE001 (what the test is for)
            pytest.fail(f"case {case}: {type(exc).__name__}: {exc}")
