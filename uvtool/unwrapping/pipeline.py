"""Unwrapping with our own charts: segment, parametrise each chart, check,
split what fails, pack.

Normalisation: positions are centred on their bounding box, divided by its
diagonal and rounded to 2^-24 of it before anything else, so a mesh scaled by
1e-6 or moved 1e6 away gets the same charts and UVs; the packer then
sets one texel density for all charts, so UVs never depend on the mesh's units.
"""

from __future__ import annotations

import heapq
import itertools
import warnings
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from ..errors import MeshDataError, UVToolWarning
from ..mesh import UVSet
from ..progress import Progress, null_progress
from ..geometry import DEGENERATE_AREA, bbox_diagonal, bounds, face_areas
from ..connectivity import Topology, edge_topology, topology
from ..layers import face_layers, separate_layers
from ..grouping import compact_labels, weld_exact
from ..heap import release_free_memory
from .charts import ChartMesh, chart_meshes, mean_normal, relaxed_limit, segment
from .cuts import cut_for_packing, split
from .merging import merge_charts
from .options import UnwrapOptions
from .chart_shapes import concatenated
from .pack import pack_charts
from .repeats import Repeats, find_repeats
from .chart_checks import chart_ok
from .param import Chart, candidates, parametrize
from .roughness import smooth_start, smoothed_positions
from .small_charts import AUTO_METHODS, METHOD_NAMES, small_maps
from .workers import ChartWorkers

__all__ = ["UnwrapResult", "unwrap_charts", "normalise", "parametrise_chart", "parametrise_charts"]


@dataclass(frozen=True)
class UnwrapResult:
    """UVs in [0,1]^2 and what happened on the way (JSON-ready ``info``)."""

    uv: UVSet
    info: dict = field(default_factory=dict)


QUANTUM = 2.0**-24  # of the bounding-box diagonal


def normalise(V: np.ndarray) -> np.ndarray:
    """Positions centred on their bounding box, divided by its diagonal and
    rounded to multiples of :data:`QUANTUM`.

    A copy scaled by 1e-6 or moved 1e6 away differs from the original by float
    rounding (up to ~1e-10 of the diagonal after the move); rounding to a grid
    far coarser than that makes almost every coordinate, and so every decision
    downstream, identical.
    """
    lo, hi = bounds(V)
    diag = bbox_diagonal(V)
    if not diag > 0:
        raise MeshDataError("all vertices coincide: there is nothing to unwrap")
    return np.round((V - (lo + hi) / 2) / diag / QUANTUM) * QUANTUM


def unwrap_charts(V: np.ndarray, F: np.ndarray, method: str, options: UnwrapOptions, uv: UVSet | None = None,
                  fallbacks=("planar",), prefix=(), topo: Topology | None = None,
                  progress: Progress = null_progress) -> UnwrapResult:
    """Unwrap by our chart segmentation and a per-chart ``method``.

    Every chart is parametrised by each of ``prefix`` (shortcuts such as
    ``flat``), then ``method``, then each of ``fallbacks``,
    and split in two when none passes (:func:`uvtool.unwrapping.chart_checks.chart_ok`:
    no flipped, collapsed or overlapping faces). Degenerate faces (zero 3D
    area) become one-face charts of their own. Faces wound against their
    neighbours are unwrapped reversed (``Topology.reversed_faces``), so charts
    grow across them; their UVs then run clockwise, as the surface needs.
    A face stored twice (on the same three positions) is unwrapped apart from
    its first copy (:func:`~uvtool.layers.separate_layers`): a
    double-sided sheet gets one set of charts per side, as xatlas and Blender
    give it, rather than one chart per face. A connected part that copies
    another (:mod:`~uvtool.unwrapping.repeats`; unless ``options.reuse_repeats``
    is off or existing seams are kept) takes that part's charts and UVs instead of
    being charted again. ``topo``, the topology of
    ``V``, ``F`` if known, is reused when normalising welds no more vertices.
    """
    progress("growing charts", 0, None)
    topo = topo if topo is not None and topo.describes(V, F) else topology(V, F)
    # From here on one row per distinct position, faces over them: a file storing a vertex per corner (glTF,
    # STL) has three times as many, and every per-vertex array below would be as long (377 MB at 5M faces).
    Vn = normalise(V[topo.weld_first])
    topo = _normalised_topology(Vn, topo)  # the normalised positions' weld: what charts are grown and cut on
    F = topo.F
    layer = face_layers(topo.Fw, topo.edges)
    if layer.any():  # faces stored twice (double-sided sheets): each copy a surface of its own
        topo = separate_layers(topo, layer)
        Vn, F = topo.V, topo.F
    reverse = topo.reversed_faces
    if reverse.any():  # faces wound at random (CAD soups): charts grow over a consistent winding
        warnings.warn(f"{int(reverse.sum())} faces are wound against their neighbours: unwrapped as if reversed "
                      "(their UVs run clockwise); their winding is kept, so viewers that cull back faces hide them",
                      UVToolWarning, stacklevel=2)
        topo = topo.reversing(reverse)
        F = topo.F
        uv = uv if uv is None else UVSet(uv.UV, np.where(reverse[:, None], uv.FUV[:, ::-1], uv.FUV))
    area = face_areas(Vn, F)
    degenerate = area <= DEGENERATE_AREA  # analyze's definition (the squared diagonal is 1 after normalising)
    # Packing gives every chart one density, so a face ends with about (its area at that density) /
    # (total area) of the atlas: keep that 50 times above analyze's zero-area threshold (1e-12 diag^2).
    min_area = 1e-10 * float(area[~degenerate].sum())
    methods = (*prefix, method, *fallbacks)
    # Parts that are copies of another take its charts (their existing seams, when kept, could differ).
    # Only a mesh of several parts gathers its welded positions for that (a copy: 63 MB at 5M faces).
    repeats = None
    if options.reuse_repeats and topo.parts[0] > 1 and not (options.respect_seams and uv is not None):
        Vw = topo.V[topo.weld_first]
        repeats = find_repeats(topo.Fw, topo.parts, Vw, degenerate)
    if repeats is None:
        done, counts = _flattened_charts(Vn, F, topo, area, degenerate, min_area, uv, method, methods, options,
                                         None, progress)
    else:
        kept, welded, sub, weight = _without_copies(topo, repeats)
        done, counts = _flattened_charts(sub.V, sub.F, sub, area[kept], degenerate[kept], min_area, None, method,
                                         methods, options, weight, progress)
        done = _with_copies(done, repeats, kept, welded, Vw)
    done, areas3d, cuts = cut_for_packing(done, area)
    release_free_memory(len(F))
    progress("packing", 0, None)
    packed = pack_charts(
        [(UV, c.F, a3) for (c, UV), a3 in zip(done, areas3d)],
        resolution=options.resolution,
        padding=options.padding,
        rotate=options.rotate,
        mip_safe=options.mip_safe,
        one_to_one=True,  # every chart passed chart_ok (flip- and overlap-free) or is a single face
    )
    FUV = packed.fuv([chart.faces for chart, _ in done], [chart.F for chart, _ in done], len(F))
    FUV[reverse] = FUV[reverse][:, ::-1]  # corners back in the input's order (such a face's UVs run clockwise)
    info = {
        "charts": len(done),
        "chart_methods": counts["chart_methods"],
        "splits": counts["splits"],
        "merges": counts["merges"],
        "cuts_for_packing": cuts,
        "reversed_faces": int(np.count_nonzero(reverse)),
        "duplicate_faces": int(np.count_nonzero(layer)),
        "repeated_parts": repeats.copies if repeats is not None else 0,
        "roughness_degrees": counts["roughness_degrees"],
        "normal_smoothing": counts["normal_smoothing"],
        "rough_faces": counts["rough_faces"],
        "texels_per_unit": packed.texels_per_unit,  # per unit of normalised length (bounding-box diagonal = 1)
    }
    return UnwrapResult(UVSet(packed.UV, FUV), info)


def _flattened_charts(Vn: np.ndarray, F: np.ndarray, topo: Topology, area: np.ndarray, degenerate: np.ndarray,
                      min_area: float, uv: UVSet | None, method: str, methods: tuple, options: UnwrapOptions,
                      weight: np.ndarray | None, progress: Progress) -> tuple[list[tuple[ChartMesh, np.ndarray]], dict]:
    """Charts grown, parametrised (split where none of ``methods`` passes) and merged:
    :func:`unwrap_charts` before cutting and packing, on normalised positions ``Vn`` and faces
    ``F`` (``topo`` their topology, ``area`` (m,) and ``degenerate`` (m,) per face).

    ``weight`` (m,) int64, optional: how many parts each face stands for (a representative of
    repeated parts counts its copies), for the counts only.

    Returns
    -------
    done : list of (ChartMesh, (p, 2) UV), ordered by each chart's first face
    counts : dict
        ``chart_methods``, ``splits``, ``merges``, ``roughness_degrees``, ``normal_smoothing``,
        ``rough_faces``, as the unwrap report gives them (weighted).
    """
    def weighed(faces: np.ndarray) -> int:
        return int(weight[faces].sum()) if weight is not None else len(faces)

    cs = segment(Vn, F, options.angle_limit, uv=uv, respect_seams=options.respect_seams, topo=topo)
    labels = cs.labels.copy()
    normals = list(cs.normals)
    if degenerate.any():  # their own charts, so they never block a real chart
        k = np.flatnonzero(degenerate)
        labels[k] = cs.count + np.arange(len(k))
        normals += [np.array([0.0, 0.0, 1.0])] * len(k)
    uniq, labels = compact_labels(labels)
    normals = [normals[u] for u in uniq]
    queue = [(c, normals[i]) for i, c in enumerate(chart_meshes(Vn, F, labels, len(uniq), topo))]
    # A rough surface: starting maps on the smooth shape under the noise, SLIM on the real one.
    smooth = None
    if cs.smoothing:
        rough_vertex = np.zeros(len(topo.weld_first), bool)
        rough_vertex[topo.Fw[cs.rough_faces]] = True
        smooth = np.where(rough_vertex[:, None], smoothed_positions(Vn[topo.weld_first], topo.edges.edges,
                                                                    cs.smoothing), np.nan)
    done: list[tuple[ChartMesh, np.ndarray]] = []
    used = Counter()
    splits = 0
    faces_done = 0
    release_free_memory(len(F))  # each stage's leftovers back to the system before the next (5M faces: 150 MB)
    progress("parametrising charts", 0, len(F))
    heap = [(-len(c.F), k, c, n) for k, (c, n) in enumerate(queue)]  # the largest chart first
    heapq.heapify(heap)
    order = itertools.count(len(heap))

    def job(chart: ChartMesh, normal: np.ndarray) -> tuple:
        return (chart.V, chart.F, normal, area[chart.faces], smooth_start(smooth, chart.vertices, chart.V), methods,
                method, options.max_chart_stretch, min_area)

    def finish(chart: ChartMesh, result: np.ndarray | None, chosen: str | None) -> None:
        nonlocal splits, faces_done
        if result is None:
            splits += weighed(chart.faces[:1])
            for part, _ in split(chart):
                heapq.heappush(heap, (-len(part.F), next(order), part, mean_normal(part)))
            return
        used[chosen] += weighed(chart.faces[:1])
        done.append((chart, result))
        faces_done += len(chart.F)
        progress("parametrising charts", faces_done, len(F))

    with ChartWorkers(len(F)) as workers:  # charts and merge trials are independent: other cores take some
        while heap or workers.pending:
            while heap and workers.idle():  # the largest charts left, at least BATCH_FACES faces a call
                batch, faces = [], 0
                while heap and faces < BATCH_FACES:
                    _, _, chart, normal = heapq.heappop(heap)
                    batch.append((chart, normal))
                    faces += len(chart.F)
                workers.submit(batch, parametrise_packed, packed_jobs([job(c, n) for c, n in batch]))
            if heap:  # the caller's share: the largest chart left, with the next ones while they are small
                mine, faces = [heapq.heappop(heap)[2:]], 0
                while heap and (faces := faces + len(mine[-1][0].F)) + len(heap[0][2].F) <= CALLER_FACES:
                    mine.append(heapq.heappop(heap)[2:])
            else:
                mine = workers.take_back()  # a call not yet started
            if mine:
                for (chart, _), result in zip(mine, parametrise_charts([job(c, n) for c, n in mine]), strict=True):
                    finish(chart, *result)
            for batch, future in workers.finished(wait=mine is None):
                results = unpacked(future.result()) if future is not None else parametrise_charts(
                    [job(c, n) for c, n in batch])
                for (chart, _), result in zip(batch, results, strict=True):
                    finish(chart, *result)
        done.sort(key=lambda d: int(d[0].faces.min()))  # one order, wherever each chart was parametrised
        release_free_memory(len(F))
        before = weighed(np.array([c.faces[0] for c, _ in done], dtype=np.int64))
        done, _ = merge_charts(done, topo, Vn, area, method, options.merge_effort, min_area, smooth,
                               relaxed_limit(options.angle_limit), progress, workers, weight)
    after = weighed(np.array([c.faces[0] for c, _ in done], dtype=np.int64))
    return done, {"chart_methods": dict(used), "splits": splits, "merges": before - after,
                  "roughness_degrees": cs.roughness, "normal_smoothing": cs.smoothing,
                  "rough_faces": weighed(np.flatnonzero(cs.rough_faces)) if cs.smoothing else 0}


def _without_copies(topo: Topology, repeats: Repeats) -> tuple[np.ndarray, np.ndarray, Topology, np.ndarray]:
    """The mesh of ``topo`` without the parts that copy a representative.

    Returns
    -------
    kept : (k,) int64, its faces' ids in ``topo`` (ascending)
    welded : (w',) int64, its vertices' welded ids in ``topo`` (ascending)
    sub : Topology of the kept faces over the kept welded positions (welded as in ``topo``)
    weight : (k,) int64, the parts each kept face stands for (a representative's class size, else 1)
    """
    drop = np.zeros(len(topo.Fw), bool)
    for faces in repeats.faces:
        drop[faces[1:].ravel()] = True
    kept = np.flatnonzero(~drop)
    welded, Fs = np.unique(topo.Fw[kept], return_inverse=True)
    Fs = Fs.reshape(-1, 3).astype(np.int64)
    ids = np.arange(len(welded))
    sub = Topology(topo.V[topo.weld_first[welded]], Fs, ids, ids, Fs, edge_topology(Fs))
    weight = np.ones(len(kept), np.int64)
    for faces in repeats.faces:
        weight[np.searchsorted(kept, faces[0])] = len(faces)
    return kept, welded, sub, weight


def _with_copies(done: list[tuple[ChartMesh, np.ndarray]], repeats: Repeats, kept: np.ndarray, welded: np.ndarray,
                 Vw: np.ndarray) -> list[tuple[ChartMesh, np.ndarray]]:
    """The charts of :func:`_without_copies`'s mesh back on the whole mesh's faces and welded vertices
    (positions ``Vw``), every representative's charts repeated on each of its copies with the same
    UVs at the corresponding vertices; ordered by each chart's first face."""
    cls = np.full(int(kept[-1]) + 1, -1, np.int64)  # every representative's faces are kept
    col = np.zeros(len(cls), np.int64)
    for i, faces in enumerate(repeats.faces):
        cls[faces[0]] = i
        col[faces[0]] = np.arange(faces.shape[1])
    sorters = [np.argsort(V[0], kind="stable") for V in repeats.vertices]
    out, firsts = [], []  # the charts and their first faces (the order)
    for chart, UV in done:
        faces, vertices = kept[chart.faces], welded[chart.vertices]
        out.append((ChartMesh(chart.V, chart.F, faces, vertices), UV))
        firsts.append(faces.min(keepdims=True))
        c = cls[faces[0]]
        if c < 0:
            continue
        F, V, sorter = repeats.faces[c], repeats.vertices[c], sorters[c]
        copy_faces = F[1:, col[faces]]
        copy_vertices = V[1:, sorter[np.searchsorted(V[0], vertices, sorter=sorter)]]
        positions = Vw[copy_vertices]
        out.extend((ChartMesh(positions[r], chart.F, copy_faces[r], copy_vertices[r]), UV)
                   for r in range(len(copy_faces)))
        firsts.append(copy_faces.min(axis=1))
    order = np.argsort(np.concatenate(firsts), kind="stable")  # faces are in one chart each: no ties
    return [out[k] for k in order]


def parametrise_chart(V: np.ndarray, F: np.ndarray, normal: np.ndarray, area_3d: np.ndarray,
                      start_V: np.ndarray | None, methods: tuple, method: str, max_stretch: float | None,
                      min_area: float) -> tuple[np.ndarray | None, str | None]:
    """One chart's map: the first of ``methods`` (:func:`~uvtool.unwrapping.param.candidates`) that
    passes :func:`~uvtool.unwrapping.chart_checks.chart_ok` (a chart of degenerate faces only passes as it
    is), unless it is a fallback stretched beyond ``max_stretch`` (L2): then, as when none passes,
    ``(None, None)`` and the chart is split. A single face always gets its planar map.

    Returns
    -------
    UV : (p, 2) float64 or None
    chosen : str or None
        The method that gave ``UV``.
    """
    for c in candidates(Chart(V, F, normal, area_3d, start_V), methods, skip_isometric=True):
        if (area_3d <= DEGENERATE_AREA).all() or chart_ok(c, min_area=min_area):
            if c.method != method and max_stretch is not None and len(F) > 1 and c.stretch > max_stretch:
                break  # a valid but stretched fallback: splitting does better
            return c.UV, c.method
    if len(F) == 1:  # a single face always passes planar; reaching here means it is degenerate
        return parametrize(V, F, "planar", normal), "planar"
    return None, None


BATCH_FACES = 5000  # a worker's call takes charts up to this many faces: small charts cost their transfer
CALLER_FACES = 500  # the caller takes small charts up to this many faces at a time, between its polls of the workers


def parametrise_charts(jobs: list[tuple]) -> list[tuple[np.ndarray | None, str | None]]:
    """:func:`parametrise_chart` of each of ``jobs`` (its arguments, the last four the same for
    all), in order, through :func:`parametrise_packed`."""
    return unpacked(parametrise_packed(packed_jobs(jobs))) if jobs else []


def _joined(arrays: list) -> np.ndarray:
    return arrays[0] if len(arrays) == 1 else np.concatenate(arrays)


def packed_jobs(jobs: list[tuple]) -> tuple:
    """``jobs`` (:func:`parametrise_chart`'s arguments, the last four the same for all: one
    unwrap's) as one array a field and their row offsets: what a worker's call carries. A
    chart's five arrays each pickled on their own cost the caller 0.29 s for the 13k small
    charts of a 3,000-part mesh."""
    V, F, p_off, f_off = concatenated([j[0] for j in jobs], [j[1] for j in jobs])
    starts = [j[4] for j in jobs]
    start = None if all(x is None for x in starts) else _joined(starts) if all(x is not None for x in starts) \
        else starts
    return V, F, np.array([j[2] for j in jobs], np.float64), _joined([j[3] for j in jobs]), start, p_off, f_off, \
        jobs[0][5:]


def parametrise_packed(packed: tuple) -> tuple:
    """:func:`parametrise_charts` of :func:`packed_jobs`, its maps packed alike: ``(UV, lengths,
    chosen)``, every chart's UVs one after another in ``UV`` (``lengths[k]`` rows; -1: none). A
    worker's call, and the caller's.

    With auto's chain and no smoothed starts, the small charts go through
    :func:`~uvtool.unwrapping.small_charts.small_maps` first (the same maps, in one call);
    :func:`parametrise_chart` takes what it leaves undecided."""
    V, F, normals, area, start, p_off, f_off, common = packed
    status = None
    methods, method, max_stretch, min_area = common
    if start is None and methods == AUTO_METHODS and method == "slim":
        small_uv, status = small_maps(V, F, normals, area, p_off, f_off, min_area, max_stretch)
    maps, chosen = [], []
    for k in range(len(normals)):
        p, f = slice(p_off[k], p_off[k + 1]), slice(f_off[k], f_off[k + 1])
        if status is not None and status[k]:
            maps.append(small_uv[p])
            chosen.append(METHOD_NAMES[int(status[k])])
            continue
        s = start if start is None else start[k] if isinstance(start, list) else start[p]
        UV, method = parametrise_chart(V[p], F[f], normals[k].copy(), area[f], s, *common)
        maps.append(UV)
        chosen.append(method)
    found = [x for x in maps if x is not None]
    return (_joined(found) if found else np.zeros((0, 2)), np.array([-1 if x is None else len(x) for x in maps]),
            chosen)


def unpacked(out: tuple) -> list[tuple[np.ndarray | None, str | None]]:
    """:func:`parametrise_packed`'s maps, chart by chart, as :func:`parametrise_charts` gives them."""
    UV, lengths, chosen = out
    ends = np.cumsum(np.maximum(lengths, 0))
    return [(None if n < 0 else UV[e - n:e].copy(), m) for n, e, m in zip(lengths.tolist(), ends.tolist(), chosen)]


def _normalised_topology(Vn: np.ndarray, known: Topology) -> Topology:
    """The topology of the welded mesh ``(Vn, known.Fw)``, ``Vn`` the normalised distinct positions
    of ``known``: its edges as they are when rounding merged no two of them (rounding never
    separates equal ones, so equal counts mean equal welds), else built anew (welded ids
    numbered by first occurrence either way, so the same ones)."""
    first, _ = weld_exact(Vn)
    if len(first) == len(Vn):
        identity = np.arange(len(Vn))
        return Topology(Vn, known.Fw, identity, identity, known.Fw, known.edges)
    return topology(Vn, known.Fw)
