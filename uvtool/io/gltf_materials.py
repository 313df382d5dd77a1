"""The material half of the lossless glTF editor (:mod:`uvtool.io.gltf_edit`):
which glTF material each edited primitive gets, the fields and texture slots a
command changed written into it, and every image stored once.

A material is edited in place when every primitive using it changes the same
way, else an edited copy is appended. A slot whose image changed gets the
material's mapping (texcoord, sampler, KHR_texture_transform); when only the
mapping changed (a transform stored as an extension), every textured slot
gets it. Images are placed once per distinct content, in a buffer view (GLB)
or as a companion file (.gltf), never re-encoded.
"""

from __future__ import annotations

import copy
import hashlib
import warnings

import numpy as np

from ..errors import UVToolWarning
from ..mesh import TEXTURE_SLOTS, Image, Material
from .gltf_refs import unknown_extensions
from .images import sniff_mime, strip_colour_profile

__all__ = ["MaterialEdits"]


class MaterialEdits:
    """Mixed into the editor, whose ``doc``, ``src``, ``read``, ``mesh``, ``payloads``,
    ``view()``, ``new_images``, ``new_normal_maps`` and ``extensions`` it uses."""

    # -- materials --------------------------------------------------------------
    def plan_materials(self) -> dict[tuple[int, int], int | None]:
        """For each read primitive whose material the command changed, the index of
        the glTF material it gets: the source material edited in place when every
        primitive using it changes the same way, else an edited copy."""
        mesh, read = self.mesh, self.read
        fm = mesh.face_materials
        wanted: dict[tuple[int, int], tuple[int | None, Material]] = {}
        for rec in self.src.primitives:
            if (rec.mesh, rec.primitive) in wanted or rec.face1 == rec.face0 or not mesh.materials:
                continue
            k = int(fm[rec.face0])
            if not np.all(fm[rec.face0 : rec.face1] == k):
                warnings.warn(f"primitive {rec.primitive} of mesh {rec.mesh} has faces with different materials; "
                              "it keeps the material of its first face", UVToolWarning, stacklevel=4)
            new = mesh.materials[k]
            g = self.src.doc["meshes"][rec.mesh]["primitives"][rec.primitive].get("material")
            old = read.materials[self.src.materials.index(g)]
            if new is not old and new != old:
                wanted[(rec.mesh, rec.primitive)] = (g, new)
        users: dict[int | None, int] = {}
        for m in self.src.doc.get("meshes", []):
            for p in m.get("primitives", []):
                users[p.get("material")] = users.get(p.get("material"), 0) + 1
        out: dict[tuple[int, int], int | None] = {}
        made: dict[tuple[int | None, int], int] = {}
        for key, (g, new) in wanted.items():
            if (g, id(new)) not in made:
                same = [w for w in wanted.values() if w[0] == g]
                in_place = g is not None and len(same) == users[g] and all(w[1] is new or w[1] == new for w in same)
                old = read.materials[self.src.materials.index(g)]
                if in_place:
                    gm, index = self.doc["materials"][g], g
                else:
                    gm = copy.deepcopy(self.src.doc["materials"][g]) if g is not None else {}
                    self.doc.setdefault("materials", []).append(gm)
                    index = len(self.doc["materials"]) - 1
                if self._edit_material(gm, old, new):
                    self.new_normal_maps.add(index)
                made[(g, id(new))] = index
            out[key] = made[(g, id(new))]
        return out

    def _edit_material(self, gm: dict, old: Material, new: Material) -> bool:
        """Write into ``gm`` (a glTF material) the fields where ``new`` differs from
        ``old``; True if that gave it a new normal map (its primitives need TANGENT)."""
        pbr = gm.setdefault("pbrMetallicRoughness", {})
        if new.name != old.name:
            gm["name"] = new.name
        if new.base_color != old.base_color:
            pbr["baseColorFactor"] = [float(c) for c in new.base_color]
            if new.base_color[3] < 1.0 and "alphaMode" not in gm:
                gm["alphaMode"] = "BLEND"
        if new.metallic != old.metallic:
            pbr["metallicFactor"] = float(new.metallic)
        if new.roughness != old.roughness:
            pbr["roughnessFactor"] = float(new.roughness)
        if new.emissive != old.emissive:
            gm["emissiveFactor"] = [float(c) for c in new.emissive]
        # A slot whose image changed gets the material's mapping; when no image changed but the
        # mapping did (a texture transform stored as an extension), every textured slot gets it.
        mapping = (new.texcoord, new.sampler, new.transform) != (old.texcoord, old.sampler, old.transform)
        changed = {slot.field for slot in TEXTURE_SLOTS if _differs(getattr(new, slot.field), getattr(old, slot.field))}
        for slot in TEXTURE_SLOTS:
            image, where = getattr(new, slot.field), pbr if slot.in_pbr else gm
            if slot.field in changed or (mapping and not changed and image is not None):
                if image is None:
                    where.pop(slot.key, None)
                else:
                    where[slot.key] = self._texture_info(where.get(slot.key), getattr(old, slot.field),
                                                         old.sampler, new, image)
        for field, key, attr in (("normal_scale", "normalTexture", "scale"),
                                 ("occlusion_strength", "occlusionTexture", "strength")):
            info, value = gm.get(key), getattr(new, field)
            if isinstance(info, dict) and (getattr(new, field) != getattr(old, field) or key in
                                           {s.key for s in TEXTURE_SLOTS if s.field in changed}):
                if value != 1.0:
                    info[attr] = float(value)
                else:
                    info.pop(attr, None)
        if not pbr:
            gm.pop("pbrMetallicRoughness")
        return "normal_texture" in changed and new.normal_texture is not None

    def _texture_info(self, info: dict | None, old_image: Image | None, old_sampler, mat: Material,
                      image: Image) -> dict:
        """A texture info for ``image`` mapped as ``mat`` says; ``info``'s texture is
        reused when its image and sampler are the old ones (kept as they were)."""
        out = {k: v for k, v in (info or {}).items() if k not in ("index", "texCoord", "extensions")}
        out.update({"extensions": dict((info or {}).get("extensions", {}))})
        tex_index = None
        if info is not None and not _differs(image, old_image) and mat.sampler == old_sampler:
            tex_index = info["index"]
        if tex_index is None:
            tex: dict = {"source": self._image(image), "sampler": self._sampler(mat)}
            if image.ktx2 is not None:
                ktx = self._add_image(image.ktx2, "image/ktx2", image.name)
                tex["extensions"] = {"KHR_texture_basisu": {"source": ktx}}
                self.extensions.add("KHR_texture_basisu")
            self.doc.setdefault("textures", []).append(tex)
            tex_index = len(self.doc["textures"]) - 1
        out["index"] = tex_index
        if mat.texcoord:
            out["texCoord"] = int(mat.texcoord)
        out["extensions"].pop("KHR_texture_transform", None)
        if mat.transform is not None:
            t = mat.transform
            out["extensions"]["KHR_texture_transform"] = {
                "offset": [float(t.offset[0]), float(t.offset[1])], "rotation": float(t.rotation),
                "scale": [float(t.scale[0]), float(t.scale[1])]}
            self.extensions.add("KHR_texture_transform")
        if not out["extensions"]:
            del out["extensions"]
        return out

    def _sampler(self, mat: Material) -> int:
        s = mat.sampler
        sd = {"wrapS": s.wrap_s, "wrapT": s.wrap_t}
        if s.mag_filter is not None:
            sd["magFilter"] = s.mag_filter
        if s.min_filter is not None:
            sd["minFilter"] = s.min_filter
        samplers = self.doc.setdefault("samplers", [])
        for i, old in enumerate(samplers):
            if {k: old.get(k) for k in ("wrapS", "wrapT", "magFilter", "minFilter")} == {
                    k: sd.get(k) for k in ("wrapS", "wrapT", "magFilter", "minFilter")}:
                return i
        samplers.append(sd)
        return len(samplers) - 1

    # -- images -----------------------------------------------------------------
    def _image(self, image: Image) -> int:
        i = self.src.image_index(image)
        if i is not None:
            return i
        image = strip_colour_profile(image)
        return self._add_image(image.data, image.mime_type, image.name)

    def _add_image(self, data: bytes, mime: str, name: str) -> int:
        images = self.doc.setdefault("images", [])
        images.append({"mimeType": mime, "name": name})
        self.new_images[len(images) - 1] = data
        return len(images) - 1

    def image_bytes(self, i: int) -> bytes:
        im = self.doc["images"][i]
        if i in self.new_images:
            return self.new_images[i]
        if "bufferView" in im:
            return bytes(self.payloads[im["bufferView"]])  # a view of the source buffer otherwise
        return self.src.image_bytes[i]

    def place_images(self, image_uri) -> list[tuple[str, Image]]:
        """Every image once per distinct content: in a buffer view (GLB) or as a file
        ``image_uri`` names (.gltf). Nothing is re-encoded."""
        images = self.doc.get("images", [])
        first: dict[bytes, int] = {}
        placed: dict[int, dict] = {}
        external = []
        duplicates: dict[int, int] = {}
        for i, im in enumerate(images):
            # glTF says colour-space chunks MUST be ignored (and the validator warns of them):
            # dropping them loses nothing a viewer may use; pixel data is copied byte for byte.
            stored = self.image_bytes(i)
            data = strip_colour_profile(Image(stored, sniff_mime(stored) or "")).data
            digest = hashlib.sha256(data).digest()
            mime = im.get("mimeType") or _mime(data)
            if digest in first:
                duplicates[i] = first[digest]
                im.update({k: v for k, v in placed[first[digest]].items()})
                if image_uri is None:
                    im.pop("uri", None)
                else:
                    im.pop("bufferView", None)
                continue
            first[digest] = i
            if image_uri is None:
                if "bufferView" not in im or i in self.new_images or data is not stored:
                    im["bufferView"] = self.view(data)
                im.pop("uri", None)
                placed[i] = {"bufferView": im["bufferView"], "mimeType": mime}
            else:
                label = im.get("name") or f"image{i}"
                uri = image_uri(i, Image(data, mime, label))
                external.append((uri, Image(data, mime, label)))
                im.pop("bufferView", None)
                im["uri"] = uri
                placed[i] = {"uri": uri, "mimeType": mime}
            im["mimeType"] = mime
        if duplicates and not unknown_extensions(self.doc):
            for tex in self.doc.get("textures", []):
                if tex.get("source") in duplicates:
                    tex["source"] = duplicates[tex["source"]]
                for ext in tex.get("extensions", {}).values():
                    if isinstance(ext, dict) and ext.get("source") in duplicates:
                        ext["source"] = duplicates[ext["source"]]
        return external


def _differs(a: Image | None, b: Image | None) -> bool:
    return a is not b and a != b


def _mime(data: bytes) -> str:
    """The MIME type of image bytes from their signature (PNG when unknown)."""
    if data[:4] == b"RIFF" and data[8:12] == b"WEBP":
        return "image/webp"
    if data[:12] == b"\xabKTX 20\xbb\r\n\x1a\n":
        return "image/ktx2"
    return sniff_mime(data) or "image/png"
