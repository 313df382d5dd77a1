"""uvtool's `auto` unwrap against xatlas and Blender, side by side; prints one JSON table.

Peers, each timed on its UV operations only (median of --repeat), each in its
own process so a crash costs one row:
  uvtool-auto          uvtool.unwrap(mesh, "auto", measure=False), resolution 1024, padding 2
                       (any uvtool-METHOD with --peers, e.g. uvtool-lscm,uvtool-slim,uvtool-xatlas;
                       uvtool-auto-merge2 is auto with --merge-effort 2)
  xatlas-default       xatlas.Atlas().generate() with default options (in-process xatlas, no normalisation)
  xatlas-1024-pad2     the same with PackOptions(resolution=1024, padding=2)
  blender-smart-pack   bpy: Smart UV Project (66 deg) + Pack Islands, when a Python with `bpy`
                       is found (--bpy-python, $UVTOOL_BPY_PYTHON, or ~/.cache/uvtool-bench/bpy-venv)
Every result is measured by `uvtool.metrics.analyze` at 1024 texels: charts, L2 and
L-infinity stretch, conformal mean, area distortion, flips, overlapping pairs,
zero-area UV faces, utilization, seam length (over sqrt(area / pi)).

Meshes: ten from ../shared/corpus and four generated ones (benchmarks/shapes.py: a torus knot,
a noisy icosphere, a 5000:1 strip, a 1000:1 tube).

Usage: python benchmarks/bench_unwrap.py [--repeat 3] [--meshes spot_triangulated.obj,torus_knot]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
CORPUS = HERE.parents[1] / "shared" / "corpus"
MESHES = ["spot_triangulated.obj", "bunny.off", "fandisk.obj", "armadillo.obj", "face.obj", "boot.obj",
          "mountain.obj", "stanford-bunny.obj", "kitten.obj", "skull.obj",
          "torus_knot", "noisy_icosphere", "strip_5000", "tube_1000"]  # the last four: benchmarks/shapes.py
DEFAULT_BPY = Path.home() / ".cache" / "uvtool-bench" / "bpy-venv" / "bin" / "python"


def run_peer(peer: str, mesh_npz: str, out_npz: str, repeat: int) -> None:
    """Inside a worker process: unwrap, save per-corner UVs (3m, 2) and the median seconds."""
    data = np.load(mesh_npz)
    V, F = data["V"], data["F"]
    times = []
    if peer.startswith("uvtool-"):
        from uvtool import Mesh
        from uvtool.unwrapping import UnwrapOptions, unwrap

        method, _, effort = peer.removeprefix("uvtool-").partition("-merge")  # uvtool-auto-merge2: --merge-effort 2
        options = UnwrapOptions(resolution=1024, padding=2, **({"merge_effort": float(effort)} if effort else {}))
        mesh = Mesh(V, F)
        import trimesh

        ico = trimesh.creation.icosphere(subdivisions=2)  # several charts: loads every compiled kernel
        unwrap(Mesh(np.asarray(ico.vertices), np.asarray(ico.faces)), method, options)  # outside the timing
        for _ in range(repeat):
            t = time.perf_counter()
            res = unwrap(mesh, method, options, measure=False)
            uv = res.uv
            times.append(time.perf_counter() - t)
        corners = uv.UV[uv.FUV].reshape(-1, 2)
    else:
        import xatlas

        for _ in range(repeat):
            t = time.perf_counter()
            atlas = xatlas.Atlas()
            atlas.add_mesh(V.astype(np.float32), F.astype(np.uint32))
            po = xatlas.PackOptions()
            if peer == "xatlas-1024-pad2":
                po.resolution, po.padding = 1024, 2
            atlas.generate(pack_options=po)
            vmap, idx, uvs = atlas[0]
            times.append(time.perf_counter() - t)
        size = max(atlas.width, atlas.height)
        uvs = uvs * [atlas.width / size, atlas.height / size]  # undo the binding's per-axis division
        corners = uvs[idx].reshape(-1, 2)
    np.savez(out_npz, UV=corners, seconds=float(np.median(times)))


def measure(V, F, corners) -> dict:
    from uvtool import Mesh, UVSet
    from uvtool.metrics import analyze

    FUV = np.arange(3 * len(F)).reshape(-1, 3)
    r = analyze(Mesh(V, F, (UVSet(corners, FUV),)), resolution=1024).report
    d, i = r["distortion"], r["injectivity"]
    return {
        "charts": r["charts"]["count"],
        "stretch_l2": d["stretch_l2"],
        "stretch_linf": d["stretch_linf"],
        "conformal_mean": d["conformal"]["mean"],
        "area_log_mean_abs": d["area"]["log_mean_abs"],
        "flipped_faces": i["flipped_faces"],
        "overlapping_face_pairs": i["overlapping_face_pairs"],
        "zero_area_uv_faces": i["zero_area_uv_faces"],
        "utilization": r["texels"]["utilization"],
        "seam_length_normalized": r["seams"]["length_normalized"],
        "inside_unit_square": r["uv_bounds"]["inside_unit_square"],
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--meshes", default=",".join(MESHES))
    ap.add_argument("--bpy-python", default=os.environ.get("UVTOOL_BPY_PYTHON", str(DEFAULT_BPY)))
    ap.add_argument("--timeout", type=float, default=900)
    ap.add_argument("--peers", help="comma-separated peers (default: uvtool-auto, the two xatlas ones, Blender); "
                                    "uvtool-METHOD runs any uvtool method, e.g. uvtool-lscm,uvtool-slim")
    ap.add_argument("--peer", help=argparse.SUPPRESS)
    ap.add_argument("--io", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.peer:
        run_peer(args.peer, *args.io, args.repeat)
        return
    import warnings

    from shapes import GENERATED, generated
    from uvtool.io import read_mesh

    warnings.simplefilter("ignore")
    have_bpy = Path(args.bpy_python).exists()
    if args.peers:
        peers = args.peers.split(",")
    else:
        peers = ["uvtool-auto", "xatlas-default", "xatlas-1024-pad2"] + (["blender-smart-pack"] if have_bpy else [])
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.meshes.split(","):
            mesh = generated(name) if name in GENERATED else read_mesh(str(CORPUS / name))
            src = f"{tmp}/in.npz"
            np.savez(src, V=mesh.V, F=mesh.F)
            for peer in peers:
                dst = f"{tmp}/{peer}.npz"
                if peer == "blender-smart-pack":
                    cmd = [args.bpy_python, str(HERE / "blender_unwrap.py"), src, dst, "--repeat", str(args.repeat)]
                else:
                    cmd = [sys.executable, __file__, "--peer", peer, "--io", src, dst, "--repeat", str(args.repeat)]
                row = {"mesh": name, "faces": int(len(mesh.F)), "peer": peer}
                try:
                    done = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout)
                    if done.returncode != 0:
                        row["error"] = (done.stderr.strip().splitlines() or [f"exit code {done.returncode}"])[-1]
                    else:
                        out = np.load(dst)
                        row["seconds"] = round(float(out["seconds"]), 3)
                        row.update(measure(mesh.V, mesh.F, out["UV"]))
                except subprocess.TimeoutExpired:
                    row["error"] = f"timeout after {args.timeout:g} s"
                rows.append(row)
                print(json.dumps(row), file=sys.stderr)
    json.dump({"benchmark": "unwrap", "repeat": args.repeat, "blender": have_bpy, "results": rows}, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
