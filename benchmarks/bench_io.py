"""Time reading, topology and writing of corpus meshes; prints one JSON object.

Usage: python benchmarks/bench_io.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import warnings
from pathlib import Path

from uvtool.metrics.info import mesh_info
from uvtool.io import read_mesh, write_mesh

CORPUS = Path(__file__).resolve().parents[2] / "shared" / "corpus"
MESHES = ["spot_triangulated.obj", "kitten.obj", "skull.obj", "counter.unitsmm.STL", "Duck.glb", "pizza.obj"]


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in MESHES:
            path = CORPUS / name
            if not path.exists():
                continue
            t_read, mesh = best(lambda: read_mesh(str(path)), args.repeat)
            t_info, _ = best(lambda: mesh_info(mesh), args.repeat)
            t_glb, _ = best(lambda: write_mesh(mesh, f"{tmp}/o.glb"), args.repeat)
            t_obj, _ = best(lambda: write_mesh(mesh, f"{tmp}/o.obj"), args.repeat)
            rows.append({"mesh": name, "faces": int(len(mesh.F)), "read_s": round(t_read, 4), "info_s": round(t_info, 4),
                         "write_glb_s": round(t_glb, 4), "write_obj_s": round(t_obj, 4)})
    json.dump({"benchmark": "io", "repeat": args.repeat, "results": rows}, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()
