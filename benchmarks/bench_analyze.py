"""Time and peak memory of the full `analyze` report (overlaps and utilization at
1024 included) on meshes of 10k, 100k and 1M faces; prints one JSON object.

Each size runs in its own process so peak memory (max RSS) is that size's own.
Meshes: the first N faces of a bumpy icosphere with its cube map (six charts,
overhanging cells) - a layout with seams, many charts' borders and some overlaps.
Goal (issue 4): 1M faces in under 3 s and under 2 GB; time no faster-growing than m log m.
Usage: python benchmarks/bench_analyze.py [--repeat 3] [--sizes 10000,100000,1000000]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time


def one(size: int, repeat: int) -> dict:
    import numpy as np
    import trimesh

    from uvtool import Mesh
    from uvtool.projection import methods as proj
    from uvtool.metrics import analyze

    k = int(np.ceil(np.log(size / 20) / np.log(4)))
    s = trimesh.creation.icosphere(subdivisions=k)
    V = np.asarray(s.vertices) * (1 + 0.1 * np.sin(5 * np.asarray(s.vertices)[:, :1]))
    F = np.asarray(s.faces, dtype=np.int64)[:size]
    mesh = Mesh(V, F, (proj.cubemap(V, F, inset=2 / 1024).uv,))
    tri = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    analyze(Mesh(tri, [[0, 1, 2]], (proj.planar(tri, np.array([[0, 1, 2]])).uv,)), resolution=8)  # load numba code
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        r = analyze(mesh, resolution=1024).report
        times.append(time.perf_counter() - t)
    return {
        "faces": int(len(F)),
        "seconds_median": round(float(np.median(times)), 3),
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        "rss_before_mb": round(rss0 / 1024, 1),
        "overlapping_face_pairs": r["injectivity"]["overlapping_face_pairs"],
        "utilization": round(r["texels"]["utilization"], 4),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sizes", default="10000,100000,1000000")
    ap.add_argument("--one", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        print(json.dumps(one(args.one, args.repeat)))
        return
    rows = []
    for size in map(int, args.sizes.split(",")):
        out = subprocess.run([sys.executable, __file__, "--one", str(size), "--repeat", str(args.repeat)],
                             capture_output=True, text=True, check=True)
        rows.append(json.loads(out.stdout))
    json.dump({"benchmark": "analyze", "goal": "1M faces < 3 s, < 2 GB", "results": rows}, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
