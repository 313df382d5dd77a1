"""The distortion report of one UV set (``uvtool analyze``).

Every field is defined in README.md ("uvtool analyze"); the JSON Schema is
``uvtool/schemas/report.schema.json``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import MeshDataError
from ..geometry import DEGENERATE_AREA, bbox_diagonal, used_uv_bounds
from ..mesh import Mesh
from ..seams import chart_winding, seam_stats, uv_charts
from ..connectivity import Topology, topology
from ..threads import side_thread, thread_pool
from .distortion import distortion_summary, face_distortion
from .injectivity import flipped_per_chart
from .overlap import map_overlaps
from .texels import chart_map, texel_summary

__all__ = ["REPORT_SCHEMA_VERSION", "Analysis", "Injectivity", "injectivity", "analyze"]

REPORT_SCHEMA_VERSION = "1.1"


@dataclass(frozen=True)
class Analysis:
    """A report (strict-JSON-ready dict) and the per-face arrays behind it.

    ``per_face`` maps names to (m,) arrays: area_3d, area_uv (signed), s1, s2,
    conformal, area_log, symmetric_dirichlet, isometric, texel_density,
    chart, measured, flipped, zero_area_uv, degenerate, nonfinite_uv,
    overlaps (number of faces each face overlaps). ``topo`` is the
    :class:`~uvtool.connectivity.Topology` of the mesh measured (its charts
    kept on it), None when later glTF instances were left out.
    """

    report: dict
    per_face: dict
    topo: Topology | None = None


@dataclass(frozen=True)
class Injectivity:
    """What makes a layout unusable, per face (m,) and summed up.

    ``summary`` is the report's ``injectivity`` section; ``inside_unit_square``
    whether every used UV lies in [0,1]^2 and ``bounds`` their (min, max); the
    rest are the pieces :func:`analyze` reuses.
    """

    summary: dict
    inside_unit_square: bool
    bounds: tuple
    fd: object
    charts: object
    finite: np.ndarray
    degenerate: np.ndarray
    zero_uv: np.ndarray
    flipped: np.ndarray
    overlaps: object


SIDE_BY_SIDE_FACES = 2_000_000  # injectivity's steps on two threads up to this many faces


def injectivity(mesh: Mesh, uv_set: int = 0, topo: Topology | None = None, fd=None) -> Injectivity:
    """Flipped (against their chart's majority orientation), collapsed,
    non-finite and overlapping faces of a UV set, and its bounds: what a
    usable layout must be free of.

    Parameters
    ----------
    mesh : Mesh
    uv_set : int
    topo : Topology, optional
        ``mesh``'s topology, if already built.
    fd : FaceDistortion, optional
        :func:`~uvtool.metrics.distortion.face_distortion` of this UV set, if already computed.
    """
    uv = mesh.uv(uv_set)
    V, F = mesh.V, mesh.F
    topo = _topology_of(mesh, topo)
    # Two threads (their kernels drop the GIL): the distortion beside the charts, then the overlap
    # certificate beside the flips and bounds (3,000 parts, 415k faces: 0.265 -> 0.19 s; 1.3M faces 0.61
    # -> 0.40 s); one after another past SIDE_BY_SIDE_FACES, where the temporaries held at once would
    # set the unwrap's peak (5.2M faces: 1.88 -> 1.98 GiB).
    with side_thread() if len(F) <= SIDE_BY_SIDE_FACES else thread_pool(1) as side:
        measured = side.submit(face_distortion, V, F, uv.UV, uv.FUV) if fd is None else None
        charts = uv_charts(topo, uv)
        fd = fd if measured is None else measured.result()
        finite, degenerate, zero_uv = _face_flags(V, uv, fd)
        welded = np.empty((int(charts.uv_weld.max(initial=-1)) + 1, 2))  # the UVs by welded index: equal UVs are one
        welded[charts.uv_weld] = uv.UV
        overlapping = side.submit(map_overlaps, welded, charts.uv_weld[uv.FUV],
                                  finite & (np.abs(fd.area_uv) > 0) & ~zero_uv)
        against = chart_winding(topo, uv)  # faces wound against their chart: their UVs must run clockwise
        flipped = flipped_per_chart(np.where(against, -fd.area_uv, fd.area_uv), charts.labels, fd.measured)
        total_uv = float(np.abs(fd.area_uv[finite]).sum())
        lo, hi, inside = used_uv_bounds(uv.UV, uv.FUV)
        overlaps = overlapping.result()
    summary = {
        "flipped_faces": int(flipped.sum()),
        "zero_area_uv_faces": int(zero_uv.sum()),
        "degenerate_faces": int(degenerate.sum()),
        "nonfinite_uv_faces": int((~finite).sum()),
        "overlapping_face_pairs": overlaps.pairs,
        # Past the pair budget only part of the area was summed: no figure rather than a wrong one.
        "overlap_area_fraction": None if not overlaps.complete else overlaps.area / total_uv if total_uv > 0 else 0.0,
        "overlaps_complete": overlaps.complete,
    }
    summary["bijective"] = (
        summary["flipped_faces"] == 0
        and summary["zero_area_uv_faces"] == 0
        and summary["nonfinite_uv_faces"] == 0
        and overlaps.pairs == 0
    )
    return Injectivity(summary, inside, (lo, hi), fd, charts, finite, degenerate, zero_uv, flipped, overlaps)


def _face_flags(V: np.ndarray, uv, fd) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(m,) bool each: faces with usable UVs, faces degenerate in 3D, and faces of
    positive 3D area whose UV triangle collapsed."""
    finite = uv.finite_faces()
    degenerate = fd.area_3d <= DEGENERATE_AREA * bbox_diagonal(V) ** 2
    return finite, degenerate, finite & ~degenerate & ~fd.measured


def analyze(mesh: Mesh, uv_set: int = 0, resolution: int = 1024, input_name: str | None = None,
            topo: Topology | None = None, known: Injectivity | None = None) -> Analysis:
    """Measure UV set ``uv_set`` of ``mesh``.

    A mesh read from glTF is measured without the faces of later instances of a
    primitive several nodes draw (the report's ``mesh.instanced_faces`` counts
    them); in the per-face arrays they repeat their first instance's values.

    Parameters
    ----------
    mesh : Mesh
    uv_set : int
    resolution : int
        Texture size for the texel figures (utilization, clashes, density).
    input_name : str, optional
        What the report names as ``input``.
    topo : Topology, optional
        ``mesh``'s topology, if already built (:func:`uvtool.topology`).
    known : Injectivity, optional
        :func:`injectivity` of this very UV set, if already computed (an
        unwrap's final check), so it is not computed twice.

    Raises
    ------
    MeshDataError
        If the mesh has no UV set ``uv_set`` (the message suggests
        ``uvtool project`` / ``uvtool unwrap``).
    """
    if resolution < 1:
        raise ValueError("resolution must be positive")
    uv = mesh.uv(uv_set)
    V, F = mesh.V, mesh.F
    if mesh.document is not None and mesh.document.repeated_faces(len(mesh.F)).any():
        # A glTF mesh drawn by several nodes: measure its triangles once, not once per node.
        sub, keep = mesh.document.first_instances(mesh)
        return with_instances(analyze(sub, uv_set, resolution, input_name or mesh.source or mesh.name), mesh, keep)
    # The per-face distortion, its summary, the seams and the texel map need no overlap test, and
    # the overlap test none of them: a second thread takes them (the kernels release the GIL).
    with side_thread() as side:
        weld_job = side.submit(lambda: uv.weld)  # the UVs welded, for the charts
        fd_job = side.submit(face_distortion, V, F, uv.UV, uv.FUV) if known is None else None
        topo = _topology_of(mesh, topo)
        weld_job.result()
        charts = uv_charts(topo, uv)  # kept on topo: every stage below reuses it
        fd = known.fd if known is not None else fd_job.result()
        if known is not None:
            finite, zero_uv = known.finite, known.zero_uv
        else:
            finite, _, zero_uv = _face_flags(V, uv, fd)
        cmap_job = side.submit(lambda: chart_map(uv.UV, uv.FUV, charts.labels, finite & ~zero_uv, resolution))
        summary_job = side.submit(distortion_summary, fd)
        seams_job = side.submit(seam_stats, topo, uv)
        inj = known if known is not None else injectivity(mesh, uv_set, topo, fd)
        summary, seams, cmap = summary_job.result(), seams_job.result(), cmap_job.result()
    total3 = float(fd.area_3d.sum())
    total_uv = float(np.abs(fd.area_uv[finite]).sum())
    lo, hi = inj.bounds
    faces_per_chart = np.bincount(charts.labels, minlength=charts.count)
    report = {
        "schema_version": REPORT_SCHEMA_VERSION,
        "input": input_name or mesh.source or mesh.name,
        "uv_set": uv_set,
        "mesh": {"vertices": int(len(V)), "faces": int(len(F)), "area_3d": total3, "area_uv": total_uv},
        "charts": {
            "count": charts.count,
            "faces_min": int(faces_per_chart.min()) if charts.count else 0,
            "faces_median": float(np.median(faces_per_chart)) if charts.count else 0.0,
            "faces_max": int(faces_per_chart.max()) if charts.count else 0,
        },
        "distortion": summary,
        "injectivity": inj.summary,
        "seams": {
            "edges": seams["seam_edges"],
            "length_3d": seams["length_3d"],
            "length_uv": seams["length_uv"],
            "length_normalized": seams["length_3d"] / math.sqrt(total3 / math.pi) if total3 > 0 else 0.0,
        },
        "uv_bounds": {
            "min": lo.tolist(),
            "max": hi.tolist(),
            "inside_unit_square": inj.inside_unit_square,
        },
        "texels": texel_summary(cmap, fd.area_uv, fd.area_3d, fd.measured),
    }
    density = np.zeros(len(F))
    density[fd.measured] = np.sqrt(np.abs(fd.area_uv[fd.measured]) * resolution**2 / fd.area_3d[fd.measured])
    per_face = {
        "area_3d": fd.area_3d,
        "area_uv": fd.area_uv,
        "s1": fd.s1,
        "s2": fd.s2,
        "conformal": fd.conformal,
        "area_log": fd.area_log,
        "symmetric_dirichlet": fd.symmetric_dirichlet,
        "isometric": fd.isometric,
        "texel_density": density,
        "chart": charts.labels,
        "measured": fd.measured,
        "flipped": inj.flipped,
        "zero_area_uv": zero_uv,
        "degenerate": inj.degenerate,
        "nonfinite_uv": ~finite,
        "overlaps": inj.overlaps.per_face,
    }
    return Analysis(report, per_face, topo)


def with_instances(a: Analysis, mesh: Mesh, keep: np.ndarray) -> Analysis:
    """The analysis of ``mesh``'s first instances (faces ``keep``) as one of ``mesh``:
    the report counts the faces left out, and later instances repeat their first
    instance's per-face values."""
    report = {**a.report, "mesh": {**a.report["mesh"], "instanced_faces": int(len(mesh.F) - len(keep))}}
    sub_index = np.full(len(mesh.F), -1)
    sub_index[keep] = np.arange(len(keep))
    rows = sub_index[mesh.document.first_instance_faces(len(mesh.F))[0]]
    return Analysis(report, {k: np.asarray(v)[rows] for k, v in a.per_face.items()})


def _topology_of(mesh: Mesh, topo: Topology | None) -> Topology:
    """``topo`` if it describes ``mesh`` (else an error: a stale topology would give wrong figures), or a new one."""
    if topo is None:
        return topology(mesh)
    if not topo.describes(mesh.V, mesh.F):
        raise MeshDataError("the topology passed in was built for another mesh")
    return topo
