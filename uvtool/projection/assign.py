"""Putting a projected UV set into a mesh: ``fit`` into the unit square and a
texture ``transform`` (applied to the UVs or stored as KHR_texture_transform)."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import MeshDataError
from ..mesh import Mesh, UVSet
from ..transforms import apply_matrix, as_texture_transform, fit_matrix

__all__ = ["assign_uvs"]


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
    UV = uv.UV
    if fit:
        UV = apply_matrix(UV, fit_matrix(UV[np.unique(uv.FUV)]))
    materials = mesh.materials
    if transform is not None:
        if as_extension:
            if not any(m.texture is not None for m in materials):
                raise MeshDataError("storing the transform as KHR_texture_transform needs a textured material")
            t = as_texture_transform(transform)
            materials = tuple(
                dataclasses.replace(m, transform=t, texcoord=index) if m.texture is not None else m for m in materials
            )
        else:
            UV = apply_matrix(UV, transform)
    return mesh.replace(materials=materials).with_uv_set(UVSet(UV, uv.FUV), index)
