"""Import a glTF into Blender (the ``bpy`` package) and play its animation.

Run with a Python that has ``bpy`` (benchmarks use ~/.cache/uvtool-bench/bpy-venv):

    python tests/blender_check.py IN.glb [--frames 1,25] [--render OUT.png]

Prints JSON: the objects Blender made (type, parent, vertex count, UV layers,
material slots with their image textures), the actions, and per frame the
world location of every object and the evaluated (skinned, morphed) mesh
bounds. ``--render`` draws the frames side by side with Cycles on the CPU.
"""

from __future__ import annotations

import argparse
import json
import sys

import bpy
from mathutils import Vector


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("path")
    ap.add_argument("--frames", default="1,25")
    ap.add_argument("--render")
    args = ap.parse_args(sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else sys.argv[1:])
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=args.path)
    scene = bpy.context.scene
    objects = {}
    for ob in scene.objects:
        info = {"type": ob.type, "parent": ob.parent.name if ob.parent else None}
        if ob.type == "MESH":
            me = ob.data
            info.update(vertices=len(me.vertices), uv_layers=[uv.name for uv in me.uv_layers],
                        shape_keys=len(me.shape_keys.key_blocks) if me.shape_keys else 0,
                        vertex_groups=len(ob.vertex_groups),
                        materials=[_material(slot.material) for slot in ob.material_slots])
        objects[ob.name] = info
    frames = []
    for f in (int(x) for x in args.frames.split(",")):
        scene.frame_set(f)
        deps = bpy.context.evaluated_depsgraph_get()
        state = {"frame": f, "locations": {}, "bounds": {}}
        for ob in scene.objects:
            state["locations"][ob.name] = [round(x, 5) for x in ob.matrix_world.translation]
            if ob.type == "MESH":
                ev = ob.evaluated_get(deps)
                me = ev.to_mesh()
                pts = [ev.matrix_world @ v.co for v in me.vertices]
                lo = Vector((min(p[i] for p in pts) for i in range(3)))
                hi = Vector((max(p[i] for p in pts) for i in range(3)))
                state["bounds"][ob.name] = [[round(x, 4) for x in lo], [round(x, 4) for x in hi]]
                ev.to_mesh_clear()
        frames.append(state)
    out = {"objects": objects, "actions": sorted(a.name for a in bpy.data.actions), "frames": frames}
    if args.render:
        out["render"] = _render(scene, [fr["frame"] for fr in frames], args.render)
    print(json.dumps(out))


def _material(mat) -> dict:
    if mat is None:
        return {}
    images = sorted({n.image.name for n in mat.node_tree.nodes if n.type == "TEX_IMAGE" and n.image} if mat.use_nodes
                    else [])
    return {"name": mat.name, "images": images, "slots": _slots(mat) if mat.use_nodes else {}}


def _slots(mat) -> dict:
    """Which image (and channel) feeds each shading input: the Principled BSDF's
    Base Color, Metallic, Roughness, Normal, Emission Color, and the glTF
    output group's Occlusion, traced back through Separate Color / Normal Map nodes."""
    def source(socket, channel=None):
        if not socket.is_linked:
            return None
        link = socket.links[0]
        node = link.from_node
        if node.type == "TEX_IMAGE":
            return [node.image.name if node.image else None, channel or "RGB"]
        if node.type in ("SEPARATE_COLOR", "SEPRGB"):
            name = link.from_socket.name  # Red / Green / Blue
            return source(node.inputs[0], name[0])
        for inp in node.inputs:  # Normal Map, Mix, ...: follow the colour input
            if inp.is_linked and inp.type in ("RGBA", "VECTOR"):
                return source(inp, channel)
        return None

    out = {}
    for node in mat.node_tree.nodes:
        if node.type == "BSDF_PRINCIPLED":
            for name in ("Base Color", "Metallic", "Roughness", "Normal", "Emission Color"):
                if name in node.inputs and (src := source(node.inputs[name])) is not None:
                    out[name] = src
        elif node.type == "GROUP" and "Occlusion" in node.inputs:
            if (src := source(node.inputs["Occlusion"])) is not None:
                out["Occlusion"] = src
    return out


def _render(scene, frames: list[int], path: str) -> str:
    """Cycles (CPU, few samples) renders of ``frames`` from a camera looking at the scene's bounds."""
    import numpy as np

    pts = [ob.matrix_world @ Vector(c) for ob in scene.objects if ob.type == "MESH" for c in ob.bound_box]
    lo = Vector((min(p[i] for p in pts) for i in range(3)))
    hi = Vector((max(p[i] for p in pts) for i in range(3)))
    centre, radius = (lo + hi) / 2, max((hi - lo).length / 2, 1e-6)
    cam_data = bpy.data.cameras.new("check_cam")
    cam = bpy.data.objects.new("check_cam", cam_data)
    scene.collection.objects.link(cam)
    cam.location = centre + Vector((1.0, -1.3, 0.8)).normalized() * radius * 3.2
    cam.rotation_euler = (centre - cam.location).to_track_quat("-Z", "Y").to_euler()
    scene.camera = cam
    sun = bpy.data.objects.new("check_sun", bpy.data.lights.new("check_sun", "SUN"))
    sun.data.energy = 3.0
    sun.rotation_euler = (0.6, 0.2, 0.8)
    scene.collection.objects.link(sun)
    world = bpy.data.worlds.new("check_world")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs[0].default_value = (0.35, 0.35, 0.35, 1.0)
    scene.world = world
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 8
    scene.render.resolution_x, scene.render.resolution_y = 320, 240
    scene.render.image_settings.file_format = "PNG"
    tiles = []
    for f in frames:
        scene.frame_set(f)
        scene.render.filepath = path + f".frame{f}.png"
        bpy.ops.render.render(write_still=True)
        img = bpy.data.images.load(scene.render.filepath)
        tiles.append(np.array(img.pixels[:]).reshape(img.size[1], img.size[0], 4)[::-1])
    sheet = np.concatenate(tiles, axis=1)
    out = bpy.data.images.new("sheet", sheet.shape[1], sheet.shape[0], alpha=True)
    out.pixels = sheet[::-1].ravel()
    out.filepath_raw, out.file_format = path, "PNG"
    out.save()
    return path


if __name__ == "__main__":
    main()
