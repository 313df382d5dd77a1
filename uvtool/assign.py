"""Putting a computed UV set into a mesh: ``--fit``, ``--transform`` (applied to
the UVs or stored as KHR_texture_transform), and the UV report shared by the
projection and unwrapping commands."""

from __future__ import annotations

import dataclasses

import numpy as np

from .errors import MeshDataError
from .mesh import Mesh, UVSet
from .seams import seam_stats
from .topology import double_areas
from .transforms import apply_matrix, as_texture_transform, fit_matrix

__all__ = ["assign_uvs", "uv_report"]


def assign_uvs(
    mesh: Mesh,
    uv: UVSet,
    index: int = 0,
    fit: bool = False,
    transform: np.ndarray | None = None,
    as_extension: bool = False,
) -> Mesh:
    """A copy of ``mesh`` whose UV set ``index`` is ``uv``.

    Parameters
    ----------
    mesh : Mesh
    uv : UVSet
        With ``uv.FUV.shape == mesh.F.shape``.
    index : int
        UV set to replace; ``len(mesh.uv_sets)`` appends a set.
    fit : bool
        First map the UVs into [0,1]^2 keeping the aspect ratio.
    transform : (3, 3) float64, optional
        Then apply this matrix (uvtool UV space, bottom-left origin).
    as_extension : bool
        Store ``transform`` as KHR_texture_transform on every textured
        material instead of changing the UVs (``fit`` still changes them).

    Raises
    ------
    MeshDataError
        If ``index`` skips a set, or ``as_extension`` is asked for a mesh with
        no texture or a matrix KHR_texture_transform cannot hold.
    """
    if not 0 <= index <= len(mesh.uv_sets):
        raise MeshDataError(f"cannot write UV set {index}: the mesh has {len(mesh.uv_sets)} UV set(s)")
    UV = uv.UV
    if fit:
        UV = apply_matrix(UV, fit_matrix(UV[np.unique(uv.FUV)]))
    materials = mesh.materials
    if transform is not None:
        if as_extension:
            if not any(m.texture is not None for m in materials):
                raise MeshDataError("--as-extension needs a textured material (give --texture)")
            t = as_texture_transform(transform)
            materials = tuple(
                dataclasses.replace(m, transform=t, texcoord=index) if m.texture is not None else m for m in materials
            )
        else:
            UV = apply_matrix(UV, transform)
    sets = list(mesh.uv_sets)
    new = UVSet(UV, uv.FUV)
    if index == len(sets):
        sets.append(new)
    else:
        sets[index] = new
    return mesh.replace(uv_sets=tuple(sets), materials=materials)


def uv_report(mesh: Mesh, index: int = 0) -> dict:
    """Counts that tell whether a UV set is usable, JSON-ready.

    Returns
    -------
    dict
        The :func:`uvtool.seams.seam_stats` fields, plus ``folded_faces``
        (faces with positive 3D area whose signed UV area is negative: the map
        reverses them), ``zero_area_uv_faces`` (positive 3D area, zero UV
        area; a triangle across a wrap-around cut folds), and ``bounds``
        ``{min, max, inside_unit_square}``.
    """
    uv = mesh.uv(index)
    area3 = double_areas(mesh.V, mesh.F)
    diag = float(np.linalg.norm(mesh.V.max(0) - mesh.V.min(0))) or 1.0
    real = area3 > 1e-12 * diag**2
    signed = double_areas(uv.UV, uv.FUV)
    used = uv.UV[np.unique(uv.FUV)]
    lo, hi = used.min(axis=0), used.max(axis=0)
    uv_scale = float((hi - lo).max()) or 1.0
    return {
        **seam_stats(mesh.V, mesh.F, uv.UV, uv.FUV),
        "folded_faces": int(np.count_nonzero(real & (signed < -1e-14 * uv_scale**2))),
        "zero_area_uv_faces": int(np.count_nonzero(real & (np.abs(signed) <= 1e-14 * uv_scale**2))),
        "bounds": {"min": lo.tolist(), "max": hi.tolist(), "inside_unit_square": bool((lo >= 0).all() and (hi <= 1).all())},
    }
