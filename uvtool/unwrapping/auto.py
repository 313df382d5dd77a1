"""The method chain: running one unwrap method, and ``auto``'s choice.

``method='auto'`` tries our charts first (each chart: SLIM from an LSCM start,
else LSCM, else its in-cone projection, else split), falls back to xatlas,
then to planar charts, until a result is flip-free, overlap-free, has no
collapsed faces and lies inside [0,1]^2; the info says what was chosen and why.
"""

from __future__ import annotations

import dataclasses

from ..errors import MeshDataError
from ..heap import release_free_memory
from ..mesh import Mesh, UVSet
from ..metrics.report import Injectivity, injectivity
from ..connectivity import Topology
from ..progress import Progress, null_progress
from .options import METHODS, UnwrapOptions
from .pipeline import unwrap_charts
from .xatlas_adapter import UnwrapFailed, run_xatlas

__all__ = ["METHODS", "run_method", "valid_layout"]

AUTO_CHART_STRETCH = 1.05  # auto splits a chart rather than keep a fallback stretched more than this


def valid_layout(report: dict) -> tuple[bool, str]:
    """Whether an analyze report (or its ``injectivity`` and ``uv_bounds`` parts)
    describes a usable atlas, and if not, why."""
    inj = report["injectivity"]
    problems = [
        f"{inj[k]} {label}"
        for k, label in (("flipped_faces", "flipped faces"), ("overlapping_face_pairs", "overlapping face pairs"),
                         ("zero_area_uv_faces", "zero-area UV faces"), ("nonfinite_uv_faces", "non-finite UV faces"))
        if inj[k]
    ]
    if not report["uv_bounds"]["inside_unit_square"]:
        problems.append("UVs outside [0,1]^2")
    return (not problems), ", ".join(problems)


def _run(mesh: Mesh, method: str, options: UnwrapOptions, uv: UVSet | None, topo: Topology | None,
         progress: Progress):
    if method == "xatlas":
        pack = dataclasses.replace(options.xatlas_pack, resolution=options.resolution, padding=options.padding,
                                   rotate_charts=options.rotate)
        r = run_xatlas(mesh.V, mesh.F, options.xatlas_chart, pack, uv=uv, timeout=options.timeout)
        return r.uv, r.info
    if method == "auto-charts":  # auto's own chart chain: SLIM from LSCM, else LSCM, else planar; split otherwise
        strict = dataclasses.replace(options, max_chart_stretch=options.max_chart_stretch or AUTO_CHART_STRETCH)
        r = unwrap_charts(mesh.V, mesh.F, "slim", strict, uv=uv, fallbacks=("lscm", "planar"), prefix=("flat",),
                          topo=topo, progress=progress)
    else:
        r = unwrap_charts(mesh.V, mesh.F, method, options, uv=uv, topo=topo, progress=progress)
    return r.uv, r.info


def run_method(mesh: Mesh, method: str, options: UnwrapOptions, uv: UVSet | None = None,
               topo: Topology | None = None, progress: Progress = null_progress) -> tuple[UVSet, dict, Injectivity | None]:
    """Unwrap ``mesh`` by ``method`` (one of :data:`METHODS`).

    Parameters
    ----------
    mesh : Mesh
    method : str
    options : UnwrapOptions
    uv : UVSet, optional
        Existing UVs whose seams ``options.respect_seams`` keeps (and xatlas's
        ``use_input_mesh_uvs`` uses).
    topo : Topology, optional
        ``mesh``'s topology, for auto's checks (and our charts, when
        normalising the positions welds no further vertices).
    progress : callable, optional
        ``progress(stage, done, total)`` (:mod:`uvtool.progress`).

    Returns
    -------
    uv : UVSet
        In [0,1]^2.
    info : dict
        ``method``, ``chosen``, ``reason``, ``attempts`` (method and
        outcome; no timings, so identical runs give identical reports) and the method's own figures.
    checked : Injectivity or None
        Auto's final check of the chosen layout (None for other methods).

    Raises
    ------
    UnwrapFailed
        If the method (or, for auto, every method) fails.
    """
    if method not in METHODS:
        raise MeshDataError(f"unknown unwrap method {method!r} (one of: {', '.join(METHODS)})")
    plan = ["auto-charts", "xatlas", "planar"] if method == "auto" else [method]
    attempts = []
    for m in plan:
        try:
            progress(f"unwrapping ({m})", 0, None)
            result, info = _run(mesh, m, options, uv, topo, progress)
        except UnwrapFailed as exc:
            attempts.append({"method": m, "outcome": str(exc)})
            continue
        if method != "auto":
            attempts.append({"method": m, "outcome": "done"})
            return result, {"method": method, "chosen": m, "reason": "asked for", "attempts": attempts, **info}, None
        release_free_memory(len(mesh.F))
        progress("checking the layout", 0, None)
        inj = injectivity(Mesh(mesh.V, mesh.F, (result,)), topo=topo)
        ok, why = valid_layout({"injectivity": inj.summary, "uv_bounds": {"inside_unit_square": inj.inside_unit_square}})
        attempts.append({"method": m, "outcome": "valid" if ok else why})
        if ok:
            reason = (
                "our charts (SLIM from LSCM per chart): flip-free, overlap-free, inside [0,1]^2"
                if m == "auto-charts"
                else f"{m}, after earlier methods failed: " + "; ".join(a["outcome"] for a in attempts[:-1])
            )
            return result, {"method": method, "chosen": m, "reason": reason, "attempts": attempts, **info}, inj
    raise UnwrapFailed("every method failed: " + "; ".join(f"{a['method']}: {a['outcome']}" for a in attempts))
