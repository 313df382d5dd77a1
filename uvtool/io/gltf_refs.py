"""Index references inside a glTF document: what refers to what, dropping what
nothing uses, renumbering, and packing every buffer view into one buffer.

The lossless writer (:mod:`uvtool.io.gltf_edit`) renumbers only accessors,
buffer views, buffers, images, textures and samplers; nodes, meshes,
materials, skins, cameras and animations keep their indices (JSON pointers of
KHR_animation_pointer and KHR_materials_variants mappings name them). A
document with an extension this module does not know may hold indices it
cannot see, so then nothing is dropped or renumbered (only appended).
"""

from __future__ import annotations

from typing import Iterator

__all__ = ["KNOWN_EXTENSIONS", "extensions_in", "unknown_extensions", "references", "check_references", "compact", "pack"]

# Extensions whose index references :func:`references` follows (or that hold none
# of the renumbered kinds). KHR_materials_* are known by the texture-info rule.
KNOWN_EXTENSIONS = frozenset({
    "KHR_texture_transform", "KHR_mesh_quantization", "KHR_lights_punctual", "KHR_materials_variants",
    "KHR_texture_basisu", "EXT_texture_webp", "EXT_texture_avif", "MSFT_texture_dds", "EXT_mesh_gpu_instancing",
    "KHR_animation_pointer", "KHR_xmp_json_ld", "KHR_draco_mesh_compression",
})
_IMAGE_SOURCES = ("KHR_texture_basisu", "EXT_texture_webp", "EXT_texture_avif", "MSFT_texture_dds")
RENUMBERED = ("accessors", "bufferViews", "buffers", "images", "textures", "samplers")


def extensions_in(obj) -> set[str]:
    """Names of every extension used anywhere in ``obj`` (a document or part of one)."""
    found: set[str] = set()
    stack = [obj]
    while stack:
        o = stack.pop()
        if isinstance(o, dict):
            ext = o.get("extensions")
            if isinstance(ext, dict):
                found.update(str(k) for k in ext)
            stack.extend(o.values())
        elif isinstance(o, list):
            stack.extend(o)
    return found


def _known(name: str) -> bool:
    return name in KNOWN_EXTENSIONS or name.startswith("KHR_materials_")


def _texture_infos(obj) -> Iterator[dict]:
    """Every texture info inside a material: a dict under a key ending in ``Texture``
    with an ``index`` (core slots and every KHR_materials_* extension)."""
    stack = [obj]
    while stack:
        o = stack.pop()
        if isinstance(o, dict):
            for k, v in o.items():
                if isinstance(v, dict) and k.endswith("Texture") and "index" in v:
                    yield v
                stack.append(v)
        elif isinstance(o, list):
            stack.extend(o)


def references(doc: dict) -> Iterator[tuple[dict, str, str]]:
    """``(holder, key, kind)`` for every reference to a renumbered kind:
    ``holder[key]`` is an index into ``doc[kind]``."""
    for mesh in doc.get("meshes", []):
        for prim in mesh.get("primitives", []):
            attrs = prim.get("attributes", {})
            for k in attrs:
                yield attrs, k, "accessors"
            if "indices" in prim:
                yield prim, "indices", "accessors"
            for target in prim.get("targets", []):
                for k in target:
                    yield target, k, "accessors"
            draco = prim.get("extensions", {}).get("KHR_draco_mesh_compression")
            if isinstance(draco, dict) and "bufferView" in draco:
                yield draco, "bufferView", "bufferViews"
    for node in doc.get("nodes", []):
        inst = node.get("extensions", {}).get("EXT_mesh_gpu_instancing")
        if isinstance(inst, dict):
            attrs = inst.get("attributes", {})
            for k in attrs:
                yield attrs, k, "accessors"
    for skin in doc.get("skins", []):
        if "inverseBindMatrices" in skin:
            yield skin, "inverseBindMatrices", "accessors"
    for anim in doc.get("animations", []):
        for sampler in anim.get("samplers", []):
            yield sampler, "input", "accessors"
            yield sampler, "output", "accessors"
    for acc in doc.get("accessors", []):
        if "bufferView" in acc:
            yield acc, "bufferView", "bufferViews"
        sparse = acc.get("sparse")
        if isinstance(sparse, dict):
            yield sparse["indices"], "bufferView", "bufferViews"
            yield sparse["values"], "bufferView", "bufferViews"
    for view in doc.get("bufferViews", []):
        yield view, "buffer", "buffers"
    for image in doc.get("images", []):
        if "bufferView" in image:
            yield image, "bufferView", "bufferViews"
    for tex in doc.get("textures", []):
        if "source" in tex:
            yield tex, "source", "images"
        if "sampler" in tex:
            yield tex, "sampler", "samplers"
        for name in _IMAGE_SOURCES:
            ext = tex.get("extensions", {}).get(name)
            if isinstance(ext, dict) and "source" in ext:
                yield ext, "source", "images"
    for mat in doc.get("materials", []):
        for info in _texture_infos(mat):
            yield info, "index", "textures"


def check_references(doc: dict) -> None:
    """Raise ValueError naming the first reference to a renumbered kind that is not
    an index of an existing object (the editor relies on every one being valid)."""
    for holder, key, kind in references(doc):
        i, items = holder[key], doc.get(kind)
        if not isinstance(i, int) or isinstance(i, bool) or not isinstance(items, list) or not 0 <= i < len(items) \
                or not isinstance(items[i], dict):
            raise ValueError(f"'{key}' refers to {kind}[{i!r}], which does not exist")


def compact(doc: dict, payloads: list[bytes], renumber: bool) -> list[bytes]:
    """Drop the renumbered objects nothing refers to and renumber the rest in
    order (when ``renumber``); ``payloads`` (one per buffer view) follows.

    Returns
    -------
    list of bytes
        The payloads of the buffer views kept.
    """
    if not renumber:
        return payloads
    used = _used(doc)
    remap = {}
    for kind in RENUMBERED:
        items = doc.get(kind, [])
        keep = sorted(i for i in used[kind] if 0 <= i < len(items))
        remap[kind] = {old: new for new, old in enumerate(keep)}
        if kind == "bufferViews":
            payloads = [payloads[i] for i in keep]
        if kind in doc:
            doc[kind] = [items[i] for i in keep]
            if not doc[kind]:
                del doc[kind]
    for holder, key, kind in references(doc):
        holder[key] = remap[kind][holder[key]]
    return payloads


def _used(doc: dict) -> dict[str, set[int]]:
    """Indices of the renumbered objects reachable from the ones that are not
    (materials, meshes, nodes, skins, animations)."""
    used: dict[str, set[int]] = {kind: set() for kind in RENUMBERED}
    used["textures"] = {info["index"] for m in doc.get("materials", []) for info in _texture_infos(m)}
    textures = doc.get("textures", [])
    for t in used["textures"]:
        tex = textures[t] if 0 <= t < len(textures) else {}
        if "source" in tex:
            used["images"].add(tex["source"])
        if "sampler" in tex:
            used["samplers"].add(tex["sampler"])
        for name in _IMAGE_SOURCES:
            ext = tex.get("extensions", {}).get(name)
            if isinstance(ext, dict) and "source" in ext:
                used["images"].add(ext["source"])
    owners = {"meshes", "nodes", "skins", "animations"}
    for holder, key, kind in references({k: v for k, v in doc.items() if k in owners}):
        used[kind].add(holder[key])
    accessors, images = doc.get("accessors", []), doc.get("images", [])
    for a in used["accessors"]:
        acc = accessors[a]
        if "bufferView" in acc:
            used["bufferViews"].add(acc["bufferView"])
        if isinstance(acc.get("sparse"), dict):
            used["bufferViews"].update({acc["sparse"]["indices"]["bufferView"], acc["sparse"]["values"]["bufferView"]})
    for i in used["images"]:
        if "bufferView" in images[i]:
            used["bufferViews"].add(images[i]["bufferView"])
    views = doc.get("bufferViews", [])
    used["buffers"] = {views[v]["buffer"] for v in used["bufferViews"]}
    return used


def pack(doc: dict, payloads: list[bytes], buffer: dict | None = None) -> list:
    """Lay every buffer view out in one buffer (4-byte aligned, in view order),
    pointing the views at it; ``buffer`` is the JSON of that buffer to keep
    (name, extras), without its ``uri``. Returns the buffer as its pieces (the
    payloads themselves and the padding between them, not joined: views of the
    file read stay views)."""
    chunks, length = [], 0
    for view, data in zip(doc.get("bufferViews", []), payloads):
        pad = (-length) % 4
        if pad:
            chunks.append(b"\x00" * pad)
            length += pad
        view["buffer"] = 0
        view["byteOffset"] = length
        size = memoryview(data).nbytes
        view["byteLength"] = size
        chunks.append(data)
        length += size
    chunks.append(b"\x00" * ((-length) % 4))
    length += len(chunks[-1])
    kept = {k: v for k, v in (buffer or {}).items() if k not in ("uri", "byteLength")}
    if length:
        doc["buffers"] = [{**kept, "byteLength": length}]
    else:
        doc.pop("buffers", None)
    return chunks


def unknown_extensions(doc: dict) -> set[str]:
    """Extensions in ``doc`` whose references this module cannot follow."""
    return {e for e in extensions_in(doc) if not _known(e)}
