"""Time a 2048^2 bake (noise, a transfer of a 2048^2 image, or a tangent-space normal map
of a noise bump) on a 100k-face mesh, mip chain, PNG encode and GLB write (with TANGENTs
for the normal map) included; prints one JSON object. Goals (issue 6): noise and transfer
each under 5 s on this 2-core machine.

The mesh: the first 100k faces of an icosphere, unwrapped once by `auto` (not timed).
For transfer the source is the mesh's own layout with a 2048^2 noise image.
Usage: python benchmarks/bench_bake.py [--repeat 3] [--size 2048] [--samples 1] [--source noise|transfer|normal:noise]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time

import numpy as np
import trimesh

from uvtool import Material, Mesh, Sampler
from uvtool.io import write_mesh
from uvtool.mesh import LINEAR_MIPMAP_LINEAR
from uvtool.texture.baker import bake_image as bake
from uvtool.unwrapping import unwrap


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--size", type=int, default=2048)
    ap.add_argument("--samples", type=int, default=1)
    ap.add_argument("--source", choices=["noise", "transfer", "normal:noise"], default="noise")
    args = ap.parse_args()
    s = trimesh.creation.icosphere(subdivisions=7)
    F = np.asarray(s.faces, dtype=np.int64)[:100_000]
    used = np.unique(F)
    remap = np.full(len(s.vertices), -1)
    remap[used] = np.arange(len(used))
    V, F = np.asarray(s.vertices)[used], remap[F]
    uv = unwrap(Mesh(V, F), "auto").uv
    mesh = Mesh(V, F, (uv,))
    image = None
    if args.source == "transfer":
        image = bake(mesh, "noise", size=args.size).png()
    bake(mesh, args.source, size=64, image=image)  # load compiled code outside the timing
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeat):
            t = time.perf_counter()
            r = bake(mesh, args.source, size=args.size, samples=args.samples, padding=4, image=image)
            t_bake = time.perf_counter() - t
            sampler = Sampler(min_filter=LINEAR_MIPMAP_LINEAR)
            if r.kind == "normal":
                N, FN = r.normals
                out = mesh.replace(N=N, FN=FN, materials=(Material(normal_texture=r.png(), sampler=sampler),))
            else:
                out = mesh.replace(materials=(Material(texture=r.png(), sampler=sampler),))
            write_mesh(out, f"{tmp}/b.glb")
            rows.append((time.perf_counter() - t, t_bake))
    total, bake_only = np.median(np.array(rows), axis=0)
    json.dump({"benchmark": "bake", "source": args.source, "faces": int(len(F)), "size": args.size, "samples": args.samples,
               "seconds_total_median": round(float(total), 3), "seconds_bake_median": round(float(bake_only), 3),
               "goal": "2048^2, mips and GLB included, < 5 s"}, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
