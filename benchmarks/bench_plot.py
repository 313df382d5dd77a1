"""Layout pictures: seconds per `uvtool plot` of million-face layouts, in process and as a whole process.

Usage: python benchmarks/bench_plot.py [--repeat 5] [--size 1024] [--color charts]

Meshes: a torus of 1024 x 512 quads (1,048,576 faces) with its own (u, v)
parameterisation (one chart cut open along two circles), and an icosphere
subdivided 8 times (1,310,720 faces) with `project spherical`'s layout. Each is
plotted in process (`uvtool.pictures.plot_layout`, after one warm-up call that
loads the numba kernels; median of --repeat) and once as a whole `uvtool plot`
process (start-up, reading, the analysis behind the title line, drawing and the
PNG). The analysis is part of every timing: the title line shows its figures.
Goal (#12): a 1M-face plot under 3 s. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

UVTOOL = [sys.executable, "-c", "import sys; from uvtool.cli.main import main; sys.argv[0] = 'uvtool'; main()"]


def torus(nu: int, nv: int):
    """A torus of nu x nv quads (2 nu nv faces): positions welded round both
    circles, UVs cut open along them (a (nu + 1) x (nv + 1) grid in [0,1]^2)."""
    from uvtool import Mesh, UVSet

    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a, b = 2 * np.pi * i.ravel() / nu, 2 * np.pi * j.ravel() / nv
    V = np.column_stack([(2 + np.cos(b)) * np.cos(a), (2 + np.cos(b)) * np.sin(a), np.sin(b)])
    iu, ju = np.meshgrid(np.arange(nu + 1), np.arange(nv + 1), indexing="ij")
    UV = np.column_stack([iu.ravel() / nu, ju.ravel() / nv])
    q0, q1 = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    q0, q1 = q0.ravel(), q1.ravel()

    def vid(x, y):
        return (x % nu) * nv + (y % nv)

    def tid(x, y):
        return x * (nv + 1) + y

    F = np.concatenate([np.stack([vid(q0, q1), vid(q0 + 1, q1), vid(q0 + 1, q1 + 1)], 1),
                        np.stack([vid(q0, q1), vid(q0 + 1, q1 + 1), vid(q0, q1 + 1)], 1)])
    FUV = np.concatenate([np.stack([tid(q0, q1), tid(q0 + 1, q1), tid(q0 + 1, q1 + 1)], 1),
                          np.stack([tid(q0, q1), tid(q0 + 1, q1 + 1), tid(q0, q1 + 1)], 1)])
    return Mesh(V, F, uv_sets=(UVSet(UV, FUV),), name="torus")


def sphere(subdivisions: int):
    import trimesh

    from uvtool import Mesh, project

    s = trimesh.creation.icosphere(subdivisions=subdivisions)
    mesh = Mesh(np.asarray(s.vertices), np.asarray(s.faces, dtype=np.int64), name=f"ico{subdivisions}")
    return project(mesh, "spherical").mesh


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--color", default="charts")
    args = ap.parse_args()

    from uvtool.io import write_mesh
    from uvtool.pictures import plot_layout

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for mesh in (torus(1024, 512), sphere(8)):
            path = os.path.join(tmp, f"{mesh.name}.glb")
            write_mesh(mesh, path)
            plot_layout(mesh, args.color, size=args.size)  # warm-up: numba kernels from the disk cache
            times = []
            for _ in range(args.repeat):
                t = time.perf_counter()
                layout = plot_layout(mesh, args.color, size=args.size)
                times.append(time.perf_counter() - t)
            t = time.perf_counter()
            proc = subprocess.run([*UVTOOL, "plot", path, "-o", os.path.join(tmp, "p.png"), "--color", args.color,
                                   "--size", str(args.size)], capture_output=True)
            whole = time.perf_counter() - t
            rows.append({"mesh": mesh.name, "faces": int(len(mesh.F)), "figures": layout.figures,
                         "in_process_seconds_median": round(statistics.median(times), 3),
                         "in_process_seconds": [round(x, 3) for x in times],
                         "process_seconds": round(whole, 3), "process_exit": proc.returncode})
    print(json.dumps({"benchmark": "plot", "cpus": os.cpu_count(), "size": args.size, "color": args.color,
                      "goal": "a 1M-face plot under 3 s (issue 12)", "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
