"""Normal maps, data maps, texture-space bakes (transform, wrap), filters and KTX2."""

from __future__ import annotations

import json
import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from uvtool import Mesh, UVSet
from uvtool.io import read_mesh
from uvtool.errors import MeshDataError
from uvtool.mesh import CLAMP_TO_EDGE, MIRRORED_REPEAT, REPEAT, Image
from uvtool.texture.tangents import mikktspace
from uvtool.texture.baker import bake_image as bake
from uvtool.texture.mips import mip_chain
from uvtool.texture.normalmap import decode
from uvtool.texture.raster import rasterize, tile_copies

from conftest import DATA, IN_CI, assert_valid_gltf, grid, run_cli


def unit_square(n=4, shift=(0.0, 0.0)):
    V, F = grid(n)
    return Mesh(V, F, (UVSet(V[:, :2] + shift, F),))


def png(pixels) -> Image:
    from PIL import Image as PILImage
    import io

    buf = io.BytesIO()
    PILImage.fromarray(np.asarray(pixels, dtype=np.uint8)).save(buf, format="PNG")
    return Image(buf.getvalue())


def test_flat_height_gives_the_unperturbed_normal():
    # A constant height image on a curved mesh with seams: (0, 0, 1) in tangent space everywhere.
    spot = read_mesh(str(DATA / "spot.obj"))
    r = bake(spot, "normal:image:x", size=128, samples=1, padding=2, image=png(np.full((64, 64, 3), 77)))
    covered = r.image.reshape(-1, 3)[np.any(r.image.reshape(-1, 3) != 0, axis=1)]
    assert r.kind == "normal" and len(covered) == 128 * 128  # gutters and background are flat too
    np.testing.assert_array_equal(np.unique(covered, axis=0), [[128, 128, 255]])


def test_ramp_height_tilts_the_normal_by_the_hand_computed_slope():
    # h = column / 255 over 256 columns: dh/du = 256/255. On the unit square (u = x, diagonal sqrt 2, positions
    # normalised by it) the gradient per normalised unit is sqrt(2) * 256/255; with bump height H the normal is
    # normalize(-H g, 0, 1), in tangent space too (T = +x, B = +y, N = +z).
    ramp = np.repeat(np.repeat(np.arange(256, dtype=np.uint8)[None, :, None], 8, axis=0), 3, axis=2)
    H = 0.1
    r = bake(unit_square(), "normal:image:ramp", size=64, samples=1, padding=0, image=png(ramp),
             params={"bump_height": H})
    g = math.sqrt(2) * 256 / 255
    want = np.array([-H * g, 0.0, 1.0]) / math.hypot(H * g, 1.0)
    inner = decode(r.image[4:-4, 4:-4].astype(np.float64) / 255).reshape(-1, 3)
    np.testing.assert_allclose(inner, np.tile(want, (len(inner), 1)), atol=2.5 / 255)


def test_tangent_space_map_decodes_to_the_object_space_map():
    # Decoding the tangent-space bake with the interpolated MikkTSpace frame (as a viewer does) gives the
    # object-space bake of the same bump, texel by texel, on a curved mesh with seams.
    spot = read_mesh(str(DATA / "spot.obj"))
    args = dict(size=256, samples=1, padding=0, params={"frequency": 12.0, "bump_height": 0.02})
    tan = bake(spot, "normal:noise", space="tangent", **args)
    obj = bake(spot, "normal:noise", space="object", **args)
    uv = spot.uv(0)
    N, FN = tan.normals
    N = N / np.linalg.norm(N, axis=1, keepdims=True)
    T, FT = mikktspace(spot.V, spot.F, N, FN, uv.UV, uv.FUV)
    S = rasterize(uv.UV, uv.FUV, 256, 256, 1)
    covered = S.face[..., 0] >= 0
    face = S.face[..., 0][covered]
    Ti, Ni = S.interpolate(T[:, :3], FT), S.interpolate(N, FN)
    Bi = T[FT[face, 0], 3][:, None] * np.cross(Ni, Ti)
    x = decode(tan.image[covered] / 255.0)
    n = x[:, :1] * Ti + x[:, 1:2] * Bi + x[:, 2:] * Ni
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    want = decode(obj.image[covered] / 255.0)
    angle = np.degrees(np.arccos(np.clip(np.sum(n * want, axis=1), -1, 1)))
    assert np.quantile(angle, 0.999) < 1.0 and angle.max() < 3.0, np.sort(angle)[-5:]
    flat = decode(tan.image[covered] / 255.0)[:, 2]
    assert flat.min() < 0.99  # the bump did tilt normals


def test_normal_mips_are_renormalised():
    a, b = np.array([0.6, 0.0, 0.8]), np.array([-0.6, 0.0, 0.8])
    img = np.empty((2, 2, 3))
    img[0, 0] = img[1, 1] = 0.5 * a + 0.5
    img[0, 1] = img[1, 0] = 0.5 * b + 0.5
    level = mip_chain(img, "normal")[1][0, 0]
    np.testing.assert_allclose(level, [0.5, 0.5, 1.0])  # the mean (0, 0, 0.8) renormalised
    assert mip_chain(img, "colour")[1][0, 0, 2] < 1.0  # a colour average would not renormalise


def test_position_map_holds_normalised_positions():
    m = unit_square()
    m = Mesh(m.V * [2.0, 1.0, 1.0] + [1.0, 0.0, 0.0], m.F, m.uv_sets)  # x in [1, 3], y in [0, 1]
    r = bake(m, "position", size=64, samples=1, padding=0, mipmaps=False)
    assert r.kind == "data" and r.info["position_bbox"] == {"min": [1.0, 0.0, 0.0], "extent": 2.0}
    # Texel (row j, column i) centre: u = (i + .5)/64, v = 1 - (j + .5)/64; x = 1 + 2u -> (x - 1)/2 = u; y/2 = v/2.
    i, j = 40, 10
    u, v = (i + 0.5) / 64, 1 - (j + 0.5) / 64
    np.testing.assert_allclose(r.image[j, i] / 255.0, [u, v / 2, 0.0], atol=0.6 / 255)


def test_repeat_and_mirror_fold_other_periods_into_the_texture():
    base = bake(unit_square(), "checker", size=32, samples=1, padding=0, params={"frequency": 3.0})
    shifted = bake(unit_square(shift=(1.0, 0.0)), "checker", size=32, samples=1, padding=0,
                   params={"frequency": 3.0}, wrap=(REPEAT, REPEAT))
    np.testing.assert_array_equal(shifted.image, base.image)
    mirrored = bake(unit_square(shift=(1.0, 0.0)), "checker", size=32, samples=1, padding=0,
                    params={"frequency": 3.0}, wrap=(MIRRORED_REPEAT, REPEAT))
    np.testing.assert_array_equal(mirrored.image, base.image[:, ::-1])
    # Clamped, the shifted layout lies outside the texture: nothing to bake.
    assert bake(unit_square(shift=(1.0, 0.0)), "checker", size=32, samples=1, padding=0).info["covered_texels"] == 0


def test_tile_copies_by_hand():
    # Face 0 lies in period (0, 0) and touches u = 1 only on its edge: one copy, unchanged.
    # Face 1 spans u in [-0.5, 0.5] (periods -1 and 0) and v in [1.25, 1.75] (period 1).
    UV = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 1.0], [-0.5, 1.25], [0.5, 1.25], [0.0, 1.75]])
    FUV = np.array([[0, 1, 2], [3, 4, 5]])
    C, FC, face = tile_copies(UV, FUV, (MIRRORED_REPEAT, REPEAT))
    np.testing.assert_array_equal(face, [0, 1, 1])
    np.testing.assert_array_equal(FC, np.arange(9).reshape(3, 3))
    C = C.reshape(3, 3, 2)
    np.testing.assert_array_equal(C[0], UV[:3])
    # Period u = -1 is odd, so mirrored: u -> 1 - (u + 1) = -u; v shifted down by one.
    np.testing.assert_array_equal(C[1], [[0.5, 0.25], [-0.5, 0.25], [0.0, 0.75]])
    np.testing.assert_array_equal(C[2], [[-0.5, 0.25], [0.5, 0.25], [0.0, 0.75]])  # period 0: shifted only
    # Clamped axes stay where they are: one copy a face, as given.
    C, _, face = tile_copies(UV, FUV, (CLAMP_TO_EDGE, CLAMP_TO_EDGE))
    np.testing.assert_array_equal(C, UV[FUV].reshape(-1, 2))
    np.testing.assert_array_equal(face, [0, 1])
    C, _, face = tile_copies(UV, FUV, (CLAMP_TO_EDGE, REPEAT))
    np.testing.assert_array_equal(face, [0, 1])
    np.testing.assert_array_equal(C[3:], UV[3:] - [0.0, 1.0])
    with pytest.raises(MeshDataError, match="spans 101 texture periods"):
        tile_copies(np.array([[0.0, 0.0], [100.5, 0.0], [0.0, 1.0]]), np.array([[0, 1, 2]]))
    with pytest.raises(MeshDataError, match="non-finite"):
        tile_copies(np.array([[0.0, 0.0], [np.nan, 0.0], [0.0, 1.0]]), np.array([[0, 1, 2]]))


def test_transform_bakes_in_texture_space():
    # With offset/scale the texture shows, at M uv, the value of the surface point at uv.
    from uvtool.texture.procedural import checker
    from uvtool.transforms import parse_transform

    M = parse_transform("scale=0.5 offset=0.25,0.25")
    r = bake(unit_square(), "checker", size=128, samples=1, padding=0, params={"frequency": 4.0}, transform=M)
    rng = np.random.default_rng(1)
    uv = rng.uniform(0.02, 0.98, (400, 2))
    t = uv * 0.5 + 0.25
    cols, rows = (t[:, 0] * 128).astype(int), ((1 - t[:, 1]) * 128).astype(int)
    P = np.column_stack([uv, np.zeros(len(uv))])
    Vn = (P - [0.5, 0.5, 0.0]) / math.sqrt(2)
    want = np.round(checker(Vn, 4.0) * 255)
    got = r.image[rows, cols]
    agree = np.all(np.abs(got - want) <= 1, axis=1)
    assert agree.mean() > 0.95  # the rest sit on cell borders within a texel
    assert not r.image[:16].any()  # outside the transformed square: background


def read_glb(path):
    """(doc, accessor(i) -> ndarray) of a GLB file."""
    import struct

    data = path.read_bytes()
    n = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + n])
    binary = data[20 + n + 8:]
    kinds = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}
    types = {5126: np.float32, 5123: np.uint16, 5125: np.uint32}

    def accessor(i):
        a = doc["accessors"][i]
        view = doc["bufferViews"][a["bufferView"]]
        start = view.get("byteOffset", 0) + a.get("byteOffset", 0)
        k = kinds[a["type"]]
        return np.frombuffer(binary, types[a["componentType"]], a["count"] * k, start).reshape(-1, k)

    return doc, accessor


def test_normal_map_glb_has_mikktspace_tangents(tmp_path, validate_gltf, mikktspace_ref):
    textured = tmp_path / "spot.glb"
    r = run_cli(*["convert", str(DATA / "spot.obj"), str(textured), "--texture",
                                 str(DATA / "spot_texture.png")])
    assert r.exit_code == 0, r.output
    out = tmp_path / "bumpy.glb"
    r = run_cli(*["bake", str(textured), "-o", str(out), "--source", "normal:noise",
                                 "--resolution", "128", "--frequency", "12"])
    assert r.exit_code == 0, r.output
    rep = json.loads(r.stdout)
    assert rep["kind"] == "normal" and rep["space"] == "tangent" and rep["base_colour_texture"] == "kept"
    assert_valid_gltf(validate_gltf(out))
    doc, acc = read_glb(out)
    prim = doc["meshes"][0]["primitives"][0]
    assert "normalTexture" in doc["materials"][prim["material"]]
    idx = acc(prim["indices"]).ravel()
    P, N, T, UV = (acc(prim["attributes"][k])[idx].astype(np.float64) for k in ("POSITION", "NORMAL", "TANGENT", "TEXCOORD_0"))
    UV[:, 1] = 1.0 - UV[:, 1]  # back to bottom-left, as MikkTSpace is fed
    ref = mikktspace_ref(P, N, UV)
    np.testing.assert_array_equal(T[:, 3], ref[:, 3])
    assert np.sum(T[:, :3] * ref[:, :3], axis=1).min() > 0.9999


def test_ktx2_mip_chain(tmp_path, validate_gltf):
    from uvtool.io import ktx2

    if not ktx2.available():
        if IN_CI:
            pytest.fail("alktx2 missing: make installs uvtool[ktx2]")
        pytest.skip("alktx2 not installed")
    out = tmp_path / "k.glb"
    r = run_cli(*["bake", str(DATA / "spot.obj"), "-o", str(out), "--source", "checker",
                                 "--resolution", "64", "--mipmaps", "ktx2"])
    assert r.exit_code == 0, r.output
    rep = json.loads(r.stdout)
    assert rep["ktx2"]["levels"] == 7 and rep["ktx2"]["codec"] == "etc1s"
    # glTF-Validator 2.0.0-dev.3.10 does not know KHR_texture_basisu (KhronosGroup/glTF-Validator#177):
    # no errors, and exactly its two warnings about the extension and the image/ktx2 MIME type.
    (report,) = validate_gltf(out)
    assert report["errors"] == 0, report
    warnings = sorted(m.split()[0] for m in report["messages"] if m.split()[0] in ("UNSUPPORTED_EXTENSION", "VALUE_NOT_IN_LIST"))
    assert report["warnings"] == 2 and warnings == ["UNSUPPORTED_EXTENSION", "VALUE_NOT_IN_LIST"], report
    doc, _ = read_glb(out)
    assert doc["extensionsUsed"] == ["KHR_texture_basisu"] and "extensionsRequired" not in doc
    tex = doc["textures"][0]
    ktx_image = doc["images"][tex["extensions"]["KHR_texture_basisu"]["source"]]
    png_image = doc["images"][tex["source"]]
    assert ktx_image["mimeType"] == "image/ktx2" and png_image["mimeType"] == "image/png"
    import alktx2

    data = out.read_bytes()
    n = int.from_bytes(data[12:16], "little")
    view = doc["bufferViews"][ktx_image["bufferView"]]
    start = 20 + n + 8 + view.get("byteOffset", 0)
    info = alktx2.inspect_ktx2(data[start:start + view["byteLength"]])
    assert (info["width"], info["levels"], info["is_srgb"], info["is_etc1s"]) == (64, 7, True, True)


def test_filters_sizes_and_png_output(tmp_path, validate_gltf):
    out = tmp_path / "n.glb"
    r = run_cli(*["bake", str(DATA / "spot.obj"), "-o", str(out), "--source", "uvgrid", "--resolution", "100",
                                 "--filter", "nearest", "--samples", "1"])
    assert r.exit_code == 0, r.output
    rep = json.loads(r.stdout)
    # No mipmap filter: no chain, so the size stays as asked.
    assert (rep["resolution"], rep["mip_levels"], rep["filter"]) == (100, 1, {"min": 9728, "mag": 9728})
    assert_valid_gltf(validate_gltf(out))
    doc, _ = read_glb(out)
    assert doc["samplers"][0] == {"wrapS": 33071, "wrapT": 33071, "magFilter": 9728, "minFilter": 9728}
    r = run_cli(*["bake", str(DATA / "spot.obj"), "-o", str(out), "--source", "uvgrid", "--resolution", "100"])
    assert json.loads(r.stdout)["resolution"] == 128  # a mipmap filter rounds up to a power of two
    r = run_cli(*["bake", str(DATA / "spot.obj"), "-o", str(out), "--source", "uvgrid",
                                 "--filter", "linear", "--mipmaps", "ktx2"])
    assert r.exit_code == 2 and "mipmap --filter" in r.stderr
    r = run_cli(*["bake", str(DATA / "spot.obj"), "-o", str(out), "--source", "uvgrid",
                                 "--filter", "cubic"])
    assert r.exit_code == 2 and "MIN[,MAG]" in r.stderr
    pos = tmp_path / "pos.png"
    r = run_cli(*["bake", str(DATA / "spot.obj"), "-o", str(pos), "--source", "position", "--resolution", "64"])
    assert r.exit_code == 0, r.output
    from PIL import Image as PILImage

    assert PILImage.open(pos).size == (64, 64)


def test_transform_is_written_as_khr_texture_transform(tmp_path, validate_gltf):
    out = tmp_path / "t.glb"
    r = run_cli(*["bake", str(DATA / "spot.obj"), "-o", str(out), "--source", "checker", "--resolution", "64",
                                 "--wrap", "repeat", "--transform", "scale=2 rotate=90",
                                 "--allow-shared-texels"])  # tiled: the contested texels are the point here
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["face_copies"] > 5856  # faces folded in from the other periods
    assert_valid_gltf(validate_gltf(out))
    doc, _ = read_glb(out)
    ext = doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"]["KHR_texture_transform"]
    assert ext["scale"] == pytest.approx([2, 2]) and abs(ext["rotation"]) == pytest.approx(math.pi / 2)
    r = run_cli(*["bake", str(DATA / "spot.obj"), "-o", str(out), "--source", "checker",
                                 "--transform", "1 0.5 0 0 1 0 0 0 1"])
    assert r.exit_code == 1 and "shear" in r.stderr


def test_a_transformed_bake_replaces_the_slot_it_fills_and_names_the_textures_it_drops(tmp_path, validate_gltf):
    """A material whose textures are mapped without a transform gets a transformed bake in
    the slot that already holds one (base colour: it was a crash, "multiple values for
    'texture'"); its other textures cannot share the new mapping, so they go, by name."""
    base, both, out = tmp_path / "base.glb", tmp_path / "both.glb", tmp_path / "t.glb"
    assert run_cli("bake", DATA / "spot.obj", "-o", base, "--source", "checker", "--resolution", "32").exit_code == 0
    assert run_cli("bake", base, "-o", both, "--source", "normal:noise", "--resolution", "32").exit_code == 0
    r = run_cli("bake", both, "-o", out, "--source", "stripes", "--resolution", "32", "--transform", "rotate=90")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["dropped_textures"] == ["baked_checker: normalTexture"]
    assert "texture(s) dropped (baked_checker: normalTexture)" in r.stderr
    assert_valid_gltf(validate_gltf(out))
    doc, _ = read_glb(out)
    (material,) = doc["materials"]
    assert "normalTexture" not in material
    colour = material["pbrMetallicRoughness"]["baseColorTexture"]
    assert abs(colour["extensions"]["KHR_texture_transform"]["rotation"]) == pytest.approx(math.pi / 2)
    assert doc["images"][doc["textures"][colour["index"]]["source"]].get("name") == "baked_stripes"


@pytest.mark.parametrize("target, channels, factors", [
    ("roughness", (None, "v", None), {"roughnessFactor": 1.0}),
    ("metallic", (None, None, "v"), {"metallicFactor": 1.0}),
    ("occlusion", ("v", "v", "v"), {}),
    ("emissive", ("c", "c", "c"), {}),
])
def test_bake_targets_fill_their_slot_with_the_right_channels(tmp_path, target, channels, factors, validate_gltf):
    """The checker baked as base colour gives the brightness v; each target lays it out as
    glTF reads that slot (roughness G, metallic B, occlusion R), the other channels white."""
    base, out = tmp_path / "base.glb", tmp_path / "t.glb"
    args = ["--source", "checker", "--resolution", "32", "--filter", "linear"]
    assert run_cli("bake", DATA / "spot.obj", "-o", base, *args).exit_code == 0
    r = run_cli("bake", base, "-o", out, *args, "--target", target)
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["target"] == target
    assert_valid_gltf(validate_gltf(out))
    doc, _ = read_glb(out)
    blob = _binary(out)
    mat = doc["materials"][0]
    key = {"roughness": "metallicRoughnessTexture", "metallic": "metallicRoughnessTexture",
           "occlusion": "occlusionTexture", "emissive": "emissiveTexture"}[target]
    info = mat["pbrMetallicRoughness"].get(key) or mat.get(key)
    assert "baseColorTexture" in mat["pbrMetallicRoughness"]  # the first bake stays beside it
    px = _image_pixels(doc, blob, doc["textures"][info["index"]]["source"])
    colour = _image_pixels(doc, blob, doc["textures"][mat["pbrMetallicRoughness"]["baseColorTexture"]["index"]]["source"])
    v = np.round(colour.astype(float).mean(axis=2))
    for c, want in enumerate(channels):
        expect = {None: 255, "v": v, "c": colour[..., c]}[want]
        assert np.abs(px[..., c].astype(float) - expect).max() <= 1, (target, c)
    for k, value in factors.items():
        assert mat["pbrMetallicRoughness"][k] == value
    if target == "emissive":
        assert mat["emissiveFactor"] == [1.0, 1.0, 1.0]


def test_normal_maps_go_to_the_normal_slot_only(tmp_path):
    r = run_cli("bake", DATA / "spot.obj", "-o", tmp_path / "a.glb", "--source", "checker", "--target", "normal")
    assert r.exit_code == 2 and "--target normal takes a tangent-space normal map" in r.output  # before any work
    r = run_cli("bake", DATA / "spot.obj", "-o", tmp_path / "b.glb", "--source", "normal:noise", "--target", "occlusion")
    assert r.exit_code == 2 and "goes to --target normal" in r.output


def _binary(path):
    data = path.read_bytes()
    n = int.from_bytes(data[12:16], "little")
    return data[20 + n + 8 :]


def _image_pixels(doc, blob, image_index):
    import io

    from PIL import Image as PILImage

    view = doc["bufferViews"][doc["images"][image_index]["bufferView"]]
    data = blob[view.get("byteOffset", 0) : view.get("byteOffset", 0) + view["byteLength"]]
    return np.asarray(PILImage.open(io.BytesIO(data)).convert("RGB"))


def _slot_pixels(doc, blob, mat, key):
    info = mat["pbrMetallicRoughness"].get(key) or mat.get(key)
    return info, _image_pixels(doc, blob, doc["textures"][info["index"]]["source"])


def test_several_targets_in_one_run_and_orm_packing(tmp_path, validate_gltf):
    """checker -> base colour, stripes -> roughness, checker -> metallic in one run: the
    roughness survives the metallic bake (one image, G and B); with --orm occlusion joins
    them in R and both slots use that one image."""
    base = tmp_path / "base.glb"
    common = ["--resolution", "32", "--filter", "linear"]
    assert run_cli("bake", DATA / "spot.obj", "-o", base, "--source", "checker", *common).exit_code == 0
    doc, _ = read_glb(base)
    colour = _image_pixels(doc, _binary(base), 0)
    v = np.round(colour.astype(float).mean(axis=2))  # the checker's brightness
    out = tmp_path / "three.glb"
    r = run_cli("bake", base, "-o", out, *common, "--source", "stripes", "--target", "roughness",
                "--source", "checker", "--target", "metallic")
    assert r.exit_code == 0, r.output
    report = json.loads(r.stdout)
    assert [b["target"] for b in report["bakes"]] == ["roughness", "metallic"]
    assert_valid_gltf(validate_gltf(out))
    doc, _ = read_glb(out)
    blob, mat = _binary(out), doc["materials"][0]
    _, mr = _slot_pixels(doc, blob, mat, "metallicRoughnessTexture")
    assert np.abs(mr[..., 2].astype(float) - v).max() <= 1  # metallic: the checker
    assert mr[..., 1].std() > 20 and np.abs(mr[..., 1].astype(float) - v).mean() > 20  # roughness: the stripes
    assert "baseColorTexture" in mat["pbrMetallicRoughness"]
    # --orm: occlusion from the checker joins them; one image, both slots.
    orm = tmp_path / "orm.glb"
    r = run_cli("bake", out, "-o", orm, *common, "--source", "checker", "--target", "occlusion", "--orm")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["packing"] == "orm"
    assert_valid_gltf(validate_gltf(orm))
    doc, _ = read_glb(orm)
    blob, mat = _binary(orm), doc["materials"][0]
    occ_info, occ = _slot_pixels(doc, blob, mat, "occlusionTexture")
    mr_info, packed = _slot_pixels(doc, blob, mat, "metallicRoughnessTexture")
    assert doc["textures"][occ_info["index"]]["source"] == doc["textures"][mr_info["index"]]["source"]
    assert np.abs(packed[..., 0].astype(float) - v).max() <= 1
    assert np.array_equal(packed[..., 1:], mr[..., 1:])  # roughness and metallic kept as they were
    # usage errors before any work
    for args, words in ((["--source", "checker", "--source", "noise", "--target", "roughness"], "as many --target"),
                        (["--source", "checker", "--target", "emissive", "--orm"], "--orm packs"),
                        (["--source", "checker", "--target", "roughness", "--source", "noise", "--target",
                          "roughness"], "each slot once")):
        r = run_cli("bake", base, "-o", tmp_path / "x.glb", *args)
        assert r.exit_code == 2 and words in r.output, (args, r.output)


BPY = Path(os.environ.get("UVTOOL_BPY", Path.home() / ".cache/uvtool-bench/bpy-venv/bin/python"))


def test_blender_reads_every_slot_of_one_run(tmp_path, validate_gltf):
    """Six bakes in one run fill all five slots (ORM packed); Blender's importer wires each
    image channel to the input glTF means (tests/blender_check.py traces the node tree)."""
    if not BPY.exists():
        pytest.skip(f"no Python with bpy at {BPY} (set UVTOOL_BPY)")
    out = tmp_path / "all.glb"
    r = run_cli("bake", DATA / "spot.obj", "-o", out, "--resolution", "64", "--orm",
                "--source", "checker", "--target", "base-color", "--source", "normal:noise", "--target", "normal",
                "--source", "stripes", "--target", "emissive", "--source", "turbulence", "--target", "roughness",
                "--source", "checker", "--target", "metallic", "--source", "ao:8", "--target", "occlusion")
    assert r.exit_code == 0, r.output
    assert_valid_gltf(validate_gltf(out))
    res = subprocess.run([str(BPY), str(Path(__file__).parent / "blender_check.py"), str(out), "--frames", "1"],
                         capture_output=True, text=True, timeout=300, check=False)
    (obj,) = [o for o in json.loads(res.stdout.strip().splitlines()[-1])["objects"].values() if o["type"] == "MESH"]
    slots = obj["materials"][0]["slots"]
    orm = slots["Occlusion"][0]
    assert orm == "baked_orm" and slots["Base Color"][0] == "baked_checker"  # the image names are written
    assert slots["Occlusion"] == [orm, "R"] and slots["Roughness"] == [orm, "G"] and slots["Metallic"] == [orm, "B"]
    assert slots["Base Color"][1] == slots["Emission Color"][1] == "RGB"
    images = {slots[k][0] for k in ("Base Color", "Emission Color", "Normal")}
    assert len(images) == 3 and orm not in images  # four images: colour, emission, normal map, ORM


def test_an_orm_ktx2_bake_reads_back_as_one_image_with_its_ktx2(tmp_path):
    pytest.importorskip("alktx2")
    out = tmp_path / "orm.glb"
    r = run_cli("bake", DATA / "spot.obj", "-o", out, "--resolution", "32", "--mipmaps", "ktx2", "--orm",
                "--source", "turbulence", "--target", "roughness", "--source", "checker", "--target", "occlusion")
    assert r.exit_code == 0, r.output
    x = read_mesh(out).materials[0]
    assert x.occlusion_texture is x.metallic_roughness_texture  # one image for both slots, after reading too
    assert x.occlusion_texture.ktx2 is not None  # its KHR_texture_basisu KTX2 beside the PNG
