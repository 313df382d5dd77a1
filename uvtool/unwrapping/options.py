"""Options of the unwrap stage (``uvtool unwrap --help`` shows each as a flag)."""

from __future__ import annotations

from dataclasses import dataclass

from .xatlas_adapter import ChartOptions, PackOptions

__all__ = ["METHODS", "UnwrapOptions", "ChartOptions", "PackOptions"]

METHODS = ("lscm", "harmonic", "arap", "slim", "xatlas", "auto")


@dataclass(frozen=True)
class UnwrapOptions:
    """How to unwrap and pack.

    Attributes
    ----------
    angle_limit : float
        Our charts: largest angle (degrees) between a face normal and its chart's normal while
        charts grow (redrawn borders and merged small charts may reach
        :func:`~uvtool.unwrapping.charts.relaxed_limit`: 20 more, at most 80).
    respect_seams : bool
        Keep existing UV seams and sharp edges as chart borders.
    merge_effort : float
        Our charts: merge neighbours whose union still flattens well, parametrising
        unions of at most this many times the mesh's faces in all (0: none).
    resolution : int
        Texture size the packing is for (texels).
    padding : int
        Free texels between charts and at the border.
    rotate : bool
        Rotate charts to pack tighter.
    mip_safe : int or None
        Keep mip level K free of texels shared by two charts.
    max_chart_stretch : float or None
        A chart whose fallback parametrisation is stretched above this L2 is split instead.
    reuse_repeats : bool
        Our charts: a part that copies another (:mod:`~uvtool.unwrapping.repeats`) takes its
        charts and UVs instead of being charted and flattened again.
    xatlas_chart, xatlas_pack : ChartOptions, PackOptions
        xatlas's own options (its padding, resolution and rotation come from the fields above).
    timeout : float
        Seconds xatlas may run in its worker.
    """

    angle_limit: float = 45.0
    respect_seams: bool = False
    merge_effort: float = 0.5
    resolution: int = 1024
    padding: int = 2
    rotate: bool = True
    mip_safe: int | None = None
    max_chart_stretch: float | None = None
    reuse_repeats: bool = True
    xatlas_chart: ChartOptions = ChartOptions()
    xatlas_pack: PackOptions = PackOptions()
    timeout: float = 120.0
