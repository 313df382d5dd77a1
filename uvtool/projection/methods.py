"""Texture coordinates computed from the geometry: planar, projective,
spherical, cylindrical, cubemap and box projections.

Every method returns a :class:`Projection` holding a corner-based
:class:`~uvtool.mesh.UVSet`. Where a map is discontinuous (the wrap-around
meridian of spherical and cylindrical maps, the edges between cube faces)
the corners on either side get their own UV entries, so no triangle spans a
cut: that is the vertex duplication along seams (``len(UV)`` exceeds the
number of vertices by the duplicated ones). ``split=False`` gives the raw
per-vertex map (``FUV == F``), whose wrap-around triangles fold.

Frames come from :mod:`uvtool.frames`; ``y`` is up by default (glTF's
convention). Maps are orientation-preserving on outward-facing surfaces.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .cubemap import behind_face, face_coords, face_of, layout_uv
from ..errors import MeshDataError
from ..geometry import used_vertices
from .frames import center_of, default_up, frame, parse_axis, principal_axes, scale_of
from ..mesh import UVSet
from ..geometry import cross_normals

__all__ = [
    "METHODS",
    "Projection",
    "planar",
    "projective",
    "spherical",
    "cylindrical",
    "cubemap",
    "box",
]

METHODS = ("planar", "projective", "spherical", "cylindrical", "cubemap", "box")


@dataclass(frozen=True)
class Projection:
    """A projected UV set and what happened on the way.

    Attributes
    ----------
    uv : UVSet
    params : dict
        The parameters actually used (axes resolved, centre filled in), JSON-ready.
    behind_camera : int
        Projective only: faces with a corner at or behind the camera plane.
    outside_image : int
        Projective only: faces with a corner outside the image ([0,1]^2).
    pole_corners : int
        Spherical/cylindrical: corners on the axis given their face's longitude.
    overhang_faces : int
        Cubemap: faces with a corner outside their face's cell (triangles that
        cross a cube edge; padding absorbs small overhangs).
    behind_cube_face : int
        Cubemap: faces with a corner at or behind the plane of their cube face
        (a right angle or more from its axis, seen from the centre), which no
        projection on that face reaches; those corners are clamped to the
        cell's border (without the clamp they land ~1e11 cells away).
    pierced_faces : int
        Spherical/cylindrical: faces the axis passes through inside (not at a
        corner). Their corners' longitudes span a whole turn, so no seam split
        can unfold them: they stay folded or stretched around the pole.
    notes : tuple of str
        Fallbacks taken, in words.
    """

    uv: UVSet
    params: dict
    behind_camera: int = 0
    outside_image: int = 0
    pole_corners: int = 0
    overhang_faces: int = 0
    behind_cube_face: int = 0
    pierced_faces: int = 0
    notes: tuple[str, ...] = field(default=())


# -- planar & box -----------------------------------------------------------------


def planar(V: np.ndarray, F: np.ndarray, axis="z", up=None) -> Projection:
    """Orthographic projection along ``axis`` onto the plane through the origin.

    Parameters
    ----------
    V : (n, 3) float64
    F : (m, 3) int64
    axis : str or (3,) array_like
        Viewing direction towards the viewer (``'z'``: seen from +z), or
        ``'auto'``: the normal of the best-fit plane (least-variance principal
        axis), signed so that most of the surface area faces the viewer.
    up : (3,) array_like, optional
        Direction that becomes +v; default :func:`default_up` (for ``auto``:
        u runs along the plane's longest extent).

    Returns
    -------
    Projection
        ``UV = (p . e1, p . e2)`` in world units (a similarity of the plane:
        a flat mesh keeps its shape and size); use ``fit_unit_square`` to
        normalise.
    """
    notes = []
    if isinstance(axis, str) and axis.lower() == "auto":
        _, var, axes = principal_axes(V, F)
        a = axes[:, 0]
        n = cross_normals(V, F).sum(axis=0)
        if n @ a < 0:
            a = -a
        if up is None:
            up = axes[:, 2] if var[2] > var[1] * (1 + 1e-9) else None
            if up is not None:
                up = np.cross(a, up)  # v across the longest extent, u along it
        axis_label = "auto"
    else:
        a = parse_axis(axis)
        axis_label = axis if isinstance(axis, str) else a.tolist()
    upv = default_up(a) if up is None else parse_axis(up, "up")
    e1, e2 = frame(a, upv)
    UV = np.column_stack([V @ e1, V @ e2])
    return Projection(UVSet(UV, F), {"axis": axis_label, "normal": a.tolist(), "u": e1.tolist(), "v": e2.tolist()},
                      notes=tuple(notes))


# Box sides in cube-face order +X, -X, +Y, -Y, +Z, -Z, and their planar frames.
_BOX_AXIS = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)
_BOX_FRAMES = [frame(a, default_up(a)) for a in _BOX_AXIS]


def box(V: np.ndarray, F: np.ndarray, split: bool = True) -> Projection:
    """Box (tri-planar) projection: each triangle is projected along the signed
    dominant axis of its normal, in world units.

    Each of the six directions uses the planar frame whose u x v faces outward
    (+X, -X, +Z, -Z: v = +y; +Y: v = -z; -Y: v = +z), so no side is mirrored.
    Zero-area faces (no normal) count as +X. With ``split``, a vertex gets
    one UV per box side its triangles use; without, each vertex is projected
    along the dominant axis of its area-weighted normal.
    """
    fn = cross_normals(V, F)
    side = face_of(fn)
    e1 = np.array([f[0] for f in _BOX_FRAMES])
    e2 = np.array([f[1] for f in _BOX_FRAMES])
    if not split:
        vn = np.column_stack([np.bincount(F.ravel(), weights=np.repeat(fn[:, k], 3), minlength=len(V)) for k in range(3)])
        vside = face_of(vn)
        UV = np.column_stack([np.einsum("ij,ij->i", V, e1[vside]), np.einsum("ij,ij->i", V, e2[vside])])
        return Projection(UVSet(UV, F), {"split": False})
    corner_side = np.repeat(side, 3)
    P = V[F.ravel()]
    uv = np.column_stack([np.einsum("ij,ij->i", P, e1[corner_side]), np.einsum("ij,ij->i", P, e2[corner_side])])
    UV, FUV = _dedupe_corners(F, uv, corner_side, 6)
    return Projection(UVSet(UV, FUV), {"split": True})


def _dedupe_corners(F: np.ndarray, corner_uv, tag: np.ndarray, n_tags: int):
    """One UV entry per distinct corner key ``(vertex, tag)``, with ``0 <= tag < n_tags``.

    ``corner_uv`` is (3m, 2), or a pair of (3m,) columns. Corners that share a
    key must share their UV (the caller guarantees it). A dense table of
    ``n * n_tags`` slots marks the keys in use, so this is O(n + m) with no
    sort. Returns ``UV`` (k, 2) and ``FUV`` (m, 3).
    """
    key = F.ravel() * n_tags + tag
    mark = np.zeros(int(F.max()) * n_tags + n_tags if F.size else 0, dtype=bool)
    mark[key] = True
    index = np.cumsum(mark) - 1
    FUV = index[key]
    UV = np.empty((int(index[-1]) + 1 if len(index) else 0, 2))
    for j in range(2):  # a column at a time: scattering (k, 2) rows is 2x slower
        column = np.empty(len(UV))
        column[FUV] = corner_uv[j] if isinstance(corner_uv, tuple) else corner_uv[:, j]
        UV[:, j] = column
    return UV, FUV.reshape(F.shape)


# -- spherical & cylindrical -----------------------------------------------------


_PIERCED_NOTE = ("{} face(s) are pierced by the axis: their u spans a whole turn and no seam split can unfold "
                 "them (put a vertex on the axis, or move the axis)")


def _longitude(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """u in [0, 1): (atan2(y, x) + pi) / 2pi; the cut is at direction -e1 (x < 0, y = 0)."""
    u = (np.arctan2(y, x) + np.pi) / (2 * np.pi)
    u[u >= 1.0] = 0.0
    return u


def _wrap_split(F: np.ndarray, u: np.ndarray, v: np.ndarray, pole: np.ndarray, split: bool):
    """Corner UVs for a periodic u: shift the near side of cut-spanning faces by
    one period, and give pole corners their face's mean longitude.

    Returns UV (k, 2), FUV (m, 3) and the number of pole corners.

    Corner keys are ``2 * vertex + shifted`` for ordinary corners (UV
    ``(u + shifted, v)`` of the vertex) and one key each past ``2 n`` for pole
    corners; the UV table is built from the keys in use, so apart from the
    faces at a pole nothing of size (m, 3) but the keys is materialised.
    """
    if not split:
        return np.column_stack([u, v]), F, 0
    m, n = len(F), int(F.max()) + 1 if F.size else 0
    uc = [u[F[:, j]] for j in range(3)]  # one (m,) array per corner: 3-4x faster than (m, 3) reductions
    spans = (np.maximum(np.maximum(uc[0], uc[1]), uc[2]) - np.minimum(np.minimum(uc[0], uc[1]), uc[2])) > 0.5
    at_pole = np.flatnonzero(pole[F[:, 0]] | pole[F[:, 1]] | pole[F[:, 2]])
    if len(at_pole):  # the span of a face at a pole is that of its other corners
        pu, pp = u[F[at_pole]], pole[F[at_pole]]
        spans[at_pole] = (np.where(pp, -np.inf, pu).max(axis=1) - np.where(pp, np.inf, pu).min(axis=1)) > 0.5
    key = np.empty((m, 3), dtype=np.int64)
    for j in range(3):
        np.add(2 * F[:, j], spans & (uc[j] < 0.5), out=key[:, j])
    pole_u = np.zeros(0)
    if len(at_pole):
        pp = pole[F[at_pole]]
        shifted = key[at_pole] & 1
        pu = u[F[at_pole]] + shifted
        # Pole corners: circular mean of the face's other corners (plain mean after the shift).
        n_reg = (~pp).sum(axis=1)
        mean_u = np.where(n_reg > 0, np.where(pp, 0.0, pu).sum(axis=1) / np.maximum(n_reg, 1), 0.5)
        rows, cols = np.nonzero(pp)
        key[at_pole[rows], cols] = 2 * n + np.arange(len(rows))
        pole_u = mean_u[rows]
        pole_vertex = F[at_pole[rows], cols]
    mark = np.zeros(2 * n + len(pole_u), dtype=bool)
    mark[key.ravel()] = True
    index = np.cumsum(mark) - 1
    FUV = index[key]
    slots = np.flatnonzero(mark)
    ordinary = slots[slots < 2 * n]
    UV = np.empty((len(slots), 2))
    UV[:len(ordinary), 0] = u[ordinary >> 1] + (ordinary & 1)
    UV[:len(ordinary), 1] = v[ordinary >> 1]
    if len(pole_u):
        UV[len(ordinary):, 0] = pole_u
        UV[len(ordinary):, 1] = v[pole_vertex]
    return UV, FUV, len(pole_u)


def _pierced(x: np.ndarray, y: np.ndarray, F: np.ndarray, pole: np.ndarray) -> int:
    """Faces whose projection onto the plane across the axis (coordinates ``x``, ``y``)
    holds the axis strictly inside: the three corners turn around it in one sense
    (no corner on the axis)."""
    X = [x[F[:, j]] for j in range(3)]
    Y = [y[F[:, j]] for j in range(3)]
    cross = [X[j] * Y[(j + 1) % 3] - Y[j] * X[(j + 1) % 3] for j in range(3)]  # corner j to j+1, seen from the axis
    ccw = (cross[0] > 0) & (cross[1] > 0) & (cross[2] > 0)
    cw = (cross[0] < 0) & (cross[1] < 0) & (cross[2] < 0)
    on_axis = pole[F[:, 0]] | pole[F[:, 1]] | pole[F[:, 2]]
    return int(np.count_nonzero((ccw | cw) & ~on_axis))


def _radial(V, F, center, axis):
    a = parse_axis(axis)
    c = center_of(V, F, center)
    d = V - c
    h = d @ a
    r = np.linalg.norm(d - h[:, None] * a, axis=1)
    return a, c, d, h, r


def spherical(V: np.ndarray, F: np.ndarray, center=None, axis="y", split: bool = True) -> Projection:
    """Longitude/latitude (equirectangular) map about ``center`` and ``axis``.

    ``u = (longitude + pi) / 2pi`` in [0, 1] (the cut is the half-plane through
    ``-e1``), ``v = (latitude + pi/2) / pi`` with latitude
    ``asin(d . axis / |d|)``: v = 0 at the south pole, 1 at the north pole.
    Vertices on the axis are poles (longitude undefined): with ``split``,
    each pole corner gets its own UV at its face's mean longitude.

    Raises
    ------
    MeshDataError
        If every vertex lies on the axis or at the centre.
    """
    a, c, d, h, r = _radial(V, F, center, axis)
    scale = scale_of(V)
    dist = np.linalg.norm(d, axis=1)
    used = used_vertices(F, len(V))
    if np.all(r[used] <= 1e-12 * scale):
        raise MeshDataError("every vertex lies on the axis: a spherical map is undefined (move the centre or change the axis)")
    e1, e2 = frame(a)
    x, y = d @ e1, d @ e2
    u = _longitude(x, y)
    lat = np.arcsin(np.clip(np.divide(h, dist, out=np.zeros_like(h), where=dist > 0), -1.0, 1.0))
    v = lat / np.pi + 0.5
    pole = r <= 1e-9 * scale
    UV, FUV, poles = _wrap_split(F, u, v, pole, split)
    notes = []
    if np.any(dist[used] <= 1e-12 * scale):
        notes.append("a vertex lies at the centre: it is mapped to the equator (v = 0.5)")
    pierced = _pierced(x, y, F, pole)
    if pierced:
        notes.append(_PIERCED_NOTE.format(pierced))
    params = {"center": c.tolist(), "axis": a.tolist(), "u_zero_direction": (-e1).tolist(), "split": split}
    return Projection(UVSet(UV, FUV), params, pole_corners=poles, pierced_faces=pierced, notes=tuple(notes))


def cylindrical(V: np.ndarray, F: np.ndarray, center=None, axis="auto", split: bool = True) -> Projection:
    """Angle and height about an axis.

    ``u = (angle + pi) / 2pi`` in [0, 1]; ``v = (height - min height) / (2 pi R)``
    with ``R`` the median distance of the vertices from the axis, so a cylinder
    of radius R maps conformally (a square stays square); scale with
    ``--transform`` or ``--fit`` for another range.

    ``axis='auto'``: the principal axis of largest variance (a cylinder's axis
    when it is taller than about 2.4 radii); give the axis for squat shapes.
    """
    notes = []
    if isinstance(axis, str) and axis.lower() == "auto":
        _, var, axes = principal_axes(V, F)
        axis = axes[:, 2]
        if var[2] < var[1] * 1.01:
            notes.append("the two largest principal variances are equal: the auto axis is ambiguous; give an axis")
    a, c, d, h, r = _radial(V, F, center, axis)
    scale = scale_of(V)
    used = used_vertices(F, len(V))
    R = float(np.median(r[used]))
    if R <= 1e-12 * scale:
        raise MeshDataError("the vertices lie on the axis: a cylindrical map is undefined (give another axis)")
    e1, e2 = frame(a)
    x, y = d @ e1, d @ e2
    u = _longitude(x, y)
    v = (h - h[used].min()) / (2 * np.pi * R)
    pole = r <= 1e-9 * scale
    UV, FUV, poles = _wrap_split(F, u, v, pole, split)
    pierced = _pierced(x, y, F, pole)
    if pierced:
        notes.append(_PIERCED_NOTE.format(pierced))
    params = {"center": c.tolist(), "axis": a.tolist(), "radius": R, "u_zero_direction": (-e1).tolist(), "split": split}
    return Projection(UVSet(UV, FUV), params, pole_corners=poles, pierced_faces=pierced, notes=tuple(notes))


# -- cubemap ----------------------------------------------------------------------


def cubemap(
    V: np.ndarray, F: np.ndarray, center=None, layout: str = "3x2", inset: float = 0.0, split: bool = True
) -> Projection:
    """Cube-map projection in the OpenGL face convention (:mod:`uvtool.cubemap`).

    Each triangle takes the face of the major axis of the direction from the
    centre to its centroid; its corners are projected on that face and the six
    faces are placed in ``layout`` with ``inset`` (padding) inside every cell,
    exactly as the OpenGL lookup places them (so a cube-map texture lines up);
    corners of triangles that cross a cube edge overhang their cell, counted
    in ``overhang_faces``.
    With ``split``, a vertex gets one UV per cube face its triangles use;
    without, each vertex uses its own direction's face (triangles across cube
    faces then fold).
    """
    c = center_of(V, F, center)
    d = V - c
    if not split:
        dv = np.where((d != 0).any(axis=1)[:, None], d, [1.0, 0.0, 0.0])
        fv = face_of(dv)
        UV = layout_uv(fv, face_coords(dv, fv), layout, inset)
        return Projection(UVSet(UV, F), {"center": c.tolist(), "layout": layout, "split": False})
    centroid = d[F[:, 0]] + d[F[:, 1]] + d[F[:, 2]]  # 3x the centroid: only its direction matters
    centroid[~(centroid != 0).any(axis=1)] = [1.0, 0.0, 0.0]
    face = face_of(centroid)
    corner_face = np.repeat(face, 3)
    D = d[F.ravel()]
    st = face_coords(D, corner_face)
    behind = behind_face(D, corner_face)
    st[behind] = np.clip(st[behind], 0.0, 1.0)  # no projection reaches them: to the cell's border, bounded
    corner_uv = layout_uv(corner_face, st, layout, inset)
    UV, FUV = _dedupe_corners(F, corner_uv, corner_face, 6)
    overhang = int(np.count_nonzero(((st < 0) | (st > 1)).any(axis=1).reshape(-1, 3).any(axis=1)))
    behind_faces = int(np.count_nonzero(behind.reshape(-1, 3).any(axis=1)))
    notes = (f"{behind_faces} face(s) reach a right angle or more from their cube face's axis (seen from the centre, "
             "they span more than a cube face can show): their corners there are clamped to the cell's border; "
             "move the centre, or subdivide them",) if behind_faces else ()
    return Projection(UVSet(UV, FUV), {"center": c.tolist(), "layout": layout, "split": True}, overhang_faces=overhang,
                      behind_cube_face=behind_faces, notes=notes)


# -- projective -------------------------------------------------------------------


def projective(
    V: np.ndarray, F: np.ndarray, eye, target, up=(0.0, 1.0, 0.0), fov: float = 60.0, aspect: float = 1.0
) -> Projection:
    """Perspective projection from a camera: UV = image coordinates in [0,1]^2.

    The camera at ``eye`` looks at ``target`` with ``up`` as the image's up and
    a vertical field of view ``fov`` (degrees), image width/height ``aspect``.
    A point at camera-space ``(x, y, z)`` (z: depth along the view direction)
    maps to ``u = (x / (z tan(fov/2) aspect) + 1) / 2``,
    ``v = (y / (z tan(fov/2)) + 1) / 2``.

    Vertices at or behind the camera plane (depth <= 1e-9 of the scene size)
    cannot be projected: they are projected at that minimum depth and clamped
    to [0,1]^2, and their faces are counted in ``behind_camera``. UVs are always
    finite.
    """
    eye = np.asarray(eye, dtype=np.float64).ravel()
    target = np.asarray(target, dtype=np.float64).ravel()
    if eye.shape != (3,) or target.shape != (3,) or not (np.isfinite(eye).all() and np.isfinite(target).all()):
        raise MeshDataError("eye and target must be three finite numbers each")
    if not 0.0 < fov < 180.0 or not math.isfinite(fov):
        raise MeshDataError(f"fov must be between 0 and 180 degrees, got {fov}")
    if not aspect > 0 or not math.isfinite(aspect):
        raise MeshDataError(f"aspect must be positive, got {aspect}")
    fwd = target - eye
    if np.linalg.norm(fwd) == 0:
        raise MeshDataError("eye and target are the same point")
    fwd /= np.linalg.norm(fwd)
    right, true_up = frame(-fwd, parse_axis(up, "up"))
    d = V - eye
    x, y, z = d @ right, d @ true_up, d @ fwd
    near = 1e-9 * max(scale_of(V), float(np.linalg.norm(target - eye)))
    behind_v = z <= near
    zc = np.maximum(z, near)
    tan = math.tan(math.radians(fov) / 2)
    u = (x / (zc * tan * aspect) + 1) / 2
    v = (y / (zc * tan) + 1) / 2
    u = np.where(behind_v, np.clip(u, 0, 1), u)
    v = np.where(behind_v, np.clip(v, 0, 1), v)
    UV = np.column_stack([u, v])
    behind = int(np.count_nonzero(behind_v[F].any(axis=1)))
    outside_v = (u < 0) | (u > 1) | (v < 0) | (v > 1)
    outside = int(np.count_nonzero(outside_v[F].any(axis=1)))
    notes = ()
    if behind:
        notes = (f"{behind} face(s) have a corner at or behind the camera; their UVs are clamped to the image border",)
    params = {"eye": eye.tolist(), "target": target.tolist(), "up": true_up.tolist(), "fov": fov, "aspect": aspect}
    return Projection(UVSet(UV, F), params, behind_camera=behind, outside_image=outside, notes=notes)
