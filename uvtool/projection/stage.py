"""``project(mesh, method)``: the projection stage at mesh level, with its report."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import MeshDataError
from ..geometry import DEGENERATE_AREA, ZERO_UV_AREA, bbox_diagonal, double_areas, used_uv_bounds
from ..mesh import Mesh
from ..seams import seam_stats
from ..connectivity import Topology, topology
from ..threads import side_thread
from . import methods
from .assign import assign_uvs

__all__ = ["PROJECT_SCHEMA_VERSION", "DEFAULT_AXIS", "Projected", "project", "uv_report"]

PROJECT_SCHEMA_VERSION = "1.0"
DEFAULT_AXIS = {"planar": "auto", "spherical": "y", "cylindrical": "auto"}


@dataclass(frozen=True)
class Projected:
    """The result of :func:`project`.

    Attributes
    ----------
    mesh : Mesh
        The input with UV set ``report["uv_set"]`` replaced (or appended).
    projection : methods.Projection
        The raw projection (UVs before ``fit``/``transform``, parameters used).
    report : dict
        JSON-ready; schema ``uvtool schema project`` (without ``output``,
        which the CLI adds).
    """

    mesh: Mesh
    projection: methods.Projection
    report: dict


def project(mesh: Mesh, method: str, *, uv_set: int = 0, fit: bool = False, transform: np.ndarray | None = None,
            as_extension: bool = False, split: bool = True, input_name: str | None = None, **params) -> Projected:
    """Compute UVs of ``mesh`` by a geometric projection.

    Parameters
    ----------
    mesh : Mesh
    method : str
        One of :data:`uvtool.projection.METHODS`: planar, projective,
        spherical, cylindrical, cubemap, box.
    uv_set : int
        UV set to write; ``len(mesh.uv_sets)`` appends one.
    fit : bool
        Map the UVs into [0,1]^2 keeping the aspect ratio.
    transform : (3, 3) float64, optional
        Texture-space matrix applied after ``fit``
        (:func:`uvtool.transforms.parse_transform` reads the CLI's text form).
    as_extension : bool
        Store ``transform`` as KHR_texture_transform instead of in the UVs.
    split : bool
        Give corners on either side of a cut their own UVs (False: the raw
        per-vertex map, whose wrap-around faces fold).
    input_name : str, optional
        What the report names as ``input`` (default: the mesh's source).
    **params
        The method's own parameters: ``axis``, ``up`` (planar, projective);
        ``center``, ``axis`` (spherical, cylindrical); ``center``,
        ``layout``, ``inset`` (cubemap); ``eye``, ``target``, ``fov``,
        ``aspect`` (projective). See :mod:`uvtool.projection.methods`.

    Returns
    -------
    Projected

    Examples
    --------
    >>> out = project(mesh, "cubemap", layout="cross")
    >>> out.report["seam_edges"], out.mesh.uv_sets[0].UV.shape
    """
    V, F = mesh.V, mesh.F
    params = dict(params)
    if method in DEFAULT_AXIS and params.get("axis") is None:
        params["axis"] = DEFAULT_AXIS[method]
    if method in ("spherical", "cylindrical", "cubemap", "box"):
        params["split"] = split
    if method == "projective" and (params.get("eye") is None or params.get("target") is None):
        raise MeshDataError("the projective method needs an eye and a target point")
    fn = {"planar": methods.planar, "projective": methods.projective, "spherical": methods.spherical,
          "cylindrical": methods.cylindrical, "cubemap": methods.cubemap, "box": methods.box}.get(method)
    if fn is None:
        raise MeshDataError(f"unknown projection {method!r} (one of: {', '.join(methods.METHODS)})")
    if method == "projective" and params.get("up") is None:
        params["up"] = "y"
    if not len(F):
        raise MeshDataError("the mesh has no faces: there is nothing to project")
    with side_thread() as side:  # the topology (the report's) does not depend on the UVs: beside the projection
        topo = side.submit(topology, mesh)
        p = fn(V, F, **params)
        out = assign_uvs(mesh, p.uv, index=uv_set, fit=fit, transform=transform, as_extension=as_extension)
        topo = topo.result()
    report = {
        "schema_version": PROJECT_SCHEMA_VERSION,
        "input": input_name or mesh.source or mesh.name,
        "method": method,
        "params": p.params,
        "uv_set": uv_set,
        **uv_report(out, uv_set, topo),
        "behind_camera": p.behind_camera,
        "outside_image": p.outside_image,
        "pole_corners": p.pole_corners,
        "overhang_faces": p.overhang_faces,
        "behind_cube_face": p.behind_cube_face,
        "pierced_faces": p.pierced_faces,
        "notes": list(p.notes),
    }
    return Projected(out, p, report)


def uv_report(mesh: Mesh, index: int = 0, topo: Topology | None = None) -> dict:
    """Counts that tell whether a UV set is usable, JSON-ready.

    Returns
    -------
    dict
        The :func:`uvtool.seams.seam_stats` fields, plus ``folded_faces``
        (non-degenerate faces whose signed UV area is negative beyond the
        zero-area tolerance: the map reverses them), ``zero_area_uv_faces``
        (non-degenerate faces collapsed in UV; a triangle across a
        wrap-around cut folds), and ``bounds`` ``{min, max,
        inside_unit_square}``; tolerances as in :mod:`uvtool.geometry`.
    """
    uv = mesh.uv(index)
    with side_thread() as side:  # the face counts beside the seams' (neither needs the other)
        faces = side.submit(_face_counts, mesh, uv)
        seams = seam_stats(topo or topology(mesh), uv)
        folded, zero, (lo, hi, inside) = faces.result()
    return {
        **seams,
        "folded_faces": folded,
        "zero_area_uv_faces": zero,
        "bounds": {"min": lo.tolist(), "max": hi.tolist(), "inside_unit_square": inside},
    }


def _face_counts(mesh: Mesh, uv) -> tuple[int, int, tuple]:
    """:func:`uv_report`'s folded and zero-area faces, and the used UVs' bounds."""
    real = double_areas(mesh.V, mesh.F) > 2 * DEGENERATE_AREA * bbox_diagonal(mesh.V) ** 2
    signed = double_areas(uv.UV, uv.FUV)
    lo, hi, inside = used_uv_bounds(uv.UV, uv.FUV)
    zero = np.abs(signed) <= 2 * ZERO_UV_AREA * float(np.hypot(*(hi - lo))) ** 2
    return int(np.count_nonzero(real & ~zero & (signed < 0))), int(np.count_nonzero(real & zero)), (lo, hi, inside)
