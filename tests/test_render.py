"""The software renderer against answers worked out by hand (ray casts, footprint
formulas, box geometry, round trips) and against three.js."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image as PILImage

from uvtool.mesh import (
    CLAMP_TO_EDGE,
    MIRRORED_REPEAT,
    REPEAT,
    Material,
    Mesh,
    Sampler,
    TextureTransform,
    UVSet,
)
from uvtool.pictures.camera import Camera, fit_camera
from uvtool.pictures.envmap import (
    cube_sheet,
    envmap_from_pixels,
    equirect_directions,
    to_cube,
    to_equirect,
)
from uvtool.pictures.render import checker_image, render
from uvtool.pictures.sampling import MipTexture, lookup, parse_filter
from uvtool.pictures.zbuffer import rasterize_clip
from uvtool.texture.mips import linear_to_srgb

DATA = Path(__file__).parent.parent / "data"
THREE = Path.home() / ".cache/render_glb/node_modules/three"


def quad(corners, uv=((0, 0), (1, 0), (1, 1), (0, 1)), **kw) -> Mesh:
    F = np.array([[0, 1, 2], [0, 2, 3]])
    return Mesh(np.asarray(corners, float), F, (UVSet(np.asarray(uv, float), F),), **kw)


def ray_plane_uv(cam: Camera, origin, du, dv):
    """Analytic texture coordinates of the plane ``origin + u du + v dv`` seen through every pixel
    centre (NaN where the ray misses the unit square of (u, v))."""
    D = cam.rays().reshape(-1, 3)
    eye = np.asarray(cam.eye)
    n = np.cross(du, dv)
    t = ((np.asarray(origin) - eye) @ n) / (D @ n)
    P = eye + t[:, None] * D - origin
    A = np.column_stack([du, dv])
    uv = np.linalg.lstsq(A, P.T, rcond=None)[0].T
    inside = (t > 0) & (uv >= 0).all(axis=1) & (uv <= 1).all(axis=1)
    uv[~inside] = np.nan
    return uv.reshape(cam.height, cam.width, 2)


# A slanted plane: 2 x 2 units, tilted 70 degrees away from a camera looking at its centre.
SLANT = dict(origin=np.array([-1.0, 0.0, 1.0]), du=np.array([2.0, 0.0, 0.0]), dv=np.array([0.0, 0.0, -2.0]))
SLANT_CAM = Camera((0.0, 0.7, 1.9), (0.0, 0.0, 0.0), fov=50, width=200, height=200, near=0.01, far=100)


def slanted_plane() -> Mesh:
    o, du, dv = SLANT["origin"], SLANT["du"], SLANT["dv"]
    return quad([o, o + du, o + du + dv, o + dv])


def test_a_fan_of_slivers_covers_exactly_the_pixel_centres_inside_them():
    """4,000 slivers from one hub (a CAD cap): each triangle tests only the columns it reaches
    on a row. Every pixel centre strictly inside a sliver is that sliver's, the ones outside the
    disc are empty, and a covered centre lies in (the closure of) its face: tested in numpy."""
    k = 4000
    ang = np.linspace(0, 2 * np.pi, k, endpoint=False) + 0.3
    C = np.zeros((k + 1, 4))
    C[1:, 0], C[1:, 1], C[:, 2], C[:, 3] = 0.93 * np.cos(ang), 0.87 * np.sin(ang), 0.5, 1.0
    F = np.column_stack([np.zeros(k, np.int64), np.arange(1, k + 1), np.roll(np.arange(1, k + 1), -1)])
    W, H = 96, 80
    fr = rasterize_clip(C, F, W, H)
    x, y = (C[:, 0] * 0.5 + 0.5) * W, (0.5 - C[:, 1] * 0.5) * H  # screen positions, as the rasteriser's
    px, py = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    P = np.column_stack([px.ravel(), py.ravel()])
    T = np.stack([np.column_stack([x[F[:, c]], y[F[:, c]]]) for c in range(3)], axis=1)  # (k, 3, 2)

    def edge(a, b):  # (pixels, k) signed area of (a, b, p)
        return ((T[None, :, b, 0] - T[None, :, a, 0]) * (P[:, None, 1] - T[None, :, a, 1])
                - (T[None, :, b, 1] - T[None, :, a, 1]) * (P[:, None, 0] - T[None, :, a, 0]))

    e = np.stack([edge(0, 1), edge(1, 2), edge(2, 0)])  # every sliver is wound the same way
    sign = np.sign(e[:, 0, :].sum()) or 1.0
    inside = (sign * e > 1e-9).all(axis=0)  # strictly: no ties
    closed = (sign * e > -1e-9).all(axis=0)
    face = fr.face.ravel()
    strict = inside.any(axis=1)
    assert np.array_equal(face[strict], inside[strict].argmax(axis=1))
    assert (face[~closed.any(axis=1)] == -1).all()
    covered = face >= 0
    assert closed[np.flatnonzero(covered), face[covered]].all()
    assert covered.sum() > 0.5 * W * H


def test_perspective_correct_uvs_match_a_ray_cast_and_affine_ones_do_not():
    mesh, cam = slanted_plane(), SLANT_CAM
    truth = ray_plane_uv(cam, **SLANT)
    results = {}
    for perspective in (True, False):
        frags = rasterize_clip(cam.clip_coordinates(mesh.V), mesh.F, cam.width, cam.height, cam.near, perspective)
        uv, _, _ = frags.interpolate(mesh.uv_sets[0].UV, mesh.uv_sets[0].FUV)
        ref = truth[frags.covered]
        both = np.isfinite(ref).all(axis=1)
        assert both.mean() > 0.99  # coverage agrees with the ray cast except on the outline
        results[perspective] = np.abs(uv[both] - ref[both]).max()
    assert results[True] < 2e-5
    assert results[False] > 0.05  # the naive interpolation bends the checker's lines


def test_checker_through_the_pipeline_matches_the_ray_cast_parity():
    mesh, cam = slanted_plane(), SLANT_CAM
    truth = ray_plane_uv(cam, **SLANT)
    cells = 8
    wrong = {}
    for perspective in (True, False):
        r = render(mesh, cam, texture=checker_image(1024, cells), filter="nearest", unlit=True,
                   perspective=perspective)
        inside = np.isfinite(truth).all(axis=2) & (r.face >= 0)
        cell = np.floor(truth[inside] * cells).astype(int)
        # checker_image: row 0 is the top (v = 1), bright where column + row index is even.
        bright = (cell[:, 0] + (cells - 1 - cell[:, 1])) % 2 == 0
        got = r.image[inside][:, 0] > 128
        # Pixels within a hair of a cell line may go either way.
        frac = truth[inside] * cells - np.floor(truth[inside] * cells)
        clear = (np.minimum(frac, 1 - frac) > 1e-3).all(axis=1)
        wrong[perspective] = np.mean(got[clear] != bright[clear])
    assert wrong[True] == 0.0
    assert wrong[False] > 0.05


@pytest.mark.parametrize("distance,tilt_deg", [(2.0, 0.0), (6.0, 0.0), (3.0, 60.0), (3.0, 75.0)])
def test_mip_level_follows_the_footprint_formula(distance, tilt_deg):
    """At the centre of the picture the footprint's longer axis is (T/S) d / (f cos θ) texels,
    f the focal length in pixels: trilinear picks log2 of that; anisotropic divides by its probes."""
    S, T, fov, px = 1.0, 1024, 40.0, 257  # odd size: a pixel centre on the optical axis
    th = math.radians(tilt_deg)
    du = np.array([S, 0.0, 0.0])
    dv = np.array([0.0, S * math.cos(th), -S * math.sin(th)])
    mesh = quad([-du / 2 - dv / 2, du / 2 - dv / 2, du / 2 + dv / 2, -du / 2 + dv / 2])
    cam = Camera((0.0, 0.0, distance), (0.0, 0.0, 0.0), fov=fov, width=px, height=px, near=0.01, far=100)
    f = (px / 2) / math.tan(math.radians(fov) / 2)
    rho = T / S * distance / (f * math.cos(th))
    r = render(mesh, cam, texture=checker_image(T), filter="trilinear", unlit=True)
    assert r.lod[px // 2, px // 2] == pytest.approx(math.log2(rho), abs=1e-3)
    r = render(mesh, cam, texture=checker_image(T), filter="anisotropic", probes=16, unlit=True)
    probes = math.ceil(1 / math.cos(th) - 1e-9)
    assert r.lod[px // 2, px // 2] == pytest.approx(math.log2(rho / probes), abs=1e-3)


def test_anisotropic_is_closer_than_trilinear_to_a_supersampled_reference_at_grazing_angles():
    # A tiled checker floor seen almost edge on; the reference averages 64 bilinear samples per pixel.
    corners = [(-20.0, 0.0, 2.0), (20.0, 0.0, 2.0), (20.0, 0.0, -40.0), (-20.0, 0.0, -40.0)]
    mesh = quad(corners, uv=[(-10, -1), (10, -1), (10, 20), (-10, 20)])
    cam = Camera((0.0, 0.35, 2.0), (0.0, 0.0, -8.0), fov=45, width=96, height=96, near=0.01, far=100)
    tex = checker_image(256, 16)
    ref = render(mesh, cam, texture=tex, filter="bilinear", unlit=True, supersample=8)
    full = (ref.face.reshape(96, 8, 96, 8) >= 0).all(axis=(1, 3))
    err = {}
    for name, probes in (("trilinear", 1), ("anisotropic", 16)):
        r = render(mesh, cam, texture=tex, filter=name, probes=probes, unlit=True)
        err[name] = float(np.abs(r.linear - ref.linear)[full].mean())
    # Measured: trilinear 0.052, anisotropic:16 0.015 (mean linear error per channel).
    assert err["anisotropic"] < 0.5 * err["trilinear"], err
    assert err["anisotropic"] < 0.03, err


def test_wrap_modes_and_texture_transform():
    img = np.zeros((4, 4, 3), np.uint8)
    img[..., 0] = np.arange(4)[None, :] * 60  # red grows to the right
    for wrap, u, column in ((REPEAT, 1.125, 0), (CLAMP_TO_EDGE, 1.125, 3), (MIRRORED_REPEAT, 1.125, 3),
                            (MIRRORED_REPEAT, -0.125, 0), (REPEAT, -0.125, 3)):
        tex = MipTexture.from_pixels(img, (wrap, wrap), kind="data")
        v, _ = lookup(tex, np.array([[u, 0.5 + 1 / 8]]), np.zeros((1, 4)), "nearest")
        assert v[0, 0] == pytest.approx(column * 60 / 255), (wrap, u)
    # KHR_texture_transform scale 2 repeats the picture twice: u = 0.625 reads u' = 1.25 -> column 1.
    mesh = quad([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)])
    from uvtool.io.images import encode_png, image_from_bytes

    image = image_from_bytes(encode_png(np.repeat(np.repeat(img, 64, 0), 64, 1)), name="columns")
    mat = Material(texture=image, transform=TextureTransform(scale=(2.0, 2.0)), sampler=Sampler())
    cam = Camera((0.0, 0.0, 3.0), (0.0, 0.0, 0.0), fov=40, width=64, height=64, near=0.01, far=10)
    plain = render(mesh.replace(materials=(Material(texture=image),)), cam, unlit=True, filter="nearest")
    scaled = render(mesh.replace(materials=(mat,)), cam, unlit=True, filter="nearest")
    assert not np.array_equal(plain.image, scaled.image)
    row = scaled.image[32, :, 0]
    inside = plain.face[32] >= 0
    assert len(np.unique(row[inside])) == 4  # the four columns, each seen twice
    assert np.count_nonzero(np.diff(row[inside].astype(int)) < 0) == 1  # one wrap back to column 0


def test_mip_chain_sizes_and_box_average():
    img = np.random.default_rng(1).integers(0, 256, (12, 20, 3), dtype=np.uint8)
    tex = MipTexture.from_pixels(img, kind="data")
    assert list(tex.widths) == [20, 10, 5, 2, 1] and list(tex.heights) == [12, 6, 3, 1, 1]
    level1 = tex.texels[tex.offsets[1]:tex.offsets[2]].reshape(6, 10, 3)
    np.testing.assert_allclose(level1[0, 0], img[:2, :2].reshape(-1, 3).mean(axis=0) / 255, atol=1e-6)
    assert parse_filter("anisotropic:4") == ("anisotropic", 4) and parse_filter("trilinear") == ("trilinear", 1)
    for bad in ("bilinear:2", "cubic", "anisotropic:0", "anisotropic:x"):
        with pytest.raises(Exception):
            parse_filter(bad)


def box(lo, hi):
    """(8, 3) corners and (12, 3) triangles of an axis-aligned box."""
    V = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], float)
    F = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],
                  [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return V, F


def test_shadow_of_a_box_falls_where_geometry_says():
    plane = np.array([(-2, 0, -2), (2, 0, -2), (2, 0, 2), (-2, 0, 2)], float)
    lo, hi = np.array([-0.5, 0.0, -0.5]), np.array([0.5, 1.0, 0.5])
    corners, bf = box(lo, hi)
    V = np.vstack([plane, corners])
    F = np.vstack([[[0, 1, 2], [0, 2, 3]], bf + 4])
    mesh = Mesh(V, F)
    L = np.array([1.0, 1.2, 0.5]) / np.linalg.norm([1.0, 1.2, 0.5])
    cam = Camera((0.0, 7.0, 4.0), (0.0, 0.0, 0.0), fov=50, width=160, height=160, near=0.01, far=100)
    r = render(mesh, cam, texture=None, light=L, shadows=True)
    frags = rasterize_clip(cam.clip_coordinates(V), F, 160, 160, cam.near)
    on_plane = (frags.face >= 0) & (frags.face < 2)
    P, _, _ = frags.interpolate(V, F, on_plane)
    # Slab test: does the ray P + t L (t > 0) pass through the box?
    with np.errstate(divide="ignore"):
        t1, t2 = (lo - P) / L, (hi - P) / L
    tnear = np.minimum(t1, t2).max(axis=1)
    tfar = np.maximum(t1, t2).min(axis=1)
    shadowed = (tfar >= np.maximum(tnear, 0))
    got = r.lit[on_plane] < 0.5
    assert shadowed.mean() > 0.05
    # Measured: 5.9% of the floor's pixels in shadow, 0 disagreeing.
    assert np.mean(got != shadowed) < 0.01
    # and the lit side of the box is lit, its far side not shadowed by the plane
    assert r.lit[frags.face >= 2].max() == 1.0


def smooth_colour(D):
    """A colour that varies smoothly with the direction (linear RGB in 0.1..0.9)."""
    D = D / np.linalg.norm(D, axis=1, keepdims=True)
    return 0.5 + 0.4 * D


def smooth_equirect(w: int):
    """The directions of a w x w/2 equirectangular picture's texel centres and the picture of
    :func:`smooth_colour` (sRGB uint8)."""
    u = (np.arange(w) + 0.5) / w
    v = 1 - (np.arange(w // 2) + 0.5) / (w // 2)
    uu, vv = np.meshgrid(u, v)
    D = equirect_directions(np.column_stack([uu.ravel(), vv.ravel()]))
    return D, np.round(linear_to_srgb(smooth_colour(D)) * 255).astype(np.uint8).reshape(w // 2, w, 3)


def test_equirect_to_cube_faces_point_the_opengl_way_and_round_trip():
    w = 512
    D, picture = smooth_equirect(w)
    env = envmap_from_pixels(picture)
    faces = to_cube(env, 64)
    axes = np.array([(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)], float)
    for k, axis in enumerate(axes):
        centre = faces[k][31:33, 31:33].reshape(-1, 3).mean(axis=0)
        np.testing.assert_allclose(centre, smooth_colour(axis[None])[0], atol=0.01)
    # face +Z's top row looks up (+Y), its left column towards -X (OpenGL: sc = +rx, tc = -ry)
    assert faces[4][0, 32, 1] > faces[4][63, 32, 1] and faces[4][32, 0, 0] < faces[4][32, 63, 0]
    sheet = np.round(linear_to_srgb(cube_sheet(faces, "cross")) * 255).astype(np.uint8)
    back = to_equirect(envmap_from_pixels(sheet), w)
    err = np.abs(back - smooth_colour(D).reshape(w // 2, w, 3))
    # Stated error of the round trip: 8-bit steps twice and two bilinear resamplings.
    assert err.mean() < 0.004 and err.max() < 0.03, (err.mean(), err.max())


def test_environment_background_and_mirror():
    env = envmap_from_pixels(smooth_equirect(256)[1])
    # A mirror facing the camera shows what is behind the camera: the environment along +Z.
    mesh = quad([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)])
    cam = Camera((0.0, 0.0, 3.0), (0.0, 0.0, 0.0), fov=60, width=65, height=65, near=0.01, far=10)
    r = render(mesh, cam, texture=None, env=env, mirror=True)
    want = 0.95 * smooth_colour(np.array([[0.0, 0.0, 1.0]]))[0]
    np.testing.assert_allclose(r.linear[32, 32], want, atol=0.01)
    # Background pixels show the environment along their rays.
    corner = cam.rays()[0, 0]
    np.testing.assert_allclose(r.linear[0, 0], smooth_colour(corner[None])[0], atol=0.01)


def test_camera_views_frame_the_mesh():
    mesh = Mesh(*box((0.0, 1.0, 2.0), (3.0, 1.5, 2.5)))
    for view in ("iso", "front", "back", "top", "bottom", "left", "right"):
        cam = fit_camera(mesh.V, view, 100, 60)
        r = render(mesh, cam, texture=None, unlit=True)
        ys, xs = np.nonzero(r.face >= 0)
        assert len(xs) > 0 and xs.min() > 0 and ys.min() > 0 and xs.max() < 99 and ys.max() < 59, view


def test_near_plane_clipping_keeps_the_visible_part():
    # A floor running under the camera: its near part is behind the eye, the rest must still be drawn.
    mesh = quad([(-5, -1, 5), (5, -1, 5), (5, -1, -5), (-5, -1, -5)])
    cam = Camera((0.0, 0.0, 0.0), (0.0, -0.2, -1.0), fov=60, width=80, height=80, near=0.05, far=100)
    frags = rasterize_clip(cam.clip_coordinates(mesh.V), mesh.F, 80, 80, cam.near)
    truth = ray_plane_uv(cam, origin=np.array([-5.0, -1.0, 5.0]), du=np.array([10.0, 0, 0]), dv=np.array([0, 0, -10.0]))
    assert np.array_equal(frags.covered, np.isfinite(truth).all(axis=2))
    uv, _, _ = frags.interpolate(mesh.uv_sets[0].UV, mesh.uv_sets[0].FUV)
    np.testing.assert_allclose(uv, truth[frags.covered], atol=1e-4)


def test_cli_render_and_envmap(tmp_path, run):
    out = tmp_path / "spot.png"
    res = run("render", DATA / "spot.obj", "-o", out, "--texture", "uvgrid", "--size", "96x64", "--report",
              tmp_path / "r.json", "--filter", "anisotropic:4", "--shadows")
    assert res.exit_code == 0, res.output
    assert PILImage.open(out).size == (96, 64)
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["filter"] == "anisotropic:4" and report["textures_sampled"] == ["base_color"]
    sheet = tmp_path / "turn.png"
    assert run("render", DATA / "spot.obj", "-o", sheet, "--turntable", "3", "--size", "32x32").exit_code == 0
    assert PILImage.open(sheet).size == (64, 64)
    # envmap: equirect -> six faces -> cross -> equirect
    eq = tmp_path / "sky.png"
    PILImage.fromarray(np.tile(np.linspace(0, 255, 64, dtype=np.uint8)[:, None, None], (1, 128, 3))).save(eq)
    pattern = str(tmp_path / "sky_{face}.png")
    assert run("envmap", eq, pattern, "--report", tmp_path / "e.json").exit_code == 0
    assert PILImage.open(tmp_path / "sky_px.png").size == (32, 32)
    assert run("envmap", pattern, tmp_path / "cross.png", "--layout", "cross").exit_code == 0
    assert PILImage.open(tmp_path / "cross.png").size == (128, 96)
    assert run("envmap", tmp_path / "cross.png", tmp_path / "back.png").exit_code == 0
    assert PILImage.open(tmp_path / "back.png").size == (128, 64)
    res = run("render", DATA / "spot.obj", "-o", tmp_path / "m.png", "--env", tmp_path / "cross.png", "--mirror",
              "--size", "32x32")
    assert res.exit_code == 0, res.output
    # errors a user can act on
    for args in (("--env", eq, "--mirror", "--texture", "nope.png"), ("--mirror",), ("--filter", "cubic"),
                 ("--size", "10"), ("--eye", "1,2")):
        res = run("render", DATA / "spot.obj", "-o", tmp_path / "x.png", *args)
        assert res.exit_code in (1, 2) and "Error" in res.output and "Traceback" not in res.output, args
    odd = tmp_path / "odd.png"
    PILImage.fromarray(np.zeros((60, 100, 3), np.uint8)).save(odd)
    res = run("envmap", odd, tmp_path / "y.png")
    assert res.exit_code == 1 and "2:1 equirectangular" in res.output


def test_render_agrees_with_threejs(tmp_path, run):
    chromium = shutil.which("chromium")
    if not (chromium and THREE.is_dir() and shutil.which("node")):
        pytest.skip("three.js and chromium not set up (../shared/tools/setup_render.sh)")
    glb = tmp_path / "spot.glb"
    assert run("convert", DATA / "spot.obj", glb, "--texture", DATA / "spot_texture.png").exit_code == 0
    from uvtool.io import read_mesh

    mesh = read_mesh(glb)
    W, H = 240, 180
    eye, target, fov = (2.2, 1.2, 3.0), (0.0, 0.1, 0.2), 35.0
    ours = render(mesh, fit_camera(mesh.V, width=W, height=H, fov=fov, eye=eye, target=target), unlit=True,
                  supersample=2)
    script = Path(__file__).parent / "js" / "render_frames.mjs"
    camera = ",".join(map(str, (*eye, *target, fov)))
    res = subprocess.run(["node", str(script), str(glb), str(tmp_path / "three.png"), "--times", "0", "--size",
                          f"{W}x{H}", "--camera", camera, "--unlit"],
                         capture_output=True, text=True, timeout=120, env={**os.environ, "THREE_DIR": str(THREE)})
    assert json.loads(res.stdout)["ok"], res.stdout + res.stderr
    three = np.asarray(PILImage.open(tmp_path / "three.png").convert("RGB")).astype(float)
    mine = ours.image.astype(float)
    inside = (ours.face.reshape(H, 2, W, 2) >= 0).all(axis=(1, 3))
    from scipy.ndimage import binary_erosion

    inner = binary_erosion(inside, iterations=1)
    diff = np.abs(mine - three)[inner].mean() / 255
    # Pixels that differ clearly anywhere in the picture (a silhouette or a texture out of place).
    off = np.mean(np.abs(mine - three).max(axis=2) > 32)
    # Measured: mean difference 0.2% of full scale inside the silhouette, 0.3% of pixels off by > 32/255.
    assert diff < 0.015, diff
    assert off < 0.01, off


def test_a_ktx2_images_own_mip_levels_are_the_ones_looked_up():
    pytest.importorskip("alktx2")
    from uvtool.io.images import encode_png, image_from_bytes
    from uvtool.io.ktx2 import encode_mips

    colours = [(255, 255, 255), (255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 255, 0), (0, 255, 255), (255, 0, 255)]
    levels = [np.full((64 >> k, 64 >> k, 3), colours[k], np.uint8) for k in range(7)]
    ktx, _ = encode_mips(levels, "data")
    plain = image_from_bytes(encode_png(levels[0]), name="white")
    own = dataclasses.replace(plain, ktx2=ktx)
    px, fov = 257, 40.0
    f = (px / 2) / math.tan(math.radians(fov) / 2)
    distance = 4 * f / 64  # the footprint at the centre: 4 texels, level 2 exactly
    mesh = quad([(-0.5, -0.5, 0), (0.5, -0.5, 0), (0.5, 0.5, 0), (-0.5, 0.5, 0)])
    cam = Camera((0.0, 0.0, distance), (0.0, 0.0, 0.0), fov=fov, width=px, height=px, near=0.01, far=100)
    r = render(mesh.replace(materials=(Material(texture=own),)), cam, unlit=True)
    assert r.lod[px // 2, px // 2] == pytest.approx(2.0, abs=1e-3)
    assert tuple(r.image[px // 2, px // 2]) == pytest.approx((0, 255, 0), abs=6)  # the file's level 2: green
    r = render(mesh.replace(materials=(Material(texture=plain),)), cam, unlit=True)
    assert tuple(r.image[px // 2, px // 2]) == (255, 255, 255)  # built from level 0: white all the way down
