"""Time every projection method plus seam splitting on meshes of 10k, 100k and
1M faces (icospheres, displaced so maps fold somewhere); prints one JSON object.

Goal (issue 3): projection + split of a 1M-face mesh in under 1 s on 2 cores.
Usage: python benchmarks/bench_project.py [--repeat 3] [--sizes 10000,100000,1000000]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
import trimesh

from uvtool.projection import methods as proj
from uvtool.seams import split_vertices


def sphere_with_faces(target: int):
    """The first ``target`` faces of a bumpy icosphere fine enough to have them."""
    k = int(np.ceil(np.log(target / 20) / np.log(4)))
    s = trimesh.creation.icosphere(subdivisions=k)
    V = np.asarray(s.vertices) * (1 + 0.1 * np.sin(5 * np.asarray(s.vertices)[:, :1]))
    return V, np.asarray(s.faces, dtype=np.int64)[:target]


CALLS = {
    "planar": lambda V, F: proj.planar(V, F, axis="auto"),
    "projective": lambda V, F: proj.projective(V, F, eye=(0, 0, 4), target=(0, 0, 0)),
    "spherical": lambda V, F: proj.spherical(V, F),
    "cylindrical": lambda V, F: proj.cylindrical(V, F, axis="z"),
    "cubemap": lambda V, F: proj.cubemap(V, F, inset=2 / 1024),
    "box": lambda V, F: proj.box(V, F),
}


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sizes", default="10000,100000,1000000")
    args = ap.parse_args()
    rows = []
    for size in map(int, args.sizes.split(",")):
        V, F = sphere_with_faces(size)
        for name, call in CALLS.items():
            times = []
            for _ in range(args.repeat):
                t = time.perf_counter()
                p = call(V, F)
                split_vertices(F, p.uv.FUV)  # what a glTF writer does with the result
                times.append(time.perf_counter() - t)
            rows.append({"method": name, "faces": int(len(F)), "seconds_median": round(float(np.median(times)), 4),
                         "uv_entries": int(len(p.uv.UV))})
    json.dump({"benchmark": "project", "goal": "1M faces projection + split < 1 s", "results": rows}, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
