"""``unwrap(mesh, method)`` and ``repack(mesh)``: the unwrap stage at mesh level.

Both return the mesh with its new UV set and the ``uvtool analyze`` report of
that UV set, with the stage's own figures under ``unwrap`` (or ``pack``): the
report of an unwrap *is* an analyze report, extended by composition.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from typing import TYPE_CHECKING

from ..errors import MeshDataError
from ..heap import release_free_memory
from ..geometry import face_areas
from ..mesh import Mesh, UVSet
from ..connectivity import Topology, topology
from ..progress import Progress, null_progress
from ..threads import one_blas_thread
from .options import UnwrapOptions

if TYPE_CHECKING:
    from ..metrics.report import Analysis

# The method chain, the packer and the analysis (numba, libigl, scipy) are
# imported inside the functions, so `import uvtool` stays light.

__all__ = ["Unwrapped", "unwrap", "repack"]


@dataclass(frozen=True)
class Unwrapped:
    """The result of :func:`unwrap` or :func:`repack`.

    Attributes
    ----------
    mesh : Mesh
        The input with UV set ``uv_set`` replaced (or appended).
    uv_set : int
    info : dict
        The stage's own figures (method, choice, attempts, charts, texel density).
    analysis : Analysis or None
        ``uvtool analyze`` of the new UV set (None with ``measure=False``).
    section : str
        ``"unwrap"`` or ``"pack"``: the report key ``info`` goes under.
    """

    mesh: Mesh
    uv_set: int
    info: dict
    analysis: Analysis | None
    section: str = "unwrap"

    @property
    def uv(self) -> UVSet:
        """The new UV set."""
        return self.mesh.uv_sets[self.uv_set]

    @property
    def report(self) -> dict:
        """JSON-ready: the analyze report plus ``{section: info}`` (schema ``uvtool schema unwrap`` / ``pack``)."""
        base = self.analysis.report if self.analysis is not None else {}
        return {**base, self.section: self.info}


@one_blas_thread
def unwrap(mesh: Mesh, method: str = "auto", options: UnwrapOptions = UnwrapOptions(), *, uv_set: int = 0,
           topo: Topology | None = None, measure: bool = True, input_name: str | None = None,
           progress: Progress = null_progress) -> Unwrapped:
    """Unwrap ``mesh`` and pack the charts into [0,1]^2.

    Parameters
    ----------
    mesh : Mesh
    method : str
        lscm, harmonic, arap, slim (libigl per chart of ours), xatlas, or auto
        (our charts, SLIM from LSCM; falls back to xatlas, then planar charts).
    options : UnwrapOptions
    uv_set : int
        UV set to write; ``len(mesh.uv_sets)`` appends one. An existing set
        there is the one whose seams ``options.respect_seams`` keeps.
    topo : Topology, optional
        ``mesh``'s topology, if already built (:func:`uvtool.topology`).
    measure : bool
        Also compute the analyze report of the result (``analysis``).
    input_name : str, optional
        What the report names as ``input``.
    progress : callable, optional
        ``progress(stage, done, total)``: growing charts, parametrising charts
        (faces done of all), packing, checking, measuring (:mod:`uvtool.progress`).

    Returns
    -------
    Unwrapped

    Raises
    ------
    UnwrapFailed
        If the method (or, for auto, every method) fails.

    Examples
    --------
    >>> out = unwrap(read_mesh("spot.obj"), "auto", UnwrapOptions(resolution=2048, padding=4))
    >>> out.report["distortion"]["stretch_l2"], out.info["chosen"]
    """
    if not 0 <= uv_set <= len(mesh.uv_sets):
        raise MeshDataError(f"cannot write UV set {uv_set}: the mesh has {len(mesh.uv_sets)} UV set(s)")
    if not len(mesh.F):
        raise MeshDataError("the mesh has no faces: there is nothing to unwrap")
    from ..metrics.report import analyze
    from .auto import run_method

    if mesh.document is not None and mesh.document.repeated_faces(len(mesh.F)).any():
        return _unwrap_instances(mesh, method, options, uv_set, measure, input_name, progress)
    existing = mesh.uv_sets[uv_set] if uv_set < len(mesh.uv_sets) else None
    topo = topo or topology(mesh)
    uv, info, checked = run_method(mesh, method, options, uv=existing, topo=topo, progress=progress)
    if measure:
        release_free_memory(len(mesh.F))
        progress("measuring", 0, None)
    out = mesh.with_uv_set(uv, uv_set)
    analysis = analyze(out, uv_set, options.resolution, input_name=input_name, topo=topo, known=checked) if measure else None
    return Unwrapped(out, uv_set, info, analysis, "unwrap")


@one_blas_thread
def repack(mesh: Mesh, uv_set: int = 0, options: UnwrapOptions = UnwrapOptions(), *, topo: Topology | None = None,
           measure: bool = True, input_name: str | None = None) -> Unwrapped:
    """Pack the charts of existing UVs anew: one texel density, ``options.padding``,
    ``options.rotate``, ``options.mip_safe``, for ``options.resolution``.

    Charts are the face groups joined through agreeing UV corners
    (:func:`uvtool.seams.uv_charts`); each keeps its shape.

    Returns
    -------
    Unwrapped
        With ``section="pack"``; ``info`` holds ``charts`` and ``texels_per_unit``.
    """
    from ..metrics.report import analyze
    from ..seams import uv_charts
    from .pack import pack_charts

    uv = mesh.uv(uv_set)
    if not uv.finite_faces().all():
        raise MeshDataError("the UVs hold NaN, infinite or out-of-range values; recompute them with `uvtool unwrap`")
    topo = topo or topology(mesh)
    c = uv_charts(topo, uv)
    order = np.argsort(c.labels, kind="stable")
    bounds = np.searchsorted(c.labels[order], np.arange(c.count + 1))
    area = face_areas(mesh.V, mesh.F)
    charts, slices = [], []
    for k in range(c.count):
        faces = order[bounds[k] : bounds[k + 1]]
        used, local = np.unique(uv.FUV[faces], return_inverse=True)
        charts.append((uv.UV[used], local.reshape(-1, 3), float(area[faces].sum())))
        slices.append(faces)
    packed = pack_charts(charts, resolution=options.resolution, padding=options.padding, rotate=options.rotate,
                         mip_safe=options.mip_safe)
    FUV = packed.fuv(slices, [Fc for _, Fc, _ in charts], len(mesh.F))
    out = mesh.with_uv_set(UVSet(packed.UV, FUV), uv_set)
    info = {"charts": c.count, "texels_per_unit": packed.texels_per_unit}
    analysis = analyze(out, uv_set, options.resolution, input_name=input_name, topo=topo) if measure else None
    return Unwrapped(out, uv_set, info, analysis, "pack")


def _unwrap_instances(mesh: Mesh, method, options, uv_set, measure, input_name, progress) -> Unwrapped:
    """A glTF whose meshes several nodes draw: unwrap each drawn primitive once (its
    first instance), and give the other instances the same UVs corner for corner
    (they are written as one mesh anyway). The report measures the unique faces."""
    src = mesh.document
    sub, keep = src.first_instances(mesh)
    sub_index = np.full(len(mesh.F), -1)
    sub_index[keep] = np.arange(len(keep))
    res = unwrap(sub, method, options, uv_set=uv_set, measure=measure, input_name=input_name, progress=progress)
    uv = res.mesh.uv_sets[uv_set]
    first, reversed_ = src.first_instance_faces(len(mesh.F))
    FUV = uv.FUV[sub_index[first]]
    FUV[reversed_] = FUV[reversed_][:, ::-1]
    out = mesh.with_uv_set(UVSet(uv.UV, FUV), uv_set)
    from ..metrics.report import with_instances

    info = {**res.info, "instanced_faces": int(len(mesh.F) - len(keep))}
    analysis = with_instances(res.analysis, mesh, keep) if res.analysis is not None else None
    return Unwrapped(out, uv_set, info, analysis, "unwrap")