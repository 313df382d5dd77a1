"""Blender's Smart UV Project + Pack Islands on one mesh, for bench_unwrap.py.

Runs inside a Python that has the `bpy` package (a separate venv: bpy pins its
own numpy). Usage: python blender_unwrap.py IN.npz OUT.npz [--repeat 3]
IN.npz holds V (n,3) and F (m,3); OUT.npz gets UV (3m, 2) per corner in face
order and the median seconds of the UV operations (unwrap + pack) only.
"""

import sys
import time

import bpy
import numpy as np


def main():
    src, dst = sys.argv[1], sys.argv[2]
    repeat = int(sys.argv[sys.argv.index("--repeat") + 1]) if "--repeat" in sys.argv else 3
    data = np.load(src)
    V, F = data["V"], data["F"]
    times = []
    for _ in range(repeat):
        bpy.ops.wm.read_factory_settings(use_empty=True)
        mesh = bpy.data.meshes.new("m")
        mesh.from_pydata(V.tolist(), [], F.tolist())
        mesh.update()
        obj = bpy.data.objects.new("m", mesh)
        bpy.context.scene.collection.objects.link(obj)
        bpy.context.view_layer.objects.active = obj
        obj.select_set(True)
        bpy.ops.object.mode_set(mode="EDIT")
        bpy.ops.mesh.select_all(action="SELECT")
        t = time.perf_counter()
        bpy.ops.uv.smart_project(angle_limit=np.radians(66.0), island_margin=0.002)
        bpy.ops.uv.pack_islands(margin=0.002, rotate=True)
        times.append(time.perf_counter() - t)
        bpy.ops.object.mode_set(mode="OBJECT")
    uv = np.zeros(len(mesh.loops) * 2)
    mesh.uv_layers.active.data.foreach_get("uv", uv)
    np.savez(dst, UV=uv.reshape(-1, 2), seconds=float(np.median(times)))


if __name__ == "__main__":
    main()
