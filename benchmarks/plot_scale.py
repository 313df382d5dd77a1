"""A log-log plot (PNG) of seconds against faces from bench_scale.py's JSON.

The smooth icospheres: one line per command and peer (whole processes that succeeded; `unwrap auto (in-process)` and
Blender's UV operations alone beside them), dashed guides of constant time per
face, so a line parallel to them is a linear cost.

Usage: python benchmarks/plot_scale.py SCALE.json OUT.png
"""

from __future__ import annotations

import json
import math
import sys

from PIL import Image, ImageDraw, ImageFont

SERIES = [  # (label, row key, field, colour)
    ("convert", "convert", "seconds", "#888888"),
    ("project spherical", "project spherical", "seconds", "#4c72b0"),
    ("analyze", "analyze", "seconds", "#55a868"),
    ("bake normal:noise 2048 (4 samples)", "bake normal:noise 2048 samples 4", "seconds", "#da8bc3"),
    ("unwrap auto", "unwrap auto", "seconds", "#c44e52"),
    ("unwrap auto (in-process, first call)", "unwrap auto", "in_process_seconds", "#dd8452"),
    ("unwrap auto (in-process, warm)", "unwrap auto", "in_process_warm_seconds", "#e5ae38"),
    ("Blender Smart UV + Pack (UV ops)", "blender", "uv_seconds", "#8172b3"),
    ("xatlas", "xatlas", "seconds", "#937860"),
]
W, H, L, R, T, B = 760, 480, 70, 290, 30, 50


def main() -> None:
    rows = [r for r in json.load(open(sys.argv[1]))["rows"] if r["mesh"].startswith("ico") and "_noisy" not in r["mesh"]]
    points = {label: [(r["faces"], r[key][field]) for r in rows if isinstance(r.get(key), dict)
                      and r[key].get("exit", 0) == 0 and isinstance(r[key].get(field), (int, float))] for label, key, field, _ in SERIES}
    xs = [x for p in points.values() for x, _ in p]
    ys = [y for p in points.values() for _, y in p]
    x0, x1 = math.floor(math.log10(min(xs))), math.ceil(math.log10(max(xs)))
    y0, y1 = math.floor(math.log10(min(ys))), math.ceil(math.log10(max(ys)))

    def px(x):
        return L + (math.log10(x) - x0) / (x1 - x0) * (W - L - R)

    def py(y):
        return H - B - (math.log10(y) - y0) / (y1 - y0) * (H - T - B)

    img = Image.new("RGB", (W, H), "white")
    draw = ImageDraw.Draw(img)
    font = ImageFont.load_default(size=13)
    for e in range(x0, x1 + 1):
        draw.line([(px(10**e), T), (px(10**e), H - B)], fill="#e4e4e4")
        draw.text((px(10**e), H - B + 6), f"1e{e}", fill="black", font=font, anchor="mt")
    for e in range(y0, y1 + 1):
        draw.line([(L, py(10**e)), (W - R, py(10**e))], fill="#e4e4e4")
        draw.text((L - 6, py(10**e)), f"{10**e:g} s", fill="black", font=font, anchor="rm")
    for e in range(y0 - (x1 - x0), y1 + 1):  # dashed guides: seconds proportional to faces
        for k in range(0, 200, 2):
            t0, t1 = k / 200, (k + 1) / 200
            a = (x0 + t0 * (x1 - x0), e + t0 * (x1 - x0))
            b = (x0 + t1 * (x1 - x0), e + t1 * (x1 - x0))
            if y0 <= a[1] <= y1 and y0 <= b[1] <= y1:
                draw.line([(px(10 ** a[0]), py(10 ** a[1])), (px(10 ** b[0]), py(10 ** b[1]))], fill="#c8c8c8")
    for k, (label, _, _, colour) in enumerate(SERIES):
        p = points[label]
        if p:
            draw.line([(px(x), py(y)) for x, y in p], fill=colour, width=2)
            for x, y in p:
                draw.ellipse([px(x) - 3, py(y) - 3, px(x) + 3, py(y) + 3], fill=colour)
        ly = T + 10 + 20 * k
        draw.line([(W - R + 15, ly), (W - R + 35, ly)], fill=colour, width=2)
        draw.text((W - R + 40, ly), label + ("" if p else " (none)"), fill="black", font=font, anchor="lm")
    draw.rectangle([L, T, W - R, H - B], outline="#444444")
    draw.text(((L + W - R) / 2, H - 14), "faces (icospheres, smooth)", fill="black", font=font, anchor="mm")
    draw.text((W - R + 15, H - B), "dashed: constant time per face", fill="#888888", font=font, anchor="ls")
    img.save(sys.argv[2])


if __name__ == "__main__":
    main()
