"""``render``: a picture of a textured mesh as a viewer shows it, drawn by our own
software renderer with a GPU's texture pipeline.

Per pixel (:mod:`uvtool.pictures.zbuffer`): the nearest face, its
perspective-correct barycentric point and the point's exact screen
derivatives, hence every UV set's coordinates and their Jacobian (the pixel
footprint). Each texture slot is then looked up as a GPU does it
(:mod:`uvtool.pictures.sampling`: mip level from the longer footprint axis,
nearest / bilinear / trilinear / anisotropic, the sampler's wrap modes, the
KHR_texture_transform applied to the coordinates and to their derivatives)
and shaded (:mod:`uvtool.pictures.shading`): base colour, metallic-roughness,
a tangent-space normal map in MikkTSpace frames, occlusion, emissive; a
directional light with optional shadow map; an optional environment map as
background and reflection.

Normals: the mesh's own, interpolated; a mesh without normals is shaded flat,
as glTF requires of viewers. Faces are lit on the side facing the eye.
``supersample = k`` renders k x k samples per pixel and averages them in
linear light; texture footprints are those of the output pixel, as a GPU's
multisampling shades once per pixel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import MeshDataError
from ..mesh import Image, Mesh, Sampler
from .camera import Camera
from .envmap import EnvMap
from .sampling import MipTexture, lookup
from .shading import blinn_phong, schlick, shadow_map, unit_rows
from .zbuffer import rasterize_clip

__all__ = ["BACKGROUND", "Rendered", "checker_image", "contact_sheet", "render", "uvgrid_image"]

BACKGROUND = 64 / 255  # sRGB grey of the empty picture (the three.js reference scene's)
_MISSING = np.array([1.0, 0.0, 1.0])  # faces whose texture coordinates are unusable


@dataclass(frozen=True)
class Rendered:
    """A rendered picture.

    Attributes
    ----------
    image : (h, w, 3) uint8 sRGB
    linear : (h, w, 3) float64 linear colour before encoding
    lod : (H, W) float32
        Level of detail of the base-colour lookup per internal sample
        (NaN where none), at ``supersample`` times the picture's size.
    lit : (H, W) float32
        Fraction of the light reaching each internal sample (1 without shadows).
    face : (H, W) int32
        Visible face per internal sample (-1: background).
    figures : dict
        What was drawn (faces, coverage, filter, textures, mean level of detail).
    """

    image: np.ndarray
    linear: np.ndarray
    lod: np.ndarray
    lit: np.ndarray
    face: np.ndarray
    figures: dict


def checker_image(size: int = 1024, cells: int = 8) -> np.ndarray:
    """(size, size, 3) uint8 black-and-white checker of ``cells`` x ``cells`` squares."""
    k = (np.arange(size) * cells // size)
    parity = (k[:, None] + k[None, :]) % 2
    return np.where(parity[..., None] == 0, 230, 25).astype(np.uint8).repeat(3, axis=2)


def uvgrid_image(size: int = 1024, cells: int = 8) -> np.ndarray:
    """(size, size, 3) uint8 the UV debug grid of :func:`uvtool.texture.procedural.uvgrid`."""
    from ..texture.procedural import uvgrid

    t = (np.arange(size) + 0.5) / size
    u, v = np.meshgrid(t, 1 - t)
    rgb = uvgrid(np.column_stack([u.ravel(), v.ravel()]), cells)
    return np.round(rgb.reshape(size, size, 3) * 255).astype(np.uint8)


class TextureCache:
    """Mip chains built once per image, sampler and kind (pass one to several
    :func:`render` calls of the same mesh, e.g. the views of a turntable)."""

    def __init__(self):
        self._cache = {}

    def get(self, image: Image | np.ndarray, sampler: Sampler, kind: str) -> MipTexture:
        key = (id(image), sampler.wrap_s, sampler.wrap_t, kind)
        if key not in self._cache:
            pixels = image if isinstance(image, np.ndarray) else image.pixels()
            levels = _ktx2_levels(image) if isinstance(image, Image) else None
            self._cache[key] = MipTexture.from_pixels(pixels, (sampler.wrap_s, sampler.wrap_t), kind, levels=levels)
        return self._cache[key]


def _ktx2_levels(image: Image) -> list[np.ndarray] | None:
    """Levels 1.. of the image's own KTX2 mip chain, decoded, when it has one and
    the optional decoder is installed (else the chain is built from level 0)."""
    if image.ktx2 is None:
        return None
    try:
        import alktx2
    except ImportError:
        return None
    import io

    from PIL import Image as PILImage

    count = int(alktx2.inspect_ktx2(image.ktx2).get("levels", 1) or 1)
    out = []
    for level in range(1, count):
        data, _ = alktx2.decode_ktx2_to_bytes(image.ktx2, format="png", level=level)
        out.append(np.asarray(PILImage.open(io.BytesIO(data)).convert("RGB")))
    return out or None


def _uv_at(mesh: Mesh, frags, mask, index: int, material, k: float):
    """Coordinates (n, 2) of UV set ``index`` at the masked samples and their
    Jacobians (n, 4), with the material's texture transform applied."""
    from ..transforms import khr_matrix_uv

    uvs = mesh.uv(index)
    uv, dx, dy = frags.interpolate(uvs.UV, uvs.FUV, mask)
    dx, dy = dx * k, dy * k
    if material is not None and material.transform is not None:
        M = khr_matrix_uv(material.transform)
        A, t = M[:2, :2], M[:2, 2]
        uv, dx, dy = uv @ A.T + t, dx @ A.T, dy @ A.T
    return uv, np.column_stack([dx, dy])


def _normals(mesh: Mesh, frags, mask):
    """Unit shading normals (n, 3) facing the eye, the geometric face normals, and
    (N, FN) of the corners (flat when the mesh has none)."""
    V, F = mesh.V, mesh.F
    f = frags.face[mask]
    fn = unit_rows(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]))
    if mesh.N is not None:
        N, FN = mesh.N, mesh.FN
    else:
        N, FN = fn, np.repeat(np.arange(len(F)), 3).reshape(-1, 3)
    n, _, _ = frags.interpolate(N, FN, mask, derivatives=False)
    return unit_rows(n), fn[f], N, FN


def render(mesh: Mesh, camera: Camera, *, texture: str | Image | np.ndarray | None = "own", uv_set: int | None = None,
           filter: str = "trilinear", probes: int = 8, perspective: bool = True, light=None, shadows: bool = False,
           shadow_size: int = 2048, env: EnvMap | None = None, mirror: bool = False, unlit: bool = False,
           supersample: int = 1, textures: TextureCache | None = None) -> Rendered:
    """Render ``mesh`` as seen by ``camera``.

    Parameters
    ----------
    mesh : Mesh
    camera : Camera
        Its ``width`` x ``height`` is the picture's size.
    texture : ``"own"``, ``"checker"``, ``"uvgrid"``, Image, (h, w, c) uint8 array or None
        ``own``: every material's own texture slots. ``checker``/``uvgrid``,
        an image or an array: that picture as base colour of every face
        (through ``uv_set``, default each material's set). None: factors only.
    filter, probes : see :func:`uvtool.pictures.sampling.lookup`
    perspective : bool
        False interpolates affinely in screen space (wrong; for comparison).
    light : (3,) or None
        World direction towards a white directional light; None puts it above
        and to the right of the eye.
    shadows : bool
        Shadow map of ``shadow_size``^2 texels with percentage-closer filtering.
    env : EnvMap or None
        Background and reflections.
    mirror : bool
        Every material a perfect mirror (metallic 1, roughness 0): shows ``env``.
    unlit : bool
        Base colour only, no lighting.
    supersample : int
        Samples per pixel along each axis.
    textures : TextureCache or None
        Mip chains kept from earlier calls.

    Raises
    ------
    MeshDataError
        If a generated texture is asked of a mesh without UVs.
    """
    k = int(supersample)
    if k < 1:
        raise MeshDataError("supersample must be at least 1")
    W, H = camera.width * k, camera.height * k
    if W * H > 64_000_000:
        raise MeshDataError(f"{camera.width}x{camera.height} pixels with {k}x{k} samples is over 64M samples")
    cam = Camera(camera.eye, camera.target, camera.up, camera.fov, W, H, camera.near, camera.far)
    view = cam.view
    eye = np.asarray(camera.eye, dtype=np.float64)
    if light is None:
        L = unit_rows((0.45 * view[0, :3] + 0.8 * view[1, :3] + 0.55 * view[2, :3])[None])[0]
    else:
        L = unit_rows(np.asarray(light, dtype=np.float64)[None])[0]
        if not np.any(L):
            raise MeshDataError("the light direction must be a non-zero vector")
    generated = None
    if isinstance(texture, str) and texture in ("checker", "uvgrid"):
        generated = checker_image() if texture == "checker" else uvgrid_image()
    elif isinstance(texture, (Image, np.ndarray)):
        generated = texture
    elif texture not in ("own", None):
        raise MeshDataError(f"unknown texture {texture!r} (own, checker, uvgrid, an image, or None)")
    if generated is not None and not mesh.uv_sets:
        raise MeshDataError(f"{mesh.name or 'the mesh'} has no UVs to map a {texture if isinstance(texture, str) else 'picture'} with")

    frags = rasterize_clip(cam.clip_coordinates(mesh.V), mesh.F, W, H, near=cam.near, perspective=perspective)
    covered = frags.covered
    linear = np.empty((H, W, 3))
    if env is not None:
        pixel = 2 * math.tan(math.radians(camera.fov) / 2) / camera.height
        linear[:] = env.sample_at(cam.rays().reshape(-1, 3), pixel).reshape(H, W, 3)
    else:
        linear[:] = (BACKGROUND / 12.92) if BACKGROUND <= 0.04045 else ((BACKGROUND + 0.055) / 1.055) ** 2.4
    lod_map = np.full((H, W), np.nan, dtype=np.float32)
    lit_map = np.ones((H, W), dtype=np.float32)
    figures = {"faces": len(mesh.F), "width": camera.width, "height": camera.height, "supersample": k,
               "coverage": round(float(covered.mean()), 6) if covered.size else 0.0,
               "filter": filter + (f":{probes}" if filter == "anisotropic" else ""), "perspective": perspective,
               "texture": texture if isinstance(texture, str) or texture is None else "picture",
               "textures_sampled": [], "shadows": shadows, "environment": env is not None, "unlit": unlit}
    if not covered.any():
        return _finish(linear, lod_map, lit_map, frags.face, figures, k)

    face = frags.face[covered]
    P, _, _ = frags.interpolate(mesh.V, mesh.F, covered, derivatives=False)
    Vd = unit_rows(eye - P)
    N, Ng, Nc, FNc = _normals(mesh, frags, covered)
    back = np.einsum("ij,ij->i", Ng, Vd) < 0
    N[back], Ng[back] = -N[back], -Ng[back]
    fm = mesh.face_materials[face]
    n = len(face)
    base = np.ones((n, 3))
    metallic, roughness, occlusion = np.zeros(n), np.ones(n), np.ones(n)
    emissive = np.zeros((n, 3))
    lods = np.full(n, np.nan)
    textures = textures if textures is not None else TextureCache()
    sampled = set()
    materials = mesh.materials or (None,)
    for mi, material in enumerate(materials):
        rows = np.flatnonzero(fm == mi) if mesh.materials else np.arange(n)
        if not len(rows):
            continue
        sub = np.zeros_like(covered)
        sub_idx = np.flatnonzero(covered.ravel())[rows]
        sub.flat[sub_idx] = True

        def slot(image, kind, index=None, material=material, sub=sub):
            """Samples of a texture slot at ``rows`` (None when the slot cannot be mapped)."""
            index = (material.texcoord if material is not None else 0) if index is None else index
            if image is None or index >= len(mesh.uv_sets):
                return None
            sampler = material.sampler if material is not None else Sampler()
            uv, J = _uv_at(mesh, frags, sub, index, material, k)
            values, lod = lookup(textures.get(image, sampler, kind), uv, J, filter, probes)
            sampled.add(kind if kind != "colour" else "base_color")
            return values, lod

        if material is not None:
            base[rows] = np.asarray(material.base_color[:3])
            metallic[rows], roughness[rows] = material.metallic, material.roughness
            emissive[rows] = np.asarray(material.emissive)
        colour_image = generated if generated is not None else (
            material.texture if material is not None and texture == "own" else None)
        got = slot(colour_image, "colour", uv_set if generated is not None and uv_set is not None else None)
        if got is not None:
            values, lod = got
            bad = ~np.isfinite(values[:, :3]).all(axis=1)
            tex = np.where(bad[:, None], _MISSING, values[:, :3])
            base[rows] = tex if generated is not None else base[rows] * tex
            lods[rows] = lod
        if material is None or texture != "own":
            continue
        if (got := slot(material.metallic_roughness_texture, "data")) is not None:
            values = np.nan_to_num(got[0], nan=1.0)
            roughness[rows] *= values[:, 1]
            metallic[rows] *= values[:, 2]
        if (got := slot(material.occlusion_texture, "data")) is not None:
            occlusion[rows] = 1 + material.occlusion_strength * (np.nan_to_num(got[0][:, 0], nan=1.0) - 1)
        if (got := slot(material.emissive_texture, "colour")) is not None:
            emissive[rows] *= np.nan_to_num(got[0][:, :3])
        if material.normal_texture is not None and material.texcoord < len(mesh.uv_sets):
            got = slot(material.normal_texture, "normal")
            N[rows] = _mapped_normals(mesh, frags, sub, material, got[0], N[rows], Nc, FNc, back[rows])
    if mirror:
        base[:], metallic[:], roughness[:] = 0.95, 1.0, 0.0
    figures["textures_sampled"] = sorted(sampled)
    if np.isfinite(lods).any():
        figures["mean_lod"] = round(float(np.nanmean(lods)), 4)
    lod_map[covered] = lods
    if unlit:
        colour = base
    else:
        lit = shadow_map(mesh.V, mesh.F, L, shadow_size).lit(P, N, L) if shadows else np.ones(n)
        lit_map[covered] = lit
        colour = blinn_phong(base, metallic, roughness, N, L, Vd, lit, occlusion) + emissive
        if env is not None:
            R = 2 * np.einsum("ij,ij->i", N, Vd)[:, None] * N - Vd
            F0 = 0.04 + (base - 0.04) * metallic[:, None]
            weight = schlick(F0, np.einsum("ij,ij->i", N, Vd)) * ((1 - roughness) ** 2)[:, None]
            colour = colour * (1 - weight) + weight * env.sample(R, lod=roughness * (env.levels - 1))
    linear[covered] = colour
    return _finish(linear, lod_map, lit_map, frags.face, figures, k)


def _mapped_normals(mesh, frags, sub, material, decoded, N, Nc, FNc, back):
    """Shading normals bent by a tangent-space normal map: ``n' = T x + B y + N z``
    with ``B = w (N x T)`` (MikkTSpace frames of the material's UV set)."""
    from ..texture.tangents import mikktspace

    uvs = mesh.uv(material.texcoord)
    T, FT = mikktspace(mesh.V, mesh.F, Nc, FNc, uvs.UV, uvs.FUV)
    t, _, _ = frags.interpolate(T, FT, sub, derivatives=False)
    tan = unit_rows(t[:, :3] - np.einsum("ij,ij->i", t[:, :3], N)[:, None] * N)
    w = np.where(t[:, 3] < 0, -1.0, 1.0)
    tan[back] = -tan[back]  # the frame seen from behind: both N and T flip, B keeps its sense
    B = w[:, None] * np.cross(N, tan)
    d = np.nan_to_num(decoded[:, :3], nan=0.0)
    d[:, :2] *= material.normal_scale
    bent = unit_rows(tan * d[:, :1] + B * d[:, 1:2] + N * d[:, 2:3])
    return np.where(np.any(bent != 0, axis=1)[:, None], bent, N)


def _finish(linear, lod_map, lit_map, face, figures, k) -> Rendered:
    from ..texture.mips import linear_to_srgb

    H, W = linear.shape[:2]
    if k > 1:
        linear = linear.reshape(H // k, k, W // k, k, 3).mean(axis=(1, 3))
    image = np.round(linear_to_srgb(linear) * 255).astype(np.uint8)
    return Rendered(image, linear, lod_map, lit_map, face, figures)


def contact_sheet(images: list[np.ndarray], columns: int | None = None) -> np.ndarray:
    """Pictures of one size side by side, ``columns`` per row (default ⌈√n⌉)."""
    columns = columns or math.ceil(math.sqrt(len(images)))
    rows = math.ceil(len(images) / columns)
    h, w, c = images[0].shape
    sheet = np.full((rows * h, columns * w, c), 64, dtype=np.uint8)
    for i, im in enumerate(images):
        r, col = divmod(i, columns)
        sheet[r * h:(r + 1) * h, col * w:(col + 1) * w] = im
    return sheet
