"""Ambient-occlusion bake: time and rays per second, against Blender Cycles' AO bake.

Usage: python benchmarks/bench_ao.py [--mesh ../shared/corpus/kitten.obj] [--resolution 1024] [--rays 64]
                                     [--repeat 3] [--blender-python PY]

The mesh is unwrapped first (`uvtool unwrap auto`, not timed); then `bake
--source ao:RAYS` at RESOLUTION² (4 samples per texel, RAYS/4 rays each) is
timed in process, median of ``--repeat``. With ``--blender-python`` (a Python
with bpy), Cycles bakes AO on the CPU into the same layout with RAYS samples
and the same distance (the bounding-box diagonal), and the two textures are
compared over the texels both cover (mean absolute difference, correlation).
Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

BLENDER = r"""
import sys, time, bpy
glb, out, size, samples, distance = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5])
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=glb)
ob = next(o for o in bpy.context.scene.objects if o.type == "MESH")
bpy.context.view_layer.objects.active = ob
ob.select_set(True)
img = bpy.data.images.new("ao", size, size, float_buffer=True)
img.colorspace_settings.name = "Non-Color"  # store the values as they are (occlusion is linear data)
for mat in ob.data.materials:
    node = mat.node_tree.nodes.new("ShaderNodeTexImage")
    node.image = img
    mat.node_tree.nodes.active = node
scene = bpy.context.scene
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = samples
scene.world = bpy.data.worlds.new("w")
scene.world.light_settings.distance = distance
t = time.perf_counter()
bpy.ops.object.bake(type="AO", margin=4, use_clear=True)
seconds = time.perf_counter() - t
img.filepath_raw, img.file_format = out, "PNG"
img.save()
print(seconds)
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mesh", default=str(ROOT.parent / "shared" / "corpus" / "kitten.obj"))
    ap.add_argument("--resolution", type=int, default=1024)
    ap.add_argument("--rays", type=int, default=64)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--blender-python")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    import uvtool
    from uvtool.geometry import bbox_diagonal
    from uvtool.io import read_mesh, write_mesh

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        mesh = uvtool.unwrap(read_mesh(args.mesh), "auto", measure=False).mesh
        glb = tmp / "unwrapped.glb"
        write_mesh(mesh, str(glb))
        mesh = read_mesh(str(glb))
        times, result = [], None
        for _ in range(args.repeat):
            t = time.perf_counter()
            result = uvtool.bake(mesh, f"ao:{args.rays}", resolution=args.resolution)
            times.append(time.perf_counter() - t)
        ours = result.texture.image[..., 0].astype(np.float64) / 255.0
        covered = result.report["covered_texels"]
        seconds = statistics.median(times)
        out = {"mesh": Path(args.mesh).name, "faces": int(len(mesh.F)), "resolution": args.resolution,
               "rays_per_texel": result.report["ao"]["rays_per_texel"], "covered_texels": covered,
               "seconds": round(seconds, 2), "rays_per_second": round(covered * args.rays / seconds / 1e6, 2),
               "unit": "rays_per_second in millions"}
        if args.blender_python:
            png = tmp / "blender_ao.png"
            res = subprocess.run([args.blender_python, "-c", BLENDER, str(glb), str(png), str(args.resolution),
                                  str(args.rays), str(bbox_diagonal(mesh.V))], capture_output=True, text=True)
            if res.returncode != 0:
                out["blender"] = {"error": res.stderr.strip().splitlines()[-1:]}
            else:
                from PIL import Image

                theirs = np.asarray(Image.open(png).convert("L"), dtype=np.float64) / 255.0
                both = (result.texture.image[..., 0] > 0) & (theirs > 0)
                a, b = ours[both], theirs[both]
                out["blender"] = {"seconds": round(float(res.stdout.strip().splitlines()[-1]), 2),
                                  "mean_abs_difference": round(float(np.abs(a - b).mean()), 4),
                                  "correlation": round(float(np.corrcoef(a, b)[0, 1]), 4),
                                  "mean_ours": round(float(a.mean()), 4), "mean_blender": round(float(b.mean()), 4)}
                out["ratio_blender_over_ours"] = round(out["blender"]["seconds"] / seconds, 2)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
