"""`uvtool plot`: UV layout pictures."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import DATA, run_cli

from uvtool import Mesh, UVSet
from uvtool.errors import MeshDataError
from uvtool.pictures import plot_layout
from uvtool.pictures.layout import _FLIPPED, SVG_MAX_FACES

SQUARE_V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
SQUARE_F = np.array([[0, 1, 2], [0, 2, 3]])


def square(uv) -> Mesh:
    return Mesh(SQUARE_V, SQUARE_F, (UVSet(np.asarray(uv, float), SQUARE_F),))


def test_a_quarter_square_covers_a_quarter_of_the_frame():
    m = square([[0, 0], [0.5, 0], [0.5, 0.5], [0, 0.5]])
    layout = plot_layout(m, "charts", size=64)
    assert layout.frame == (0.0, 0.0, 1.0, 1.0)
    px = layout.image[-64:, :64].reshape(-1, 3)
    colours, counts = np.unique(px, axis=0, return_counts=True)
    fill = counts[np.any(colours != 255, axis=1) & np.any(colours != 150, axis=1)].max()
    # the chart fills the bottom-left quarter: 32 x 32 pixels, less its outline (4 x 32) and grid lines
    assert 32 * 32 - 4 * 32 - 2 * 32 <= fill <= 32 * 32
    assert np.all(layout.image[-62:-34, 34:62] == 255)  # the top right stays empty


def test_the_frame_grows_to_the_tiles_a_layout_reaches():
    m = square([[0, 0], [2, 0], [2, 1], [0, 1]])
    layout = plot_layout(m, "charts", size=128)
    assert layout.frame == (0.0, 0.0, 2.0, 1.0)
    m = square([[0, 0], [40, 0], [40, 1], [0, 1]])
    with pytest.raises(MeshDataError, match="texture periods"):
        plot_layout(m, "charts", size=64)


def test_a_layout_without_a_measured_face_is_drawn_with_l2_none():
    """Every face collapsed in UV (the corpus's zero-area face under a cube map): analyze's
    L2 is None, and the picture says so instead of failing on it."""
    m = square([[0.3, 0.3], [0.5, 0.5], [0.7, 0.7], [0.4, 0.4]])  # every UV on one line: no UV area
    for svg in (False, True):
        layout = plot_layout(m, "stretch", size=64, svg=svg)
        assert layout.figures["stretch_l2"] is None
    assert "L2 none" in layout.svg


def test_the_charts_key_shows_the_charts_colours():
    """Two charts (two squares apart in UV): the legend's swatch holds the colours they are
    drawn in (it was one fixed light blue whatever the palette)."""
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [3, 0, 0], [4, 0, 0], [4, 1, 0], [3, 1, 0]], float)
    F = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]])
    UV = np.vstack([V[:4, :2] * 0.4, V[4:, :2] * 0.4 - [0.6, 0]])
    layout = plot_layout(Mesh(V, F, (UVSet(UV, F),)), "charts", size=128)
    assert layout.figures["charts"] == 2
    legend = {tuple(c) for c in layout.image[:, 130:].reshape(-1, 3)}
    colours, counts = np.unique(layout.image[-128:, :128].reshape(-1, 3), axis=0, return_counts=True)
    fills = [tuple(c) for c in colours[np.argsort(-counts)] if len(set(c)) > 1][:2]  # the two charts' fills
    assert len(fills) == 2 and set(fills) <= legend, fills


def test_flipped_faces_are_outlined_in_red():
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0], [2, 1, 0]], float)
    F = np.array([[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]])
    UV = V[:, :2] / 2
    UV[5] = [0.3, 0.2]  # folds the last face over: against its chart's orientation
    layout = plot_layout(Mesh(V, F, (UVSet(UV, F),)), "flips", size=64)
    assert layout.figures["flipped_faces"] >= 1
    assert np.all(layout.image == _FLIPPED, axis=2).any()


@pytest.mark.parametrize("colour", ["stretch", "conformal", "area", "density", "overlaps"])
def test_heat_maps_draw(colour):
    from uvtool.io import read_mesh

    layout = plot_layout(read_mesh(str(DATA / "spot.obj")), colour, size=128)
    assert layout.frame == (-1.0, 0.0, 1.0, 1.0)  # spot's shipped UVs reach u = -0.052
    assert layout.image.shape[1] > 128 and len(np.unique(layout.image.reshape(-1, 3), axis=0)) > 50


def test_svg_has_one_polygon_per_face_and_is_refused_for_huge_meshes():
    m = square([[0, 0], [1, 0], [1, 1], [0, 1]])
    svg = plot_layout(m, "area", size=64, svg=True).svg
    assert svg.startswith("<svg") and svg.count("<polygon") == 2
    V = np.zeros((3, 3))
    V[1, 0] = V[2, 1] = 1
    big = Mesh(V, np.zeros((SVG_MAX_FACES + 1, 3), int) + [0, 1, 2],
               (UVSet(V[:, :2], np.zeros((SVG_MAX_FACES + 1, 3), int) + [0, 1, 2]),))
    with pytest.raises(MeshDataError, match="SVG"):
        plot_layout(big, "charts", svg=True)


def test_cli_writes_png_svg_and_the_figures(tmp_path):
    r = run_cli("plot", DATA / "spot.obj", "-o", tmp_path / "a.png", "--color", "stretch", "--size", "128",
                "--report", tmp_path / "a.json")
    assert r.exit_code == 0, r.output
    assert (tmp_path / "a.png").read_bytes()[:4] == b"\x89PNG"
    figures = json.loads((tmp_path / "a.json").read_text())
    assert figures["color"] == "stretch" and figures["charts"] >= 1
    u0, v0, u1, v1 = figures["frame"]
    assert u0 <= 0 and v0 <= 0 and u1 >= 1 and v1 >= 1 and all(float(x).is_integer() for x in figures["frame"])
    r = run_cli("plot", DATA / "spot.obj", "-o", tmp_path / "a.svg", "--size", "128")
    assert r.exit_code == 0 and (tmp_path / "a.svg").read_text().startswith("<svg")
    r = run_cli("plot", DATA / "spot.obj", "-o", tmp_path / "b.png", "--texture")
    assert r.exit_code == 2 and "has none" in r.output
    r = run_cli("plot", DATA / "spot.obj", "-o", tmp_path / "b.jpg")
    assert r.exit_code == 2


def two_charts(split: float) -> Mesh:
    """Two separate quads side by side in UV: [0, split] and [split, 1] along u."""
    V = np.array([[0, 0, 0], [split, 0, 0], [split, 1, 0], [0, 1, 0],
                  [split, 0, 0.1], [1, 0, 0.1], [1, 1, 0.1], [split, 1, 0.1]], float)
    F = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]])
    return Mesh(V, F, (UVSet(V[:, :2], F),))


def test_mip_clash_counts_the_blocks_that_straddle_a_chart_border():
    # The border at u = 17/64 of a 64^2 texture: texel column 16 is chart A, 17 chart B. Level 0 never
    # mixes; the level-1 column of blocks holding texels 16-17 does (32 blocks), level 2 (16-19) 16 blocks,
    # level 3 (16-23) 8 blocks: one block column from top to bottom each time.
    m = two_charts(17 / 64)
    for level, mixed, blocks in ((0, 0, 64 * 64), (1, 32, 32 * 32), (2, 16, 16 * 16), (3, 8, 8 * 8)):
        fig = plot_layout(m, f"mip-clash:{level}", size=128, resolution=64).figures["mip_clash"]
        assert (fig["mixed"], fig["blocks"]) == (mixed, blocks), level
    # A border on a level-3 block edge (u = 16/64) mixes nothing up to level 3, then a column at level 4.
    m = two_charts(16 / 64)
    assert plot_layout(m, "mip-clash:3", size=128, resolution=64).figures["mip_clash"]["mixed"] == 0
    layout = plot_layout(m, "mip-clash:5", size=128, resolution=64)
    assert layout.figures["mip_clash"]["mixed"] == 2  # 2 x 2 blocks of 32 texels: the left column mixes
    plain = plot_layout(m, "charts", size=128, resolution=64).image
    top = layout.image.shape[0] - 128  # the title line above the square
    changed = np.any(layout.image[top:, :128] != plain[top:, :128], axis=2)
    cols = np.flatnonzero(changed.any(axis=0))
    assert len(cols) and cols.max() < 64  # painted: the left half of the square only
    for bad in ("mip-clash", "mip-clash:x", "mip-clash:20", "charts:2"):
        with pytest.raises(MeshDataError):
            plot_layout(m, bad, size=64)


def test_cli_mip_clash(tmp_path):
    out = tmp_path / "clash.png"
    res = run_cli("plot", DATA / "spot.obj", "-o", out, "--color", "mip-clash:3", "--report", tmp_path / "r.json")
    assert res.exit_code == 0, res.output
    fig = json.loads((tmp_path / "r.json").read_text())["mip_clash"]
    assert fig["level"] == 3 and 0 < fig["mixed"] < fig["blocks"]
    res = run_cli("plot", DATA / "spot.obj", "-o", out, "--color", "mip-clash:99")
    assert res.exit_code == 2 and "mip level" in res.output


def test_a_layout_stored_per_corner_is_outlined_at_its_border_only():
    from uvtool import topology
    from uvtool.pictures.layout import _outline_edges

    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    V = np.column_stack([uv, np.zeros(4)])
    shared = _outline_edges(topology(V, SQUARE_F), UVSet(uv, SQUARE_F), np.ones(2, bool))
    F6 = np.arange(6).reshape(2, 3)  # a vertex per corner, as glTF stores a layout
    per_corner = _outline_edges(topology(V[SQUARE_F.ravel()], F6), UVSet(uv[SQUARE_F.ravel()], F6), np.ones(2, bool))
    assert len(shared) == len(per_corner) == 4  # the diagonal both triangles share is no outline


def test_stacked_copies_are_drawn_once_and_the_picture_is_the_same(monkeypatch):
    """Faces repeating one another's UV triangles (a mesh whose faces all take the whole
    texture): only the last of each set is drawn, as it wins its pixels anyway."""
    import trimesh

    import uvtool.geometry as geometry
    import uvtool.pictures.layout as layout

    rng = np.random.default_rng(4)
    s = trimesh.creation.icosphere(subdivisions=3)
    F = np.asarray(s.faces, dtype=np.int64)
    FUV = rng.integers(0, 40, (8, 3))[rng.integers(0, 8, len(F))]  # 1,280 faces, 8 distinct UV triangles
    mesh = Mesh(np.asarray(s.vertices), F, (UVSet(rng.random((40, 2)), FUV),))
    drawn = []
    original = layout._last_copies
    monkeypatch.setattr(layout, "_last_copies", lambda *a: drawn.append(len(original(*a))) or original(*a))
    stacked = plot_layout(mesh, "stretch", size=256).image
    assert drawn == [8]
    monkeypatch.setattr(geometry, "STACKED_LAYERS", np.inf)
    np.testing.assert_array_equal(stacked, plot_layout(mesh, "stretch", size=256).image)
