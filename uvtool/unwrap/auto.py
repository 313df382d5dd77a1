"""Choosing and running an unwrap method, and repacking existing UVs.

``unwrap(mesh, method)`` runs one method; ``method='auto'`` tries our charts
first (each chart: SLIM from an LSCM start, else LSCM, else its in-cone
projection, else split), falls back to xatlas, then to planar charts, until
a result is flip-free, overlap-free, has no collapsed faces and lies inside
[0,1]^2; the returned info says what was chosen and why.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..errors import MeshDataError
from ..mesh import Mesh, UVSet
from ..metrics.report import injectivity
from ..seams import uv_charts
from ..topology import face_normals
from .pack import pack_charts
from .pipeline import UnwrapOptions, unwrap_charts
from .xatlas_adapter import ChartOptions, PackOptions, UnwrapFailed, run_xatlas

__all__ = ["METHODS", "unwrap", "repack", "valid_layout"]

METHODS = ("lscm", "harmonic", "arap", "slim", "xatlas", "auto")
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


def _run(mesh: Mesh, method: str, options: UnwrapOptions, chart: ChartOptions, pack: PackOptions, timeout: float,
         uv: UVSet | None):
    if method == "xatlas":
        pack = dataclasses.replace(pack, resolution=options.resolution, padding=options.padding,
                                   rotate_charts=options.rotate)
        r = run_xatlas(mesh.V, mesh.F, chart, pack, uv=uv, timeout=timeout)
        return r.uv, r.info
    if method == "auto-charts":  # auto's own chart chain: SLIM from LSCM, else LSCM, else planar; split otherwise
        strict = dataclasses.replace(options, max_chart_stretch=options.max_chart_stretch or AUTO_CHART_STRETCH)
        r = unwrap_charts(mesh.V, mesh.F, "slim", strict, uv=uv, fallbacks=("lscm", "planar"), prefix=("flat",))
    else:
        r = unwrap_charts(mesh.V, mesh.F, method, options, uv=uv)
    return r.uv, r.info


def unwrap(mesh: Mesh, method: str = "auto", options: UnwrapOptions = UnwrapOptions(),
           chart: ChartOptions = ChartOptions(), pack: PackOptions = PackOptions(), timeout: float = 120.0,
           uv_set: int | None = None) -> tuple[UVSet, dict]:
    """Unwrap ``mesh`` by ``method`` (one of :data:`METHODS`).

    Parameters
    ----------
    uv_set : int, optional
        Existing UVs whose seams ``options.respect_seams`` keeps (and xatlas's
        ``use_input_mesh_uvs`` uses).

    Returns
    -------
    uv : UVSet
        In [0,1]^2.
    info : dict
        ``method``, ``chosen``, ``reason``, ``attempts`` (method, seconds,
        outcome) and the method's own figures.

    Raises
    ------
    UnwrapFailed
        If the method (or, for auto, every method) fails.
    """
    if method not in METHODS:
        raise MeshDataError(f"unknown unwrap method {method!r} (one of: {', '.join(METHODS)})")
    uv = mesh.uv(uv_set) if uv_set is not None and mesh.uv_sets else None
    plan = ["auto-charts", "xatlas", "planar"] if method == "auto" else [method]
    attempts = []
    for m in plan:
        t = time.perf_counter()
        try:
            result, info = _run(mesh, m, options, chart, pack, timeout, uv)
        except UnwrapFailed as exc:
            attempts.append({"method": m, "seconds": round(time.perf_counter() - t, 3), "outcome": str(exc)})
            continue
        seconds = round(time.perf_counter() - t, 3)
        if method != "auto":
            attempts.append({"method": m, "seconds": seconds, "outcome": "done"})
            return result, {"method": method, "chosen": m, "reason": "asked for", "attempts": attempts, **info}
        inj = injectivity(Mesh(mesh.V, mesh.F, (result,)))
        ok, why = valid_layout({"injectivity": inj.summary, "uv_bounds": {"inside_unit_square": inj.inside_unit_square}})
        attempts.append({"method": m, "seconds": seconds, "outcome": "valid" if ok else why})
        if ok:
            reason = (
                "our charts (SLIM from LSCM per chart): flip-free, overlap-free, inside [0,1]^2"
                if m == "auto-charts"
                else f"{m}, after earlier methods failed: " + "; ".join(a["outcome"] for a in attempts[:-1])
            )
            return result, {"method": method, "chosen": m, "reason": reason, "attempts": attempts, **info}
    raise UnwrapFailed("every method failed: " + "; ".join(f"{a['method']}: {a['outcome']}" for a in attempts))


def repack(mesh: Mesh, uv_set: int = 0, resolution: int = 1024, padding: int = 2, rotate: bool = True,
           mip_safe: int | None = None) -> tuple[UVSet, dict]:
    """Pack the charts of existing UVs anew (one texel density, padding, rotation).

    Charts are the face groups joined through agreeing UV corners
    (:func:`uvtool.seams.uv_charts`); each keeps its shape.
    """
    uv = mesh.uv(uv_set)
    if not uv.finite_faces().all():
        raise MeshDataError("the UVs hold NaN or infinite values; recompute them with `uvtool unwrap`")
    c = uv_charts(mesh.V, mesh.F, uv.UV, uv.FUV)
    order = np.argsort(c.labels, kind="stable")
    bounds = np.searchsorted(c.labels[order], np.arange(c.count + 1))
    n = face_normals(mesh.V, mesh.F)
    area = 0.5 * np.sqrt(np.einsum("ij,ij->i", n, n))
    charts, slices = [], []
    for k in range(c.count):
        faces = order[bounds[k] : bounds[k + 1]]
        used, local = np.unique(uv.FUV[faces], return_inverse=True)
        charts.append((uv.UV[used], local.reshape(-1, 3), float(area[faces].sum())))
        slices.append(faces)
    packed = pack_charts(charts, resolution=resolution, padding=padding, rotate=rotate, mip_safe=mip_safe)
    UVs, FUV, offset = [], np.zeros_like(mesh.F), 0
    for (UVc, Fc, _), faces, P in zip(charts, slices, packed.uv, strict=True):
        UVs.append(P)
        FUV[faces] = Fc + offset
        offset += len(P)
    return UVSet(np.vstack(UVs), FUV), {"charts": c.count, "texels_per_unit": packed.texels_per_unit}

