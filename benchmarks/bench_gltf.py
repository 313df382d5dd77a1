"""glTF layer at scale, and our document editing against pygltflib; prints one JSON object.

Usage: python benchmarks/bench_gltf.py [--subdivisions 8] [--repeat 3] [--pygltflib-python PY]

A UV sphere's worth of faces (an icosphere, 1,310,720 faces at 8 subdivisions,
with spherical UVs, so its seam vertices are split) is written as GLB, then
timed in this process (median of ``--repeat``):

* ``read``: ``read_mesh`` (the flattened mesh and the kept document);
* ``write_unchanged``: writing it back (the lossless editor, nothing to split);
* ``write_new_uvs``: writing it with new UVs that need vertex splits (every
  attribute gathered through the split);
* ``write_flattened``: the same mesh through the builder that makes a new document.

With ``--pygltflib-python`` (a Python that has pygltflib), the same GLB is
loaded and saved by pygltflib (load_binary + save_binary: no edit at all),
and the feature scene of tests/gltf_scene.py is round-tripped through it and
compared with tests/gltf_scene.structure.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

PYGLTFLIB = """
import sys, time
from pygltflib import GLTF2
src, out, repeat = sys.argv[1], sys.argv[2], int(sys.argv[3])
times = []
for _ in range(repeat):
    t = time.perf_counter()
    g = GLTF2().load_binary(src)
    g.save_binary(out)
    times.append(time.perf_counter() - t)
print(sorted(times)[len(times) // 2])
"""


def median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return round(statistics.median(times), 3)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--subdivisions", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--pygltflib-python")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    import trimesh

    import uvtool
    from uvtool import Mesh
    from uvtool.io import read_mesh, write_mesh

    out: dict = {"subdivisions": args.subdivisions, "repeat": args.repeat}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        s = trimesh.creation.icosphere(subdivisions=args.subdivisions)
        base = Mesh(np.asarray(s.vertices), np.asarray(s.faces, dtype=np.int64), name="ico")
        src = tmp / "ico.glb"
        write_mesh(uvtool.project(base, "spherical").mesh, str(src))
        out["faces"] = int(len(base.F))
        out["glb_bytes"] = src.stat().st_size
        mesh = read_mesh(str(src))
        out["read_seconds"] = median_time(lambda: read_mesh(str(src)), args.repeat)
        out["write_unchanged_seconds"] = median_time(lambda: write_mesh(mesh, str(tmp / "a.glb")), args.repeat)
        cyl = uvtool.project(mesh, "cylindrical").mesh
        out["write_new_uvs_seconds"] = median_time(lambda: write_mesh(cyl, str(tmp / "b.glb")), args.repeat)
        flat = cyl.replace(document=None)
        out["write_flattened_seconds"] = median_time(lambda: write_mesh(flat, str(tmp / "c.glb")), args.repeat)
        out["unchanged_bytes_ratio"] = round((tmp / "a.glb").stat().st_size / src.stat().st_size, 4)
        if args.pygltflib_python:
            res = subprocess.run([args.pygltflib_python, "-c", PYGLTFLIB, str(src), str(tmp / "p.glb"),
                                  str(args.repeat)], capture_output=True, text=True, check=True)
            out["pygltflib_load_save_seconds"] = round(float(res.stdout.strip().splitlines()[-1]), 3)
            out["pygltflib_feature_scene"] = _pygltflib_scene(args.pygltflib_python, tmp)
    print(json.dumps(out, indent=1))


def _pygltflib_scene(python: str, tmp: Path) -> dict:
    """What a pygltflib round trip (no edit) keeps of the feature scene."""
    from gltf_scene import rich_scene, structure
    from test_gltf_lossless import differences, stored_once

    src, back = tmp / "scene.glb", tmp / "scene_pygltflib.glb"
    src.write_bytes(rich_scene(unknown_extension=True))
    subprocess.run([python, "-c", PYGLTFLIB, str(src), str(back), "1"], check=True, capture_output=True)
    try:
        diff = differences(stored_once(structure(str(src))), stored_once(structure(str(back))))
    except Exception as exc:  # a file our reader cannot read back is itself the finding
        return {"readable": False, "error": f"{type(exc).__name__}: {exc}"}
    return {"readable": True, "differences": diff}


if __name__ == "__main__":
    main()
