"""Where `unwrap auto` spends its time and memory: seconds and peak resident memory of
every stage (the progress stages: growing, parametrising, merging, packing, checking),
for the calling process and, separately, its forked chart workers; prints one JSON object.

Memory is sampled every 20 ms from /proc (Linux only): ``main_peak_mb`` is this process's
largest resident set during the stage, ``worker_peak_mb`` the largest of any child's
(forked workers share the parent's pages until they write them, so the two do not add
up). The stage before the first progress report (reading aside: the input's topology,
normalising, the duplicate-face test) is ``set-up``. One warm-up unwrap of a small
sphere first, so numba's first loads are not counted. What it is for: finding the stage
that sets the peak (issue 11 asks for under 2 GB at 5M faces) and the ones whose time
grows faster than the mesh (run it at two sizes).

Usage: python benchmarks/bench_unwrap_stages.py [--subdivisions 8] [--noisy] [MESH ...]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_scale import sphere  # noqa: E402

PAGE_MB = os.sysconf("SC_PAGE_SIZE") / 2**20


def _rss_mb(pid: str = "self") -> float:
    try:
        with open(f"/proc/{pid}/statm") as f:
            return int(f.read().split()[1]) * PAGE_MB
    except OSError:  # the process ended between listing and reading
        return 0.0


def _children_peak_mb() -> float:
    me, peak = os.getpid(), 0.0
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/stat") as f:
                parent = int(f.read().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        if parent == me:
            peak = max(peak, _rss_mb(pid))
    return peak


def stages(path: Path) -> dict:
    """The stage table of one in-process ``unwrap(mesh, "auto", measure=False)``."""
    import uvtool
    from uvtool.io import read_mesh

    mesh = read_mesh(str(path))
    current = ["set-up"]
    rows: dict[str, dict] = {}
    stop = threading.Event()

    def sample() -> None:
        while not stop.is_set():
            row = rows.setdefault(current[0], {"main_peak_mb": 0.0, "worker_peak_mb": 0.0})
            row["main_peak_mb"] = max(row["main_peak_mb"], _rss_mb())
            row["worker_peak_mb"] = max(row["worker_peak_mb"], _children_peak_mb())
            stop.wait(0.02)

    marks = [("set-up", time.perf_counter())]

    def progress(stage: str, done, total) -> None:
        if stage != marks[-1][0] and not stage.startswith("unwrapping"):
            marks.append((stage, time.perf_counter()))
            current[0] = stage

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    result = uvtool.unwrap(mesh, "auto", measure=False, progress=progress)
    end = time.perf_counter()
    stop.set()
    sampler.join()
    marks.append(("end", end))
    table = []
    for (stage, t0), (_, t1) in zip(marks[:-1], marks[1:]):
        row = rows.get(stage, {"main_peak_mb": _rss_mb(), "worker_peak_mb": 0.0})
        table.append({"stage": stage, "seconds": round(t1 - t0, 3), "main_peak_mb": round(row["main_peak_mb"], 1),
                      "worker_peak_mb": round(row["worker_peak_mb"], 1)})
    return {"mesh": path.stem, "faces": int(len(mesh.F)), "seconds": round(end - marks[0][1], 3),
            "peak_mb": max(r["main_peak_mb"] for r in table), "charts": int(result.info.get("charts", 0)),
            "stages": table}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("meshes", nargs="*", type=Path)
    ap.add_argument("--subdivisions", type=int, action="append", help="an icosphere of this many subdivisions")
    ap.add_argument("--noisy", action="store_true", help="the icospheres with bench_scale's radial noise")
    args = ap.parse_args()
    if not sys.platform.startswith("linux"):
        sys.exit("bench_unwrap_stages reads /proc: Linux only")
    import trimesh
    import uvtool

    s = trimesh.creation.icosphere(2)
    uvtool.unwrap(uvtool.Mesh(np.asarray(s.vertices), np.asarray(s.faces, dtype=np.int64)), "auto", measure=False)
    work = Path(tempfile.mkdtemp(prefix="uvtool-bench-stages-"))
    meshes = list(args.meshes) + [sphere(k, args.noisy, work) for k in (args.subdivisions or [])]
    if not meshes:
        meshes = [sphere(8, args.noisy, work)]
    print(json.dumps({"benchmark": "unwrap_stages", "cpus": len(os.sched_getaffinity(0)),
                      "rows": [stages(p) for p in meshes]}, indent=2))


if __name__ == "__main__":
    main()
