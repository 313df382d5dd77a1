"""Seams: where a UV set is cut, the charts it bounds, and the vertex split
(and weld) that per-vertex formats need."""

from .charts import Charts, chart_winding, seam_polylines, seam_stats, uv_charts
from .split import Split, split_vertices, weld_vertices
from .stage import SeamSplit, split_seams

__all__ = ["Charts", "uv_charts", "chart_winding", "seam_stats", "seam_polylines", "Split", "split_vertices", "weld_vertices", "SeamSplit", "split_seams"]
