"""A UV layout drawn: triangles in texture space over the [0,1]² frame, coloured
by chart or by a per-face measure of :func:`uvtool.metrics.analyze`.

The frame covers the unit square and every texture period (tile) the layout
reaches. Faces are filled by the texel rasteriser (one sample per pixel
centre, :func:`uvtool.texture.raster.rasterize`), chart outlines (seams and
boundaries) drawn over them, flipped faces outlined in red and overlapping
faces in magenta whatever the colouring. ``mip-clash:L`` paints the texel
blocks of mip level L (2^L x 2^L texels of the analysis resolution) that mix
two or more charts over the chart colours. A title line gives the report's key
figures; heat maps get a colour bar with its label and units, categorical
colourings a legend. PNG for any size; SVG (one polygon per face) for meshes
up to :data:`SVG_MAX_FACES` faces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from ..errors import MeshDataError
from ..geometry import bounds, stacked_copies
from ..mesh import Mesh

__all__ = ["COLOURINGS", "SVG_MAX_FACES", "Layout", "plot_layout"]

SVG_MAX_FACES = 50_000
MAX_TILES = 16  # periods per axis the frame may span
FRAME_SLACK = 1e-3

# name -> (label of the colour bar, what the values are, how they are mapped)
COLOURINGS = {
    "charts": ("chart", "categorical", None),
    "stretch": ("L2 stretch  sqrt((s1^2 + s2^2)/2), log scale", "log", (0.5, 2.0)),
    "conformal": ("conformal distortion  s1/s2", "sequential", (1.0, 2.0)),
    "area": ("area scale  log2 of (UV area share / 3D area share)", "diverging", (-2.0, 2.0)),
    "density": ("texel density  texels per mesh unit", "sequential", None),
    "flips": ("flipped faces", "categorical", None),
    "overlaps": ("overlapping faces", "categorical", None),
    "mip-clash": ("texel blocks of mip level L mixing charts", "categorical", None),
}
_CLASH = (255, 40, 0)


def parse_colour(colour: str) -> tuple[str, int | None]:
    """``"mip-clash:3"`` -> ``("mip-clash", 3)``; other colourings get None.

    Raises
    ------
    MeshDataError
        For an unknown colouring or a level outside 0..14.
    """
    name, _, level = colour.partition(":")
    if name == "mip-clash":
        if not level.isdigit() or not 0 <= int(level) <= 14:
            raise MeshDataError(f"mip-clash takes a mip level 0..14, e.g. mip-clash:3, not {colour!r}")
        return name, int(level)
    if name not in COLOURINGS or level:
        raise MeshDataError(f"--color is one of {', '.join(c for c in COLOURINGS if c != 'mip-clash')} or "
                            f"mip-clash:L, not {colour!r}")
    return name, None

# Perceptually ordered ramps (anchor colours, interpolated linearly).
_SEQUENTIAL = np.array([[48, 18, 59], [70, 107, 227], [40, 188, 235], [50, 241, 152], [165, 252, 60],
                        [244, 197, 58], [246, 110, 32], [190, 36, 8], [122, 4, 3]], float)  # turbo-like
_DIVERGING = np.array([[33, 102, 172], [103, 169, 207], [209, 229, 240], [247, 247, 247], [253, 219, 199],
                       [239, 138, 98], [178, 24, 43]], float)
_FLIPPED, _OVERLAP, _OUTLINE, _EMPTY = (230, 30, 30), (220, 0, 220), (20, 20, 20), (255, 255, 255)


@dataclass(frozen=True)
class Layout:
    """A drawn layout: the picture (h, w, 3) uint8, its frame ``(u0, v0, u1, v1)``,
    and the figures shown in its title."""

    image: np.ndarray
    frame: tuple[float, float, float, float]
    figures: dict
    svg: str | None = None


def plot_layout(mesh: Mesh, colour: str = "charts", uv_set: int = 0, size: int = 1024, texture=None,
                svg: bool = False, analysis=None, resolution: int = 1024, topo=None) -> Layout:
    """Draw UV set ``uv_set`` of ``mesh``.

    Parameters
    ----------
    mesh : Mesh
    colour : str
        One of :data:`COLOURINGS`, ``mip-clash`` with its level: ``mip-clash:L``.
    uv_set : int
    size : int
        Pixels along the frame's longer side (the unit square: ``size`` x
        ``size``), before the title line and the legend are added.
    texture : uvtool.mesh.Image, optional
        Drawn under the faces (repeated over the tiles), faces at 60% opacity.
    svg : bool
        Also make an SVG (refused over :data:`SVG_MAX_FACES` faces).
    analysis : uvtool.metrics.Analysis, optional
        Reuse an analysis of the same mesh and UV set.
    resolution : int
        Texture size of the analysis (utilization, mip-clash blocks).
    topo : uvtool.Topology, optional
        ``mesh``'s topology, if already built (else the analysis's).
    """
    from ..threads import side_thread

    from PIL import Image as PILImage
    from PIL import ImageDraw

    from ..connectivity import topology
    from ..metrics import analyze
    from ..texture.raster import rasterize

    colour, level = parse_colour(colour)
    if svg and len(mesh.F) > SVG_MAX_FACES:
        raise MeshDataError(f"an SVG of {len(mesh.F):,} faces would be huge (limit {SVG_MAX_FACES:,}): write a PNG")
    uv = mesh.uv(uv_set)
    finite = uv.finite_faces()
    used = np.zeros(len(uv.UV), bool)
    used[uv.FUV[finite]] = True
    frame = _frame(uv.UV[used] if used.any() else np.zeros((1, 2)))
    u0, v0, u1, v1 = frame
    scale = size / max(u1 - u0, v1 - v0)
    W, H = max(1, round((u1 - u0) * scale)), max(1, round((v1 - v0) * scale))
    T = (uv.UV - [u0, v0]) / [u1 - u0, v1 - v0]
    faces = _last_copies(uv, np.flatnonzero(finite), (u1 - u0) * (v1 - v0))
    with side_thread() as side:  # the faces are drawn while the layout is measured
        drawn_job = side.submit(lambda: rasterize(T, uv.FUV[faces], W, H, 1, barycentric=False).face[..., 0])
        a = analysis or analyze(mesh, uv_set=uv_set, resolution=resolution, topo=topo)
        drawn = drawn_job.result()
    topo = topo or a.topo or topology(mesh)
    pf, report = a.per_face, a.report
    colours, legend = _face_colours(colour, pf, report)
    hit = drawn >= 0
    palette = np.vstack([colours, np.array(_EMPTY, np.uint8)])
    img = palette[np.append(faces, len(colours))[drawn]]  # drawn == -1 (no face) picks the last entry
    if texture is not None:
        img = _under_texture(img, hit, texture, frame, W, H)
    figures_extra = {}
    if colour == "mip-clash":
        blocks = _clash_overlay(img, uv, pf["chart"], finite & ~np.asarray(pf["zero_area_uv"], bool), frame,
                                report["texels"]["resolution"], level)
        figures_extra = {"mip_clash": {"level": level, "resolution": report["texels"]["resolution"], **blocks}}
        legend = ("keys", [(f"{blocks['mixed']} of {blocks['blocks']} level-{level} blocks "
                            f"({2 ** level}x{2 ** level} texels) mix charts", _CLASH)])
    _grid_lines(img, frame, scale)
    edges = _outline_edges(topo, uv, finite)
    _draw_edges(img, T, edges, np.array(_OUTLINE, np.uint8))
    for flag, rgb in (("flipped", _FLIPPED), ("overlaps", _OVERLAP)):
        marked = np.flatnonzero(np.asarray(pf[flag]) > 0)
        if len(marked):
            fe = uv.FUV[marked]
            _draw_edges(img, T, np.vstack([fe[:, [0, 1]], fe[:, [1, 2]], fe[:, [2, 0]]]), np.array(rgb, np.uint8))
    figures = {**_figures(report), **figures_extra}
    picture = _decorate(PILImage.fromarray(img), colour, legend, figures, ImageDraw)
    out_svg = _svg(uv, finite, colours, frame, figures, colour, legend) if svg else None
    return Layout(np.asarray(picture), frame, figures, out_svg)


def _clash_overlay(img, uv, chart, valid, frame, resolution: int, level: int) -> dict:
    """Paint the blocks of mip ``level`` (of a ``resolution``² texture over [0,1]²)
    that mix charts, at 55% over the picture; returns the block counts."""
    from ..metrics.texels import chart_map, clash_blocks, covered_blocks

    cmap = chart_map(uv.UV, uv.FUV, chart, valid, resolution)
    mask = clash_blocks(cmap, level)
    n_v, n_u = mask.shape
    H, W = img.shape[:2]
    u0, v0, u1, v1 = frame
    us = u0 + (np.arange(W) + 0.5) / W * (u1 - u0)
    vs = v1 - (np.arange(H) + 0.5) / H * (v1 - v0)
    inside_u, inside_v = (us >= 0) & (us < 1), (vs >= 0) & (vs < 1)
    bi = np.clip(np.floor(us * n_u).astype(np.int64), 0, n_u - 1)
    bj = np.clip(np.floor(vs * n_v).astype(np.int64), 0, n_v - 1)
    paint = mask[bj[:, None], bi[None, :]] & inside_v[:, None] & inside_u[None, :]
    img[paint] = (0.45 * img[paint] + 0.55 * np.array(_CLASH)).astype(np.uint8)
    return {"mixed": int(mask.sum()), "blocks": int(covered_blocks(cmap, level).sum())}


def _last_copies(uv, faces: np.ndarray, frame_area: float) -> np.ndarray:
    """``faces`` (ascending) without those whose UV corners, in order, a later one repeats
    (:func:`~uvtool.geometry.stacked_copies`): a face drawn later covers the same pixels and
    wins them, so the picture is the same, and a mesh whose faces all take the whole texture
    no longer costs the faces times the pixels."""
    backwards = faces[::-1]
    copies = stacked_copies(uv.UV, uv.FUV[backwards], frame_area)
    return faces if copies is None else np.sort(backwards[copies[0]])


def _frame(UV: np.ndarray) -> tuple[float, float, float, float]:
    """The unit square grown to whole texture periods covering every UV."""
    lo, hi = bounds(UV)
    lo = np.floor(np.minimum(lo + FRAME_SLACK, 0.0))  # float noise past an edge adds no tile
    hi = np.ceil(np.maximum(hi - FRAME_SLACK, 1.0))
    if np.any(hi - lo > MAX_TILES):
        raise MeshDataError(f"the layout spans more than {MAX_TILES} texture periods along an axis; "
                            "plot a layout fitted to [0,1] (`uvtool project --fit`, `uvtool pack`)")
    return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


def _ramp(x: np.ndarray, anchors: np.ndarray) -> np.ndarray:
    """(n, 3) uint8 colours of ``x`` in [0, 1] along a piecewise-linear ramp."""
    t = np.clip(x, 0.0, 1.0) * (len(anchors) - 1)
    i = np.minimum(t.astype(np.int64), len(anchors) - 2)
    f = (t - i)[:, None]
    return np.round(anchors[i] * (1 - f) + anchors[i + 1] * f).astype(np.uint8)


def _chart_colours(n: int) -> np.ndarray:
    """(n, 3) uint8: distinct, light hues (golden-angle steps), so outlines show."""
    h = (np.arange(n) * 0.618033988749895) % 1.0
    s, v = 0.45 + 0.25 * ((np.arange(n) * 7) % 3) / 2, 0.95
    k = (h * 6)[:, None] + np.array([5.0, 3.0, 1.0])
    rgb = v - v * s[:, None] * np.clip(np.minimum(k % 6, 4 - k % 6), 0, 1)
    return np.round(rgb * 255).astype(np.uint8)


def _face_colours(colour: str, pf: dict, report: dict):
    """(m, 3) uint8 face colours and the legend: ('bar', label, lo, hi, anchors, unit ticks)
    or ('keys', [(label, rgb)]), ``rgb`` one colour or several (drawn side by side in the
    swatch: the charts' first colours)."""
    label, kind, span = COLOURINGS[colour]
    m = len(pf["chart"])
    measured = np.asarray(pf["measured"], bool)
    grey = np.array([200, 200, 200], np.uint8)
    if colour in ("charts", "mip-clash"):
        palette = _chart_colours(int(pf["chart"].max()) + 1 if m else 0)
        swatch = tuple(tuple(int(c) for c in rgb) for rgb in palette[:4]) or ((160, 200, 240),)
        return palette[pf["chart"]], ("keys", [(f"{report['charts']['count']} charts", swatch)])
    if colour in ("flips", "overlaps"):
        flag = np.asarray(pf["flipped" if colour == "flips" else "overlaps"]) > 0
        rgb = _FLIPPED if colour == "flips" else _OVERLAP
        out = np.where(flag[:, None], np.array(rgb, np.uint8), grey)
        return out, ("keys", [(f"{int(flag.sum())} {label}", rgb), ("others", tuple(int(c) for c in grey))])
    if colour == "stretch":
        values = np.sqrt((pf["s1"] ** 2 + pf["s2"] ** 2) / 2)
    elif colour == "conformal":
        values = pf["conformal"]
    elif colour == "area":
        values = np.log2(np.where(measured, pf["s1"] * pf["s2"], 1.0))
    else:
        values = pf["texel_density"]
    if span is None:  # density: the 1st to 99th percentile of the measured faces
        vals = values[measured]
        span = (float(np.percentile(vals, 1)), float(np.percentile(vals, 99))) if len(vals) else (0.0, 1.0)
        if span[1] <= span[0]:
            span = (span[0], span[0] + 1.0)
    anchors = _SEQUENTIAL if kind == "sequential" else _DIVERGING
    if kind == "log":  # 1 in the middle: below, the texture is denser than on average; above, sparser
        x = (np.log2(np.maximum(np.asarray(values, float), 1e-300)) - np.log2(span[0])) / np.log2(span[1] / span[0])
    else:
        x = (np.asarray(values, float) - span[0]) / (span[1] - span[0])
    out = _ramp(x, anchors)
    out[~measured] = grey
    return out, ("bar", label, span[0], span[1], anchors, kind == "log")


def _under_texture(img, hit, texture, frame, W, H):
    """Faces at 60% over the texture repeated across the frame's periods."""
    pixels = texture.pixels()[..., :3]
    th, tw = pixels.shape[:2]
    u0, v0, u1, v1 = frame
    us = u0 + (np.arange(W) + 0.5) / W * (u1 - u0)
    vs = v1 - (np.arange(H) + 0.5) / H * (v1 - v0)
    ti = np.floor((us % 1.0) * tw).astype(np.int64).clip(0, tw - 1)
    tj = np.floor((1.0 - vs % 1.0) * th).astype(np.int64).clip(0, th - 1)
    under = pixels[tj[:, None], ti[None, :]].astype(np.float64)
    out = under.copy()
    out[hit] = 0.6 * img[hit] + 0.4 * under[hit]
    return np.round(out).astype(np.uint8)


def _grid_lines(img, frame, scale):
    """Thin grey lines at every integer u and v (the texture periods)."""
    u0, v0, u1, v1 = frame
    H, W = img.shape[:2]
    for u in range(int(u0), int(u1) + 1):
        x = min(W - 1, max(0, round((u - u0) * scale)))
        img[:, x] = np.minimum(img[:, x], 150)
    for v in range(int(v0), int(v1) + 1):
        y = min(H - 1, max(0, round((v1 - v) * scale)))
        img[y, :] = np.minimum(img[y, :], 150)


def _outline_edges(topo, uv, finite: np.ndarray) -> np.ndarray:
    """(e, 2) UV index pairs of chart outlines: the seams and mesh boundaries
    (:func:`uvtool.seams.uv_charts`, on exactly welded UVs, so a layout stored
    per corner, as Blender exports, is outlined at its seams, not along every
    edge), on drawable faces."""
    from ..seams import uv_charts

    charts = uv_charts(topo, uv)
    outline = charts.seam_halfedges | (topo.edges.count[topo.edges.he_edge] == 1)
    outline &= np.repeat(finite, 3)
    he = np.flatnonzero(outline)
    f, j = he // 3, he % 3
    return np.stack([uv.FUV[f, j], uv.FUV[f, (j + 1) % 3]], axis=1)


@numba.njit(cache=True)
def _lines(img, P, edges, rgb):
    H, W = img.shape[0], img.shape[1]
    for k in range(edges.shape[0]):
        x0, y0 = P[edges[k, 0], 0] * W, (1.0 - P[edges[k, 0], 1]) * H
        x1, y1 = P[edges[k, 1], 0] * W, (1.0 - P[edges[k, 1], 1]) * H
        n = int(max(abs(x1 - x0), abs(y1 - y0))) + 1
        if n > 4 * (W + H):
            continue
        for s in range(n + 1):
            t = s / n
            x, y = int(x0 + t * (x1 - x0)), int(y0 + t * (y1 - y0))
            if 0 <= x < W and 0 <= y < H:
                img[y, x, 0], img[y, x, 1], img[y, x, 2] = rgb[0], rgb[1], rgb[2]


def _draw_edges(img, T, edges, rgb):
    if len(edges):
        _lines(img, np.ascontiguousarray(T, np.float64), np.ascontiguousarray(edges, np.int64), rgb)


def _figures(report: dict) -> dict:
    """The figures of the title, from ``uvtool analyze``'s report (``stretch_l2`` None, as
    there, when no face has area both in 3D and in UV)."""
    inj = report["injectivity"]
    l2 = report["distortion"]["stretch_l2"]
    return {"charts": report["charts"]["count"], "stretch_l2": None if l2 is None else round(l2, 4),
            "flipped_faces": inj["flipped_faces"], "overlapping_face_pairs": inj["overlapping_face_pairs"],
            "overlaps_complete": inj["overlaps_complete"], "utilization": round(report["texels"]["utilization"], 3)}


def _l2_text(figures: dict) -> str:
    """L2 as the title shows it: three decimals, or "none" when no face is measured."""
    return "none" if figures["stretch_l2"] is None else f"{figures['stretch_l2']:.3f}"


def _overlap_text(figures: dict) -> str:
    """The pair count as the title shows it: ``N+`` when it is a lower bound."""
    return f"{figures['overlapping_face_pairs']}{'' if figures['overlaps_complete'] else '+'}"


def _font(size: int):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1 has only the bitmap font
        return ImageFont.load_default()


def _decorate(picture, colour, legend, figures, ImageDraw):
    """The layout with a title line above and the legend on the right."""
    from PIL import Image as PILImage

    w, h = picture.size
    fs = max(12, min(24, w // 60))
    title = (f"{figures['charts']} charts   L2 {_l2_text(figures)}   flips {figures['flipped_faces']}   "
             f"overlaps {_overlap_text(figures)}   utilization {figures['utilization']:.2f}")
    side = max(8 * fs, 140)
    canvas = PILImage.new("RGB", (w + side, h + 2 * fs + 8), (255, 255, 255))
    canvas.paste(picture, (0, 2 * fs + 8))
    d = ImageDraw.Draw(canvas)
    d.text((6, 4), f"{colour}:  " + title, fill=(0, 0, 0), font=_font(fs))
    x0, y0 = w + fs, 2 * fs + 8 + fs
    if legend[0] == "bar":
        _, label, lo, hi, anchors, log = legend
        bar_h = max(h - 9 * fs - 3 * (fs + 2), 50)  # room below for the label and the outline keys
        ramp = _ramp(np.linspace(1.0, 0.0, bar_h), anchors)
        canvas.paste(PILImage.fromarray(np.repeat(ramp[:, None, :], fs, axis=1)), (x0, y0))
        for t in np.linspace(0.0, 1.0, 5):
            y = y0 + round((1.0 - t) * (bar_h - 1))
            d.line([(x0 + fs, y), (x0 + fs + 4, y)], fill=(0, 0, 0))
            value = lo * (hi / lo) ** t if log else lo + t * (hi - lo)
            d.text((x0 + fs + 6, y - fs // 2), f"{value:.3g}", fill=(0, 0, 0), font=_font(fs - 2))
        d.text((x0, y0 + bar_h + 4), _wrap(label, side // max(fs // 2, 1)), fill=(0, 0, 0), font=_font(fs - 4))
    else:
        y = y0
        for text, rgb in legend[1]:
            lines = _wrap(text, max((side - 2 * fs - 6) // max((fs - 2) // 2, 1), 8))
            stripes = [rgb] if isinstance(rgb[0], (int, np.integer)) else list(rgb)
            for k, c in enumerate(stripes):
                d.rectangle([x0 + k * fs // len(stripes), y, x0 + (k + 1) * fs // len(stripes), y + fs], fill=tuple(c))
            d.rectangle([x0, y, x0 + fs, y + fs], outline=(0, 0, 0))
            d.text((x0 + fs + 6, y), lines, fill=(0, 0, 0), font=_font(fs - 2))
            y += (lines.count("\n") + 1) * (fs + 2) + 4
    y = canvas.size[1] - 3 * (fs + 2)
    for k, (text, rgb) in enumerate([("flipped", _FLIPPED), ("overlapping", _OVERLAP), ("chart outline", _OUTLINE)]):
        d.line([(x0, y + k * (fs + 2) + fs // 2), (x0 + fs, y + k * (fs + 2) + fs // 2)], fill=rgb, width=2)
        d.text((x0 + fs + 6, y + k * (fs + 2)), text, fill=(0, 0, 0), font=_font(fs - 4))
    return canvas


def _wrap(text: str, width: int) -> str:
    words, lines, line = text.split(), [], ""
    for w in words:
        if line and len(line) + 1 + len(w) > width:
            lines.append(line)
            line = w
        else:
            line = f"{line} {w}".strip()
    return "\n".join(lines + [line])


def _svg(uv, finite, colours, frame, figures, colour, legend) -> str:
    """One polygon per face in a viewBox of the frame (v up), outlines included."""
    u0, v0, u1, v1 = frame
    S = 1000.0 / max(u1 - u0, v1 - v0)
    W, H = (u1 - u0) * S, (v1 - v0) * S
    P = np.column_stack([(uv.UV[:, 0] - u0) * S, (v1 - uv.UV[:, 1]) * S])
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 -40 {W:.1f} {H + 40:.1f}" '
           f'width="{W:.0f}" height="{H + 40:.0f}">',
           f'<rect x="0" y="0" width="{W:.1f}" height="{H:.1f}" fill="white" stroke="#999"/>',
           f'<text x="4" y="-14" font-family="sans-serif" font-size="16">{colour}: {figures["charts"]} charts, '
           f'L2 {_l2_text(figures)}, flips {figures["flipped_faces"]}, overlaps '
           f'{_overlap_text(figures)}, utilization {figures["utilization"]:.2f}</text>']
    for f in np.flatnonzero(finite):
        a, b, c = P[uv.FUV[f]]
        r, g, bl = (int(x) for x in colours[f])
        out.append(f'<polygon points="{a[0]:.2f},{a[1]:.2f} {b[0]:.2f},{b[1]:.2f} {c[0]:.2f},{c[1]:.2f}" '
                   f'fill="rgb({r},{g},{bl})" stroke="rgb({r},{g},{bl})" stroke-width="0.3"/>')
    out.append("</svg>")
    return "\n".join(out) + "\n"

