"""The data passed between uvtool stages.

Conventions (libigl's names and dtypes):

* ``V`` : (n, 3) float64 positions; ``F`` : (m, 3) int64 triangles.
* ``UV`` : (k, 2) float64 texture coordinates, origin bottom-left (OpenGL/OBJ).
  The glTF top-left origin (``v' = 1 - v``) lives only in the glTF reader/writer.
* ``FUV`` : (m, 3) int64, corner ``j`` of face ``i`` has coordinates
  ``UV[FUV[i, j]]``. Per-vertex UVs are the case ``FUV == F``.
* ``N`` : (p, 3) float64 normals with ``FN`` : (m, 3) int64, as for UVs.
* ``FM`` : (m,) int64 material index of each face, into ``materials``.

All arrays held by these dataclasses are read-only views: stages return new
objects (``dataclasses.replace``) instead of mutating.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import io
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .errors import MeshDataError
from .geometry import POSITION_LIMIT, usable_uvs

__all__ = ["Image", "Sampler", "TextureTransform", "Material", "TextureSlot", "TEXTURE_SLOTS", "UVSet", "Mesh",
           "frozen_array", "pillow_limit_off"]


def frozen_array(a, dtype, shape_tail: tuple[int, ...], what: str) -> np.ndarray:
    """Return ``a`` as a C-contiguous read-only array of ``dtype``.

    Parameters
    ----------
    a : array_like
    dtype : numpy dtype
    shape_tail : tuple of int
        Required trailing shape, e.g. ``(3,)`` for an (n, 3) array.
    what : str
        Name used in the error message.

    Raises
    ------
    MeshDataError
        If the shape does not match.
    """
    arr = np.asarray(a)
    if arr.size == 0:
        arr = arr.reshape((0,) + shape_tail)
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        want = "(n, " + ", ".join(map(str, shape_tail)) + ")" if shape_tail else "(n,)"
        raise MeshDataError(f"{what} must have shape {want}, got {arr.shape}")
    if arr.dtype.kind == "f" and np.dtype(dtype).kind == "i":
        raise MeshDataError(f"{what} must hold integers, got {arr.dtype}")
    view = np.ascontiguousarray(arr, dtype=dtype).view()
    view.setflags(write=False)
    return view


@contextlib.contextmanager
def pillow_limit_off():
    """Pillow's own decompression-bomb limit off: uvtool checks ``max_pixels`` from the
    header itself, so its limit is the one that applies (raised or lowered)."""
    from PIL import Image as PILImage

    saved = PILImage.MAX_IMAGE_PIXELS
    PILImage.MAX_IMAGE_PIXELS = None
    try:
        yield
    finally:
        PILImage.MAX_IMAGE_PIXELS = saved


@dataclass(frozen=True)
class Image:
    """An encoded image (PNG or JPEG bytes) as stored in a file.

    Keeping the encoded bytes lets a round trip copy a texture without
    re-encoding it. ``pixels()`` decodes it; row 0 is the top of the image.
    """

    data: bytes
    mime_type: str = "image/png"
    name: str = "texture"
    source: str | None = None  # file it was read from, if any
    ktx2: bytes | None = None  # the same picture and its mip chain as KTX2 (KHR_texture_basisu); ``data`` is the fallback

    def pixels(self, max_size: int | None = None) -> np.ndarray:
        """Decode to an (h, w, c) uint8 array, row 0 at the top (the size was checked when
        the image was read, against uvtool's pixel limit, which replaces Pillow's).

        ``max_size``: box-average the picture by the smallest whole factor that
        brings its longer side to at most this (a 16384² source for a 1024² bake
        needs neither its 0.8 GB nor its aliasing)."""
        from PIL import Image as PILImage

        with pillow_limit_off(), PILImage.open(io.BytesIO(self.data)) as im:
            mode = "RGBA" if "A" in im.getbands() else "RGB"
            if im.mode != mode:  # convert copies; an RGB(A) picture is taken as decoded
                im = im.convert(mode)
            factor = -(-max(im.size) // max_size) if max_size else 1
            if factor > 1:
                im = im.reduce(factor)
            return np.asarray(im)

    @property
    def extension(self) -> str:
        """File extension matching the MIME type, with the dot."""
        return _EXTENSIONS.get(self.mime_type, ".png")


_EXTENSIONS = {"image/jpeg": ".jpg", "image/ktx2": ".ktx2", "image/webp": ".webp", "image/avif": ".avif",
               "image/vnd-ms.dds": ".dds"}


# glTF sampler enums (glTF 2.0 spec, 5.26 "sampler").
REPEAT, CLAMP_TO_EDGE, MIRRORED_REPEAT = 10497, 33071, 33648
NEAREST, LINEAR = 9728, 9729
NEAREST_MIPMAP_NEAREST, LINEAR_MIPMAP_NEAREST, NEAREST_MIPMAP_LINEAR, LINEAR_MIPMAP_LINEAR = 9984, 9985, 9986, 9987
MIPMAP_FILTERS = frozenset({NEAREST_MIPMAP_NEAREST, LINEAR_MIPMAP_NEAREST, NEAREST_MIPMAP_LINEAR, LINEAR_MIPMAP_LINEAR})


@dataclass(frozen=True)
class Sampler:
    """How a texture is sampled: wrap per axis and filters, as glTF enums.

    ``min_filter``/``mag_filter`` may be None (viewer's choice).
    """

    wrap_s: int = REPEAT
    wrap_t: int = REPEAT
    mag_filter: int | None = LINEAR
    min_filter: int | None = LINEAR_MIPMAP_LINEAR


@dataclass(frozen=True)
class TextureTransform:
    """KHR_texture_transform: ``uv' = T(offset) R(rotation) S(scale) uv`` in glTF's
    top-left UV space; ``rotation`` in radians, counter-clockwise in that space."""

    offset: tuple[float, float] = (0.0, 0.0)
    rotation: float = 0.0
    scale: tuple[float, float] = (1.0, 1.0)


@dataclass(frozen=True)
class Material:
    """A glTF metallic-roughness material: factors and the five texture slots.

    ``texture`` is the base colour (sRGB, times ``base_color``, a linear RGBA
    factor); ``metallic_roughness_texture`` holds roughness in G and metallic
    in B (linear, times ``roughness`` and ``metallic``); ``occlusion_texture``
    ambient occlusion in R (linear, blended by ``occlusion_strength``);
    ``emissive_texture`` emitted colour (sRGB, times ``emissive``);
    ``normal_texture`` a tangent-space normal map (scaled by ``normal_scale``).
    ``texcoord`` is the index of the UV set every texture is mapped with;
    ``sampler`` and ``transform`` apply to all of them (a glTF read and written
    back keeps each slot's own mapping where a command left the slot alone).
    """

    name: str = "material"
    base_color: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    texture: Image | None = None
    texcoord: int = 0
    sampler: Sampler = Sampler()
    transform: TextureTransform | None = None
    metallic: float = 0.0
    roughness: float = 1.0
    normal_texture: Image | None = None
    normal_scale: float = 1.0
    metallic_roughness_texture: Image | None = None
    occlusion_texture: Image | None = None
    occlusion_strength: float = 1.0
    emissive_texture: Image | None = None
    emissive: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def images(self) -> list[Image]:
        """The images in the material's texture slots (each once, slot order)."""
        out: list[Image] = []
        for slot in TEXTURE_SLOTS:
            im = getattr(self, slot.field)
            if im is not None and not any(im is o for o in out):
                out.append(im)
        return out


@dataclass(frozen=True)
class TextureSlot:
    """Where a :class:`Material` field lives in a glTF material: ``key`` (e.g.
    ``emissiveTexture``), under ``pbrMetallicRoughness`` when ``in_pbr``;
    ``colour``: sRGB (base colour, emissive) rather than linear data."""

    field: str
    key: str
    in_pbr: bool
    colour: bool


TEXTURE_SLOTS = (
    TextureSlot("texture", "baseColorTexture", True, True),
    TextureSlot("metallic_roughness_texture", "metallicRoughnessTexture", True, False),
    TextureSlot("normal_texture", "normalTexture", False, False),
    TextureSlot("occlusion_texture", "occlusionTexture", False, False),
    TextureSlot("emissive_texture", "emissiveTexture", False, True),
)


@dataclass(frozen=True)
class UVSet:
    """Corner texture coordinates.

    Attributes
    ----------
    UV : (k, 2) float64
        Coordinates, origin bottom-left. May hold NaN or infinity as read from
        a file: ``uvtool analyze`` counts such faces, writers refuse them.
    FUV : (m, 3) int64
        Corner ``j`` of face ``i`` has coordinates ``UV[FUV[i, j]]``.
    """

    UV: np.ndarray
    FUV: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "UV", frozen_array(self.UV, np.float64, (2,), "UV"))
        object.__setattr__(self, "FUV", frozen_array(self.FUV, np.int64, (3,), "FUV"))
        _check_indices(self.FUV, len(self.UV), "FUV", "UV")

    def finite_faces(self) -> np.ndarray:
        """(m,) bool: faces whose three UVs are usable: finite and within
        :data:`uvtool.geometry.UV_LIMIT` (beyond it texel arithmetic overflows)."""
        ok = usable_uvs(self.UV)
        return ok[self.FUV[:, 0]] & ok[self.FUV[:, 1]] & ok[self.FUV[:, 2]]

    def corners(self) -> np.ndarray:
        """(m, 3, 2) float64: the UV of every face corner."""
        return self.UV[self.FUV]

    @cached_property
    def weld(self) -> np.ndarray:
        """(k,) int64: the welded index of every UV row (exactly equal UVs are one,
        numbered in order of first occurrence; :func:`uvtool.grouping.weld_exact`),
        computed on first use and kept."""
        from .grouping import weld_exact

        return frozen_array(weld_exact(self.UV)[1], np.int64, (), "weld")


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh with any number of UV sets, normals and materials.

    Attributes
    ----------
    V : (n, 3) float64
    F : (m, 3) int64
    uv_sets : tuple of UVSet, each with ``FUV.shape == F.shape``
    N : (p, 3) float64 or None
        Normals, indexed per corner by ``FN``.
    FN : (m, 3) int64 or None
    materials : tuple of Material
    FM : (m,) int64 or None
        Material of each face; None means material 0 (if any) everywhere.
    name : str
    source : str or None
        The file the mesh was read from.
    document : uvtool.io.gltf_read.GltfSource or None
        The glTF document the mesh was read from; writing glTF edits it, so
        what a command did not change (scene graph, animations, skins, other
        textures, extensions) is kept.
    """

    V: np.ndarray
    F: np.ndarray
    uv_sets: tuple[UVSet, ...] = ()
    N: np.ndarray | None = None
    FN: np.ndarray | None = None
    materials: tuple[Material, ...] = ()
    FM: np.ndarray | None = None
    name: str = ""
    source: str | None = None  # file it was read from, if any
    document: object = dataclasses.field(default=None, compare=False, repr=False)

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "V", frozen_array(self.V, np.float64, (3,), "V"))
        set_(self, "F", frozen_array(self.F, np.int64, (3,), "F"))
        _check_finite(self.V, "vertex positions", POSITION_LIMIT)
        _check_indices(self.F, len(self.V), "F", "V")
        m = len(self.F)
        set_(self, "uv_sets", tuple(self.uv_sets))
        for i, uvs in enumerate(self.uv_sets):
            if uvs.FUV.shape[0] != m:
                raise MeshDataError(f"UV set {i} has {uvs.FUV.shape[0]} faces, mesh has {m}")
        if (self.N is None) != (self.FN is None):
            raise MeshDataError("N and FN must be given together")
        if self.N is not None:
            set_(self, "N", frozen_array(self.N, np.float64, (3,), "N"))
            set_(self, "FN", frozen_array(self.FN, np.int64, (3,), "FN"))
            if self.FN.shape[0] != m:
                raise MeshDataError(f"FN has {self.FN.shape[0]} faces, mesh has {m}")
            _check_indices(self.FN, len(self.N), "FN", "N")
            _check_finite(self.N, "normals")
        set_(self, "materials", tuple(self.materials))
        if self.FM is not None:
            set_(self, "FM", frozen_array(self.FM, np.int64, (), "FM"))
            if self.FM.shape[0] != m:
                raise MeshDataError(f"FM has {self.FM.shape[0]} faces, mesh has {m}")
            _check_indices(self.FM, len(self.materials), "FM", "materials")

    @property
    def face_materials(self) -> np.ndarray:
        """(m,) int64 material index of every face (zeros when FM is None)."""
        if self.FM is not None:
            return self.FM
        return np.zeros(len(self.F), dtype=np.int64)

    def uv(self, index: int = 0) -> UVSet:
        """The UV set ``index``, with an error a user can act on if it is missing."""
        if not self.uv_sets:
            raise MeshDataError(
                f"{self.name or 'mesh'} has no UVs: make some with `uvtool project` or `uvtool unwrap`"
            )
        if not 0 <= index < len(self.uv_sets):
            raise MeshDataError(
                f"{self.name or 'mesh'} has {len(self.uv_sets)} UV set(s); there is no UV set {index}"
            )
        return self.uv_sets[index]

    def with_uv_set(self, uv: UVSet, index: int | None = None) -> "Mesh":
        """A copy whose UV set ``index`` is ``uv``; ``index == len(uv_sets)``
        (or None) appends it.

        Raises
        ------
        MeshDataError
            If ``index`` would leave a gap.
        """
        sets = list(self.uv_sets)
        index = len(sets) if index is None else index
        if not 0 <= index <= len(sets):
            raise MeshDataError(f"cannot write UV set {index}: the mesh has {len(sets)} UV set(s)")
        if index == len(sets):
            sets.append(uv)
        else:
            sets[index] = uv
        return self.replace(uv_sets=tuple(sets))

    def replace(self, **changes) -> "Mesh":
        """A copy with some fields changed (the arrays are shared, not copied). A change of
        ``name``, ``source`` or ``document`` alone is not validated again: the arrays are the
        ones already checked (every file read sets them: 0.2 s of checks at 15.7M vertices)."""
        if changes.keys() <= _METADATA:
            out = copy.copy(self)
            for key, value in changes.items():
                object.__setattr__(out, key, value)
            return out
        return dataclasses.replace(self, **changes)


_METADATA = frozenset({"name", "source", "document"})  # Mesh fields that no check reads


def _check_indices(idx: np.ndarray, n: int, what: str, into: str) -> None:
    if idx.size and (idx.min() < 0 or idx.max() >= n):
        bad = int(np.count_nonzero((idx < 0) | (idx >= n)))
        raise MeshDataError(f"{bad} index(es) in {what} fall outside the {n} entries of {into}")


def _check_finite(a: np.ndarray, what: str, limit: float = np.inf) -> None:
    """Refuse NaN, infinite and (given a ``limit``) coordinates beyond ``±limit``."""
    with np.errstate(invalid="ignore"):
        ok = np.abs(a) <= limit if np.isfinite(limit) else np.isfinite(a)
    if a.size and not ok.all():
        bad = int(np.count_nonzero(~ok.all(axis=1)))
        kinds = f"NaN, infinite or beyond ±{limit:g} (their products overflow)" if np.isfinite(limit) \
            else "NaN or infinite"
        raise MeshDataError(f"{bad} {what} are {kinds}")
