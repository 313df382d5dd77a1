"""``split_seams(mesh)``: the seams stage at mesh level: split every vertex whose
corners disagree on their UV, optionally weld near-duplicates first, and
report the seams."""

from __future__ import annotations

from dataclasses import dataclass

from ..mesh import Mesh, UVSet
from ..connectivity import topology
from .charts import Charts, seam_polylines, seam_stats, uv_charts
from .split import split_vertices, weld_vertices

__all__ = ["SEAMS_SCHEMA_VERSION", "SeamSplit", "split_seams"]

SEAMS_SCHEMA_VERSION = "1.0"


@dataclass(frozen=True)
class SeamSplit:
    """The result of :func:`split_seams`.

    Attributes
    ----------
    mesh : Mesh
        One UV per vertex (``FUV == F``); normals are dropped (they need
        their own split, which a glTF writer does).
    report : dict
        JSON-ready, schema ``uvtool schema seams``.
    charts : Charts
        Of the split mesh.
    """

    mesh: Mesh
    report: dict
    charts: Charts

    def polylines(self) -> list[list[list[float]]]:
        """The seams as chains of 3D points (a closed loop repeats its start)."""
        Vw = self.mesh.V[self.charts.weld_first]
        return [Vw[line].tolist() for line in seam_polylines(self.charts.seam_edges)]


def split_seams(mesh: Mesh, uv_set: int = 0, weld: bool = False, tolerance: float = 1e-6,
                input_name: str | None = None) -> SeamSplit:
    """Give every distinct (position, UV) corner its own vertex (``V2 = V[vmap]``).

    Parameters
    ----------
    mesh : Mesh
    uv_set : int
    weld : bool
        First merge split vertices that share position and UV within ``tolerance``.
    tolerance : float
        UV units, and for positions a fraction of the bounding-box diagonal.
    input_name : str, optional
        What the report names as ``input``.

    Returns
    -------
    SeamSplit
    """
    if tolerance < 0:
        raise ValueError("the weld tolerance must be non-negative")
    uv = mesh.uv(uv_set)
    split = split_vertices(mesh.F, uv.FUV)
    V2, UV2, F2 = mesh.V[split.vmap], uv.UV[split.amaps[0]], split.F2
    report = {"schema_version": SEAMS_SCHEMA_VERSION, "input": input_name or mesh.source or mesh.name,
              "uv_set": uv_set, "faces": int(len(mesh.F)), "source_vertices": int(len(mesh.V)),
              "split_vertices": int(len(V2))}
    if weld:
        keep, F2 = weld_vertices(V2, UV2, F2, tolerance)
        report["welded_vertices"] = int(len(V2) - len(keep))
        V2, UV2 = V2[keep], UV2[keep]
    out = mesh.replace(V=V2, F=F2, uv_sets=(UVSet(UV2, F2),), N=None, FN=None)
    topo = topology(out)
    report.update(seam_stats(topo, out.uv_sets[0]))
    return SeamSplit(out, report, uv_charts(topo, out.uv_sets[0]))
