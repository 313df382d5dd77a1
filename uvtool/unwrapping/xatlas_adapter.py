"""xatlas, run in an isolated worker process.

xatlas can crash (0.0.11 segfaults on ``trimesh.creation.icosphere(6)``) or
take very long; it runs in a spawned process with a timeout
(:func:`uvtool.isolation.run_isolated`), so either becomes a clear
:class:`UnwrapFailed` instead of a dead uvtool.

Two behaviours of the binding are corrected here:

* xatlas gives UV (0, 0) to faces under an absolute area of about 1.19e-7, so
  positions are normalised first (centred, scaled so the median face area is
  1), which also makes the result independent of the mesh's units and
  placement;
* it returns u and v divided separately by the atlas width and height; they
  are rescaled by ``max(width, height)`` so charts keep their aspect ratio.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import UVToolError, UVToolWarning
from ..isolation import WorkerCrashed, WorkerFailed, WorkerTimeout, run_isolated
from ..mesh import UVSet
from ..geometry import face_areas

__all__ = ["ChartOptions", "PackOptions", "UnwrapFailed", "run_xatlas", "CHART_FIELDS", "PACK_FIELDS"]


PADDING_LOSS = 0.25  # xatlas's padding, scaled to the texture, may fall this far below the request before a warning


class UnwrapFailed(UVToolError):
    """An unwrapping method failed (crash, timeout, unusable result)."""


@dataclass(frozen=True)
class ChartOptions:
    """xatlas ChartOptions, same names and defaults as xatlas 0.0.11."""

    max_chart_area: float = 0.0
    max_boundary_length: float = 0.0
    normal_deviation_weight: float = 2.0
    roundness_weight: float = 0.01
    straightness_weight: float = 6.0
    normal_seam_weight: float = 4.0
    texture_seam_weight: float = 0.5
    max_cost: float = 2.0
    max_iterations: int = 1
    use_input_mesh_uvs: bool = False
    fix_winding: bool = False


@dataclass(frozen=True)
class PackOptions:
    """xatlas PackOptions, same names and defaults as xatlas 0.0.11 (camelCase ones included)."""

    max_chart_size: int = 0
    padding: int = 0
    texels_per_unit: float = 0.0
    resolution: int = 0
    bilinear: bool = True
    blockAlign: bool = False  # noqa: N815 (xatlas's name)
    bruteForce: bool = False  # noqa: N815
    create_image: bool = False
    rotate_charts: bool = True
    rotate_charts_to_axis: bool = True


CHART_FIELDS = tuple(f.name for f in dataclasses.fields(ChartOptions))
PACK_FIELDS = tuple(f.name for f in dataclasses.fields(PackOptions))


@dataclass(frozen=True)
class XatlasResult:
    uv: UVSet
    info: dict = field(default_factory=dict)


def _xatlas(positions, indices, uvs, chart, pack):
    """Runs in the worker process: xatlas's atlas for one mesh."""
    import xatlas

    atlas = xatlas.Atlas()
    if uvs is not None:
        atlas.add_mesh(positions, indices, None, uvs)
    else:
        atlas.add_mesh(positions, indices)
    co, po = xatlas.ChartOptions(), xatlas.PackOptions()
    for k, v in chart.items():
        setattr(co, k, v)
    for k, v in pack.items():
        setattr(po, k, v)
    atlas.generate(chart_options=co, pack_options=po)
    vmapping, out_indices, out_uvs = atlas[0]
    return vmapping, out_indices, out_uvs, atlas.width, atlas.height, atlas.chart_count, atlas.atlas_count


def run_xatlas(V: np.ndarray, F: np.ndarray, chart: ChartOptions = ChartOptions(), pack: PackOptions = PackOptions(),
               uv: UVSet | None = None, timeout: float = 120.0) -> XatlasResult:
    """Unwrap with xatlas in a worker process.

    Returns UVs in [0,1]^2 (aspect kept) with ``FUV`` in the input's face order.

    Raises
    ------
    UnwrapFailed
        If the worker crashes, exceeds ``timeout`` seconds, or returns faces
        that do not match the input.
    """
    lo, hi = V.min(axis=0), V.max(axis=0)
    P = V - (lo + hi) / 2
    area = face_areas(P, F)
    median = float(np.median(area[area > 0])) if (area > 0).any() else 1.0
    P = (P / np.sqrt(median)).astype(np.float32)
    uvs = None
    if uv is not None and chart.use_input_mesh_uvs:
        uvs = uv.UV[uv.FUV].reshape(-1, 2).astype(np.float32)
        P = P[F].reshape(-1, 3)
        indices = np.arange(3 * len(F), dtype=np.uint32).reshape(-1, 3)
    else:
        indices = F.astype(np.uint32)
    try:
        vmapping, out_idx, out_uv, width, height, charts, atlases = run_isolated(
            _xatlas, P, indices, uvs, dataclasses.asdict(chart), dataclasses.asdict(pack), timeout=timeout,
            what="xatlas")
    except WorkerTimeout as exc:
        raise UnwrapFailed(f"{exc} (raise the timeout, or try the lscm method)") from None
    except WorkerCrashed as exc:
        raise UnwrapFailed(f"{exc}; try another method such as lscm or auto") from None
    except WorkerFailed as exc:
        raise UnwrapFailed(str(exc)) from None
    out_idx = np.asarray(out_idx, dtype=np.int64)
    source = np.asarray(vmapping, dtype=np.int64)[out_idx] if out_idx.size else out_idx
    expected = np.arange(3 * len(F)).reshape(-1, 3) if uvs is not None else F
    if out_idx.shape != F.shape or not np.array_equal(source, expected):
        raise UnwrapFailed(f"xatlas returned faces that do not match the input ({len(out_idx)} for {len(F)})")
    size = float(max(width, height)) or 1.0
    UV = np.asarray(out_uv, dtype=np.float64) * [width / size, height / size]
    info = {"charts": int(charts), "atlases": int(atlases), "atlas_width": int(width), "atlas_height": int(height)}
    if pack.resolution > 0 and size > pack.resolution and pack.padding > 0:
        # xatlas estimates its density to roughly fill the resolution and grows the atlas past it when the charts
        # need more (spot at 1024: 1162 x 1092); scaled down to the texture, its padding shrinks with it. The report
        # says by how much; a warning when it lost more than PADDING_LOSS of what was asked.
        apart = pack.padding * pack.resolution / size
        info["padding_texels"] = round(apart, 3)
        if apart < (1 - PADDING_LOSS) * pack.padding:
            wider = int(np.ceil(pack.padding * size / pack.resolution))
            fix = (f"raise --padding (to about {wider}) or --resolution" if 2 * wider < pack.resolution else
                   "raise --resolution: this one cannot keep that padding")
            warnings.warn(f"xatlas made a {int(width)}x{int(height)} atlas for the {pack.resolution} texture: scaled "
                          f"to it, charts are {apart:.2f} texels apart, not {pack.padding}; {fix}", UVToolWarning,
                          stacklevel=2)
    return XatlasResult(UVSet(UV, out_idx), info)
