"""The distortion report of one UV set (``uvtool analyze``).

Every field is defined in README.md ("uvtool analyze"); the JSON Schema is
``uvtool/schemas/report.schema.json``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..mesh import Mesh
from ..seams import seam_stats, uv_charts
from .distortion import distortion_summary, face_distortion
from .injectivity import flipped_per_chart
from .overlap import find_overlaps
from .texels import chart_map, texel_summary

__all__ = ["REPORT_SCHEMA_VERSION", "Analysis", "Injectivity", "injectivity", "analyze"]

REPORT_SCHEMA_VERSION = "1.0"


@dataclass(frozen=True)
class Analysis:
    """A report (strict-JSON-ready dict) and the per-face arrays behind it.

    ``per_face`` maps names to (m,) arrays: area_3d, area_uv (signed), s1, s2,
    conformal, area_log, symmetric_dirichlet, isometric, texel_density,
    chart, measured, flipped, zero_area_uv, degenerate, nonfinite_uv,
    overlaps (number of faces each face overlaps).
    """

    report: dict
    per_face: dict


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


def injectivity(mesh: Mesh, uv_set: int = 0) -> Injectivity:
    """Flipped (against their chart's majority orientation), collapsed,
    non-finite and overlapping faces of a UV set, and its bounds: what a
    usable layout must be free of."""
    uv = mesh.uv(uv_set)
    V, F = mesh.V, mesh.F
    fd = face_distortion(V, F, uv.UV, uv.FUV)
    finite = uv.finite_faces()
    diag3 = float(np.linalg.norm(V.max(0) - V.min(0)))
    degenerate = fd.area_3d <= 1e-12 * diag3**2
    zero_uv = finite & ~degenerate & ~fd.measured
    charts = uv_charts(V, F, uv.UV, uv.FUV)
    flipped = flipped_per_chart(fd.area_uv, charts.labels, fd.measured)
    overlaps = find_overlaps(uv.corners(), finite & (np.abs(fd.area_uv) > 0) & ~zero_uv)
    total_uv = float(np.abs(fd.area_uv[finite]).sum())
    summary = {
        "flipped_faces": int(flipped.sum()),
        "zero_area_uv_faces": int(zero_uv.sum()),
        "degenerate_faces": int(degenerate.sum()),
        "nonfinite_uv_faces": int((~finite).sum()),
        "overlapping_face_pairs": overlaps.pairs,
        "overlap_area_fraction": overlaps.area / total_uv if total_uv > 0 else 0.0,
    }
    summary["bijective"] = (
        summary["flipped_faces"] == 0
        and summary["zero_area_uv_faces"] == 0
        and summary["nonfinite_uv_faces"] == 0
        and overlaps.pairs == 0
    )
    used = uv.UV[np.unique(uv.FUV)]
    used = used[np.isfinite(used).all(axis=1)]
    lo, hi = (used.min(0), used.max(0)) if len(used) else (np.zeros(2), np.zeros(2))
    inside = bool(len(used)) and bool((lo >= 0).all() and (hi <= 1).all())
    return Injectivity(summary, inside, (lo, hi), fd, charts, finite, degenerate, zero_uv, flipped, overlaps)


def analyze(mesh: Mesh, uv_set: int = 0, resolution: int = 1024, input_name: str | None = None) -> Analysis:
    """Measure UV set ``uv_set`` of ``mesh``.

    Parameters
    ----------
    mesh : Mesh
    uv_set : int
    resolution : int
        Texture size for the texel figures (utilization, clashes, density).
    input_name : str, optional
        What the report names as ``input``.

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
    inj = injectivity(mesh, uv_set)
    fd, charts, finite, degenerate, zero_uv, flipped, overlaps = (
        inj.fd, inj.charts, inj.finite, inj.degenerate, inj.zero_uv, inj.flipped, inj.overlaps)
    cmap = chart_map(uv.corners(), charts.labels, finite & ~zero_uv, resolution)
    seams = seam_stats(V, F, uv.UV, uv.FUV, charts)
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
        "distortion": distortion_summary(fd),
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
        "flipped": flipped,
        "zero_area_uv": zero_uv,
        "degenerate": degenerate,
        "nonfinite_uv": ~finite,
        "overlaps": overlaps.per_face,
    }
    return Analysis(report, per_face)
