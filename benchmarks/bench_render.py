"""Software renderer: seconds per 1024² picture of a ~100k-face textured mesh, per filter.

Usage: python benchmarks/bench_render.py [--mesh ../shared/corpus/kitten.obj] [--size 1024x1024]
                                         [--texture 2048] [--repeat 3] [--supersample 1]

The mesh is unwrapped (`unwrap auto`, not timed) and given a UV-grid texture of
TEXTURE² texels; then `render` (in process, after one warm-up call that loads
the numba kernels) is timed per filter, median of ``--repeat``, plus one whole
`uvtool render` process with trilinear filtering. Goals (#12): trilinear under
2 s, anisotropic:8 under 4 s. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mesh", default=str(ROOT.parent / "shared/corpus/kitten.obj"))
    ap.add_argument("--size", default="1024x1024")
    ap.add_argument("--texture", type=int, default=2048)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--supersample", type=int, default=1)
    args = ap.parse_args()

    import dataclasses

    from uvtool import unwrap
    from uvtool.io import read_mesh, write_mesh
    from uvtool.io.images import encode_png, image_from_bytes
    from uvtool.mesh import Material
    from uvtool.pictures.camera import fit_camera
    from uvtool.pictures.render import render, uvgrid_image

    mesh = unwrap(read_mesh(args.mesh), "auto").mesh
    image = image_from_bytes(encode_png(uvgrid_image(args.texture, 16)), name="grid")
    materials = [dataclasses.replace(m, texture=image) for m in mesh.materials] or [Material(texture=image)]
    mesh = mesh.replace(materials=tuple(materials))
    w, h = (int(x) for x in args.size.split("x"))
    cam = fit_camera(mesh.V, "iso", w, h)
    render(mesh, cam, supersample=args.supersample)  # warm-up: numba kernels from the disk cache
    rows = {}
    for name, probes in (("nearest", 1), ("bilinear", 1), ("trilinear", 1), ("anisotropic", 8), ("anisotropic", 16)):
        times = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            r = render(mesh, cam, filter=name, probes=probes, supersample=args.supersample)
            times.append(time.perf_counter() - t)
        key = name + (f":{probes}" if name == "anisotropic" else "")
        rows[key] = {"seconds": round(statistics.median(times), 3), "coverage": r.figures["coverage"]}
    with tempfile.TemporaryDirectory() as tmp:
        glb = Path(tmp) / "mesh.glb"
        write_mesh(mesh, glb)
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "uvtool", "render", str(glb), "-o", str(Path(tmp) / "r.png"),
                        "--size", args.size, "--supersample", str(args.supersample)], check=True)
        process = time.perf_counter() - t
    print(json.dumps({"benchmark": "render", "mesh": Path(args.mesh).name, "faces": int(len(mesh.F)),
                      "size": args.size, "supersample": args.supersample, "texture": args.texture,
                      "in_process": rows, "process_seconds_trilinear": round(process, 3),
                      "goals": {"trilinear": 2.0, "anisotropic:8": 4.0}}, indent=2))


if __name__ == "__main__":
    main()
