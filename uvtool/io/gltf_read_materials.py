"""The glTF reader's materials, samplers and images (a mixin of its ``_Reader``).

Every material becomes a :class:`~uvtool.mesh.Material` with the five texture
slots; uvtool's one (texcoord, sampler, transform) mapping per material is the
first textured slot's. Images are read once per index; a texture with
KHR_texture_basisu carries the KTX2 bytes beside its PNG/JPEG fallback, one
:class:`~uvtool.mesh.Image` per (fallback, KTX2) pair so slots sharing the
texture share the image.
"""

from __future__ import annotations

import dataclasses
import os
import urllib.parse

from ..mesh import (CLAMP_TO_EDGE, LINEAR, MIPMAP_FILTERS, MIRRORED_REPEAT, NEAREST, REPEAT, TEXTURE_SLOTS, Material,
                    Sampler, TextureTransform)
from .images import image_from_bytes

__all__ = ["MaterialReading", "gltf_index"]


def gltf_index(i, what: str) -> int:
    """A glTF index: a non-negative integer (Python's negative indexing must never apply)."""
    if not isinstance(i, int) or isinstance(i, bool) or i < 0:
        raise ValueError(f"{what} index {i!r} is not a non-negative integer")
    return i


_WRAPS = frozenset({REPEAT, CLAMP_TO_EDGE, MIRRORED_REPEAT})
_MAG = frozenset({None, NEAREST, LINEAR})
_MIN = _MAG | MIPMAP_FILTERS


def _enum(value, allowed, what: str):
    """A sampler enum glTF defines (bools and other types refused)."""
    if isinstance(value, bool) or value not in allowed:
        raise ValueError(f"sampler {what} {value!r} is not a glTF value")
    return value


class MaterialReading:
    """Material and image reading for ``_Reader``, which provides ``doc``,
    ``base_dir``, ``view_bytes``, ``_uri_bytes``, ``_path`` and the caches
    ``materials``, ``_materials``, ``images``, ``ktx2_images``."""

    def material(self, index: int | None) -> int:
        if index not in self._materials:
            self._materials[index] = len(self.materials)
            self.materials.append(self._material(index))
        return self._materials[index]

    def _material(self, index: int | None) -> Material:
        if index is None:
            return Material(name="default", metallic=1.0)
        m = self.doc["materials"][gltf_index(index, "material")]
        pbr = m.get("pbrMetallicRoughness", {})
        fields: dict = {}
        mapping = None  # (texcoord, sampler, transform) of the first textured slot: uvtool's one mapping
        for slot in TEXTURE_SLOTS:
            info = (pbr if slot.in_pbr else m).get(slot.key)
            if info is None:
                continue
            tex = self.doc["textures"][gltf_index(info["index"], "texture")]
            if "source" in tex:
                fields[slot.field] = self.image(tex["source"])
                basisu = (tex.get("extensions") or {}).get("KHR_texture_basisu") or {}
                if "source" in basisu:  # the same picture as KTX2 (its own mip chain), PNG/JPEG the fallback
                    fields[slot.field] = self.image_with_ktx2(tex["source"], basisu["source"])
            if mapping is None:
                mapping = self._mapping(info, tex)
        texcoord, sampler, transform = mapping or (0, Sampler(), None)
        ninfo, oinfo = m.get("normalTexture") or {}, m.get("occlusionTexture") or {}
        return Material(
            name=m.get("name") or f"material{index}",
            base_color=tuple(float(x) for x in pbr.get("baseColorFactor", (1.0, 1.0, 1.0, 1.0))),
            texcoord=texcoord,
            sampler=sampler,
            transform=transform,
            metallic=float(pbr.get("metallicFactor", 1.0)),
            roughness=float(pbr.get("roughnessFactor", 1.0)),
            normal_scale=float(ninfo.get("scale", 1.0)),
            occlusion_strength=float(oinfo.get("strength", 1.0)),
            emissive=tuple(float(x) for x in m.get("emissiveFactor", (0.0, 0.0, 0.0))),
            **fields,
        )

    def _mapping(self, info: dict, tex: dict) -> tuple:
        """(texcoord, Sampler, TextureTransform or None) of a texture info."""
        texcoord, transform = info.get("texCoord", 0), None
        if "sampler" in tex:
            s = self.doc["samplers"][gltf_index(tex["sampler"], "sampler")]
            sampler = Sampler(_enum(s.get("wrapS", REPEAT), _WRAPS, "wrapS"), _enum(s.get("wrapT", REPEAT), _WRAPS, "wrapT"),
                              _enum(s.get("magFilter"), _MAG, "magFilter"), _enum(s.get("minFilter"), _MIN, "minFilter"))
        else:
            sampler = Sampler(mag_filter=None, min_filter=None)
        tt = info.get("extensions", {}).get("KHR_texture_transform")
        if tt:
            transform = TextureTransform(
                tuple(tt.get("offset", (0.0, 0.0))), float(tt.get("rotation", 0.0)), tuple(tt.get("scale", (1.0, 1.0)))
            )
            texcoord = tt.get("texCoord", texcoord)
        return texcoord, sampler, transform

    def image(self, i: int):
        if i not in self.images:
            self.images[i] = self._image(i)
        return self.images[i]

    def image_with_ktx2(self, i: int, k: int):
        """Image ``i`` carrying image ``k``'s KTX2 bytes: one object per pair, so slots
        sharing a texture (an ORM image) share it after reading too."""
        if (i, k) not in self.ktx2_images:
            self.ktx2_images[(i, k)] = dataclasses.replace(self.image(i), ktx2=self.image_bytes(k))
        return self.ktx2_images[(i, k)]

    def image_bytes(self, i: int) -> bytes:
        """The stored bytes of image ``i`` (a buffer view or a URI)."""
        im = self.doc["images"][gltf_index(i, "image")]
        if "bufferView" in im:
            d, o, _ = self.view_bytes(im["bufferView"])
            return bytes(d[o : o + self.doc["bufferViews"][im["bufferView"]]["byteLength"]])
        return self._uri_bytes(im["uri"], "image")

    def _image(self, i: int):
        im = self.doc["images"][gltf_index(i, "image")]
        label = im.get("name") or os.path.basename(urllib.parse.unquote(im.get("uri", ""))) or f"image{i}"
        if label.startswith("data:"):
            label = f"image{i}"
        source = None
        data = self.image_bytes(i)
        if "bufferView" not in im and not im["uri"].startswith("data:") and self.base_dir is not None:
            source = self._path(im["uri"], "image")
        return image_from_bytes(data, name=label, source=source)
