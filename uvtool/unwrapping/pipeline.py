"""Unwrapping with our own charts: segment, parametrise each chart, check,
split what fails, pack.

Normalisation: positions are centred on their bounding box, divided by its
diagonal and rounded to 2^-24 of it before anything else, so a mesh scaled by
1e-6 or moved 1e6 away gets the same charts and UVs; the packer then
sets one texel density for all charts, so UVs never depend on the mesh's units.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from ..errors import MeshDataError, UVToolWarning
from ..mesh import UVSet
from ..progress import Progress, null_progress
from ..geometry import DEGENERATE_AREA, bbox_diagonal, bounds, cross_normals, double_areas, face_areas
from ..breadth_first import hops, side_components
from ..connectivity import Topology, face_layers, separate_layers, topology
from ..grouping import weld_exact
from .charts import ChartMesh, chart_meshes, face_adjacency, segment, smoothed_positions
from .options import UnwrapOptions
from .pack import min_box, pack_charts, turned
from .param import Chart, candidates, chart_ok, parametrize

__all__ = ["UnwrapResult", "unwrap_charts", "normalise"]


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


def _split(chart: ChartMesh) -> list[tuple[ChartMesh, np.ndarray]]:
    """Two (or more, if disconnected) pieces: faces go to the nearer of two
    far-apart seeds. Each piece comes with the chart's vertices it keeps
    (``chart.V[used]`` are its positions)."""
    F = chart.F
    q = len(F)
    start, nbr = face_adjacency(F)
    a, b = _far_apart(chart.V[F].mean(axis=1))
    da, db = hops(start, nbr, a), hops(start, nbr, b)
    side = ((db >= 0) & ((da < 0) | (db < da))).astype(np.int64)
    # Keep pieces edge-connected: every connected part of each side is its own chart.
    n, labels = side_components(start, nbr, side)
    if n < 2:  # the adjacency did not separate them (e.g. faces joined only at vertices)
        labels = np.arange(q) % 2
        n = 2
    return _pieces(chart, labels, n)


SMOOTH_EXTENT = 0.5  # smoothed positions are a chart's starting shape only while they keep this share of its size


def _smooth_start(smooth: np.ndarray | None, vertices: np.ndarray, V: np.ndarray) -> np.ndarray | None:
    """The smoothed positions of a chart's vertices as its starting shape, or None (start on ``V``, the real ones).

    ``smooth`` (n, 3) holds the welded vertices' smoothed positions, NaN
    outside the rough parts (a chart lies in one part: all NaN or none).

    Smoothing irons out noise, but it also shrinks whatever is small beside the
    rough part (a box of 8 vertices collapses in 20 rounds), and a chart mapped
    on a collapsed shape comes back torn (L2 5-20, utilization 0.02, measured
    on a noisy sphere beside 60 small boxes): a chart whose smoothed bounding
    box keeps under :data:`SMOOTH_EXTENT` of its diagonal starts on its real
    shape. (Noise adds area, not extent: area would misjudge rough charts.)
    """
    if smooth is None or np.isnan(smooth[vertices[0], 0]):
        return None
    P = smooth[vertices]
    return P if bbox_diagonal(P) >= SMOOTH_EXTENT * bbox_diagonal(V) else None


def _far_apart(c: np.ndarray) -> tuple[int, int]:
    """Two far-apart points of ``c`` (q, d): the farthest from the mean, and the farthest from that."""
    a = int(np.argmax(np.linalg.norm(c - c.mean(axis=0), axis=1)))
    return a, int(np.argmax(np.linalg.norm(c - c[a], axis=1)))


def _pieces(chart: ChartMesh, labels: np.ndarray, n: int) -> list[tuple[ChartMesh, np.ndarray]]:
    """The chart's faces labelled ``k`` as chart ``k`` (0..n-1), each with the chart's vertices it keeps."""
    pieces = []
    for k in range(n):
        faces = np.flatnonzero(labels == k)
        used = np.unique(chart.F[faces])
        local = np.full(len(chart.V), -1, dtype=np.int64)
        local[used] = np.arange(len(used))
        pieces.append((ChartMesh(chart.V[used], local[chart.F[faces]], chart.faces[faces], chart.vertices[used]), used))
    return pieces


def _cut_across(chart: ChartMesh, UV: np.ndarray, angle: float, count: int) -> list[tuple[ChartMesh, np.ndarray]]:
    """The chart cut across its long axis (``angle`` turns it along x) into ``count`` bands of equal
    length; a band that falls apart is one piece per part."""
    x = turned(UV[chart.F].mean(axis=1), angle)[:, 0]
    band = np.minimum(((x - x.min()) / (np.ptp(x) or 1.0) * count).astype(np.int64), count - 1)
    start, nbr = face_adjacency(chart.F)
    n, labels = side_components(start, nbr, band)
    return _pieces(chart, labels, n)


def _absorb_specks(rows: np.ndarray, nbr: np.ndarray, labels: np.ndarray, min_faces: int) -> tuple[int, np.ndarray]:
    """Pieces of fewer than ``min_faces`` faces (a saw-tooth border's teeth left alone in a band) joined to a
    neighbouring piece; ``rows``, ``nbr``: the face adjacency as pairs. Returns the count and labels 0..n-1."""
    for _ in range(8):
        small = np.bincount(labels)[labels] < min_faces
        edge = small[rows] & ~small[nbr]
        if not small.any() or not edge.any():
            break
        labels = labels.copy()
        labels[rows[edge]] = labels[nbr[edge]]
    uniq, labels = np.unique(labels, return_inverse=True)
    return len(uniq), labels


def _cut_along(chart: ChartMesh, UV: np.ndarray, box: float) -> list[tuple[ChartMesh, np.ndarray]] | None:
    """The fewest bands of equal distance along the chart from one end (2, 3, 4, 6 or 8) whose
    minimal rectangles total under :data:`CUT_SAVING` of ``box``, the chart's; None if none do.
    A band may part in two (around a loop), not in more; specks a saw-tooth border leaves alone
    in a band join a neighbour. Distance is measured between face centres in UV over the face adjacency
    (Dijkstra), so the cuts run straight across a strip."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    start, nbr = face_adjacency(chart.F)
    c = UV[chart.F].mean(axis=1)
    q = len(c)
    rows = np.repeat(np.arange(q), np.diff(start))
    graph = csr_matrix((np.linalg.norm(c[rows] - c[nbr], axis=1) + 1e-300, (rows, nbr)), shape=(q, q))
    dist = dijkstra(graph, indices=_far_apart(c)[1])  # from one end
    far = float(dist.max())
    if not np.isfinite(far) or far <= 0:
        return None
    for count in (2, 3, 4, 6, 8):
        n, labels = side_components(start, nbr, np.minimum((dist / far * count).astype(np.int64), count - 1))
        n, labels = _absorb_specks(rows, nbr, labels, max(2, q // (20 * count)))
        if n > 2 * count:  # bands fall apart in many pieces: not a strip (a loop's band may part in two)
            continue
        pieces = _pieces(chart, labels, n)
        if sum(min_box(UV[used])[1] for _, used in pieces) < CUT_SAVING * box:
            return pieces
    return None


MERGE_STRETCH = 1.005  # a merged chart must flatten within this L2 stretch
MERGE_SHARE = 0.15  # ... and the seam it removes be at least this share of the smaller chart's border
MERGE_FILL = 0.9  # ... and its rectangle be filled at least this share as well as the emptier of the two
MERGE_ROUNDS = 3
MERGE_TRY_SLIM = 1.03


def _merged_map(chart: Chart, method: str):
    """The union's map, or None: LSCM when it is already within :data:`MERGE_STRETCH`; else, for SLIM,
    SLIM from it when LSCM is within :data:`MERGE_TRY_SLIM` (further off, SLIM does not come back)."""
    maps = candidates(chart, ("lscm", "slim") if method == "slim" else ("lscm",))
    c = next(maps, None)
    if c is None or c.method != "lscm" or c.stretch > MERGE_TRY_SLIM:
        return None
    if c.stretch <= MERGE_STRETCH:
        return c
    c = next(maps, None)
    return c if c is not None and c.stretch <= MERGE_STRETCH else None


def _fill(UV: np.ndarray, F: np.ndarray) -> float:
    """The share of its minimal bounding rectangle a chart's UV triangles cover."""
    box = min_box(UV)[1]
    return float(np.abs(double_areas(UV, F)).sum()) / 2 / box if box > 0 else 1.0


def _chart_borders(topo: Topology, Vn: np.ndarray, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The seams between charts and every chart's border length.

    Returns
    -------
    pairs : (k, 2) int64 charts ``a < b`` that share manifold edges
    shared : (k,) float64 the 3D length they share
    border : (count,) float64 each chart's border length (seams and mesh boundary)
    """
    et, Fw = topo.edges, topo.Fw
    Vw = Vn[topo.weld_first]
    length = np.linalg.norm(Vw[Fw[:, [1, 2, 0]]] - Vw[Fw], axis=2).ravel()  # (3m,) per half-edge
    he = np.arange(3 * len(Fw))
    h0 = et.he_first
    two = (et.count[et.he_edge] == 2) & (he != h0)
    a, b = labels[he[two] // 3], labels[h0[two] // 3]
    cross = a != b
    lo, hi = np.minimum(a[cross], b[cross]), np.maximum(a[cross], b[cross])
    count = int(labels.max()) + 1
    key, inv = np.unique(lo * count + hi, return_inverse=True)
    shared = np.bincount(inv, weights=length[he[two][cross]], minlength=len(key))
    inside = np.zeros(3 * len(Fw), bool)
    inside[he[two][~cross]] = inside[h0[two][~cross]] = True  # both half-edges of an edge inside a chart
    border = np.bincount(labels[he // 3], weights=np.where(inside, 0.0, length), minlength=count)
    return np.stack([key // count, key % count], axis=1), shared, border


def _merge_charts(done: list[tuple[ChartMesh, np.ndarray]], topo: Topology, Vn: np.ndarray, area: np.ndarray,
                  method: str, effort: float, min_area: float, smooth: np.ndarray | None,
                  progress: Progress) -> tuple[list[tuple[ChartMesh, np.ndarray]], int]:
    """Merge neighbouring charts whose union still flattens well: shorter seams.

    Pairs whose shared seam is at least :data:`MERGE_SHARE` of the smaller
    chart's border (a strip beside a face of a CAD part, two halves of a limb)
    are tried in order of seam removed per face parametrised; the union is
    mapped (:func:`_merged_map`) and kept when it passes
    :func:`~uvtool.unwrapping.param.chart_ok` within L2 :data:`MERGE_STRETCH`
    and fills its rectangle at least :data:`MERGE_FILL` as well as the emptier
    chart did (so packing keeps its density). Each chart merges at most once a
    round, for :data:`MERGE_ROUNDS` rounds, and the trials parametrise at most
    ``effort`` times the mesh's faces in all: a cost bounded in advance and
    the same on every machine (results do not depend on timing).

    Returns
    -------
    charts : the charts, merged
    merges : int
    """
    Vw = Vn[topo.weld_first]
    merges = 0
    budget = effort * len(topo.Fw)  # faces the trials may parametrise in all
    for _ in range(MERGE_ROUNDS):
        labels = np.empty(len(topo.Fw), np.int64)
        for k, (chart, _) in enumerate(done):
            labels[chart.faces] = k
        pairs, shared, border = _chart_borders(topo, Vn, labels)
        worth = shared >= MERGE_SHARE * np.minimum(border[pairs[:, 0]], border[pairs[:, 1]])
        size = np.array([len(c.faces) for c, _ in done])
        gain = shared / (size[pairs[:, 0]] + size[pairs[:, 1]])  # seam removed per face parametrised
        order = np.flatnonzero(worth)[np.argsort(-gain[worth], kind="stable")]
        taken = np.zeros(len(done), bool)
        merged: list[tuple[ChartMesh, np.ndarray]] = []
        for i, (a, b) in enumerate(pairs[order]):
            progress("merging charts", i, len(order))
            if budget <= 0:
                break
            if taken[a] or taken[b]:
                continue
            faces = np.concatenate([done[a][0].faces, done[b][0].faces])
            verts, local = np.unique(topo.Fw[faces], return_inverse=True)
            union = ChartMesh(Vw[verts], local.reshape(-1, 3), faces, verts)
            chart = Chart(union.V, union.F, _mean_normal(union), area[faces],
                          _smooth_start(smooth, verts, union.V))
            budget -= len(faces)
            c = _merged_map(chart, method)
            if c is not None and chart_ok(c, min_area=min_area) and _fill(c.UV, union.F) >= MERGE_FILL * min(
                    _fill(done[a][1], done[a][0].F), _fill(done[b][1], done[b][0].F)):
                merged.append((union, c.UV))
                taken[a] = taken[b] = True
                merges += 1
        done = [d for k, d in enumerate(done) if not taken[k]] + merged
        if not taken.any() or budget <= 0:
            break
    return done, merges


FILL = 0.3  # a chart filling less of its smallest bounding rectangle is a candidate for a cut along it
CUT_SAVING = 0.6  # the pieces' rectangles must total at most this share of the chart's
LONG = 0.5  # a chart longer than this share of the atlas's side (all charts at one density) is cut across
ASPECT = 4.0  # ... when it is also this many times longer than wide
CUT_MIN_FACES = 16


def _cut_for_packing(done: list[tuple[ChartMesh, np.ndarray]],
                     area: np.ndarray) -> tuple[list[tuple[ChartMesh, np.ndarray]], int]:
    """Cut the charts a packer cannot place well: pieces keep the chart's UVs
    (a part of an injective layout is injective, its distortion unchanged).

    * A long chart (a strip, a tube, a limb) whose length at the common texel
      density exceeds :data:`LONG` of the side of the square all charts would
      fill, and its width :data:`ASPECT` times, sets the atlas's size alone:
      it is cut across its long axis into pieces no longer than that.
    * A curved chart (a bent strip, the rim of a bent sheet, a loop) that
      fills under :data:`FILL` of its minimal bounding rectangle is cut into
      the fewest bands along it whose rectangles total under
      :data:`CUT_SAVING` of its own (:func:`_cut_along`; a packer wastes the
      space a banana encloses); pieces are cut again while that pays.

    Compact charts, however shaped, stay whole, and every cut runs across a
    thin part (a short seam).

    Parameters
    ----------
    done : list of (ChartMesh, (p, 2) UV)
    area : (m,) float64 3D face areas

    Returns
    -------
    charts : the charts, cut
    cuts : int
    """
    total = float(sum(area[c.faces].sum() for c, _ in done))
    side = np.sqrt(total / 0.7)  # the atlas's side at a typical utilization
    out, stack, cuts = [], list(done), 0
    while stack:
        chart, UV = stack.pop()
        if len(chart.F) >= CUT_MIN_FACES:
            a2 = float(np.abs(double_areas(UV, chart.F)).sum()) / 2
            scale = np.sqrt(float(area[chart.faces].sum()) / a2) if a2 > 0 else 0.0
            angle, box = min_box(UV)
            extent = np.ptp(turned(UV, angle), axis=0) * scale  # (length, width) at the common density
            pieces = None
            if extent[0] > LONG * side and extent[0] > ASPECT * extent[1]:
                pieces = _cut_across(chart, UV, angle, int(np.ceil(extent[0] / (LONG * side))))
            elif a2 < FILL * box:
                pieces = _cut_along(chart, UV, box)
            if pieces is not None and len(pieces) > 1:
                stack.extend((piece, UV[used]) for piece, used in pieces)
                cuts += 1
                continue
        out.append((chart, UV))
    return out, cuts


def unwrap_charts(V: np.ndarray, F: np.ndarray, method: str, options: UnwrapOptions, uv: UVSet | None = None,
                  fallbacks=("planar",), prefix=(), topo: Topology | None = None,
                  progress: Progress = null_progress) -> UnwrapResult:
    """Unwrap by our chart segmentation and a per-chart ``method``.

    Every chart is parametrised by each of ``prefix`` (shortcuts such as
    ``flat``), then ``method``, then each of ``fallbacks``,
    and split in two when none passes (:func:`uvtool.unwrapping.param.chart_ok`:
    no flipped, collapsed or overlapping faces). Degenerate faces (zero 3D
    area) become one-face charts of their own. Faces wound against their
    neighbours are unwrapped reversed (``Topology.reversed_faces``), so charts
    grow across them; their UVs then run clockwise, as the surface needs.
    A face stored twice (on the same three positions) is unwrapped apart from
    its first copy (:func:`~uvtool.connectivity.separate_layers`): a
    double-sided sheet gets one set of charts per side, as xatlas and Blender
    give it, rather than one chart per face. ``topo``, the topology of
    ``V``, ``F`` if known, is reused when normalising welds no more vertices.
    """
    progress("growing charts", 0, None)
    Vn = normalise(V)
    topo = _normalised_topology(V, Vn, F, topo)  # the normalised positions' weld: what charts are grown and cut on
    layer = face_layers(topo.Fw)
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
    cs = segment(Vn, F, options.angle_limit, uv=uv, respect_seams=options.respect_seams, topo=topo)
    labels = cs.labels.copy()
    normals = list(cs.normals)
    if degenerate.any():  # their own charts, so they never block a real chart
        k = np.flatnonzero(degenerate)
        labels[k] = cs.count + np.arange(len(k))
        normals += [np.array([0.0, 0.0, 1.0])] * len(k)
    uniq, labels = np.unique(labels, return_inverse=True)
    normals = [normals[u] for u in uniq]
    queue = [(c, normals[i]) for i, c in enumerate(chart_meshes(Vn, F, labels, len(uniq), topo))]
    # A rough surface: starting maps on the smooth shape under the noise, SLIM on the real one.
    smooth = None
    if cs.smoothing:
        rough_vertex = np.zeros(len(topo.weld_first), bool)
        rough_vertex[topo.Fw[cs.rough_faces]] = True
        smooth = np.where(rough_vertex[:, None], smoothed_positions(Vn[topo.weld_first], topo.edges.edges,
                                                                    cs.smoothing), np.nan)
    # Packing gives every chart one density, so a face ends with about (its area at that density) /
    # (total area) of the atlas: keep that 50 times above analyze's zero-area threshold (1e-12 diag^2).
    min_area = 1e-10 * float(area[~degenerate].sum())
    done: list[tuple[ChartMesh, np.ndarray]] = []
    used = Counter()
    splits = 0
    faces_done = 0
    progress("parametrising charts", 0, len(F))
    while queue:
        chart, normal = queue.pop()
        a3 = area[chart.faces]
        result = None
        start_V = _smooth_start(smooth, chart.vertices, chart.V)
        for c in candidates(Chart(chart.V, chart.F, normal, a3, start_V), (*prefix, method, *fallbacks),
                            skip_isometric=True):
            if (a3 <= DEGENERATE_AREA).all() or chart_ok(c, min_area=min_area):
                limit = options.max_chart_stretch
                stretched = limit is not None and len(chart.F) > 1 and c.stretch > limit
                if c.method != method and stretched:
                    break  # a valid but stretched fallback: splitting does better
                result = c.UV
                used[c.method] += 1
                break
        if result is None:
            if len(chart.F) == 1:  # a single face always passes planar; reaching here means it is degenerate
                result = parametrize(chart.V, chart.F, "planar", normal)
                used["planar"] += 1
            else:
                splits += 1
                queue.extend((p, _mean_normal(p)) for p, _ in _split(chart))
                continue
        done.append((chart, result))
        faces_done += len(chart.F)
        progress("parametrising charts", faces_done, len(F))
    done, merges = _merge_charts(done, topo, Vn, area, method, options.merge_effort, min_area, smooth, progress)
    done, cuts = _cut_for_packing(done, area)
    progress("packing", 0, None)
    packed = pack_charts(
        [(UV, c.F, float(area[c.faces].sum())) for c, UV in done],
        resolution=options.resolution,
        padding=options.padding,
        rotate=options.rotate,
        mip_safe=options.mip_safe,
    )
    UVs, FUV = [], np.zeros_like(F)
    offset = 0
    for (chart, _), UV in zip(done, packed.uv, strict=True):
        UVs.append(UV)
        FUV[chart.faces] = chart.F + offset
        offset += len(UV)
    FUV[reverse] = FUV[reverse][:, ::-1]  # corners back in the input's order (such a face's UVs run clockwise)
    info = {
        "charts": len(done),
        "chart_methods": dict(used),
        "splits": splits,
        "merges": merges,
        "cuts_for_packing": cuts,
        "reversed_faces": int(np.count_nonzero(reverse)),
        "duplicate_faces": int(np.count_nonzero(layer)),
        "roughness_degrees": cs.roughness,
        "normal_smoothing": cs.smoothing,
        "rough_faces": int(np.count_nonzero(cs.rough_faces)) if cs.smoothing else 0,
        "texels_per_unit": packed.texels_per_unit,  # per unit of normalised length (bounding-box diagonal = 1)
    }
    return UnwrapResult(UVSet(np.vstack(UVs), FUV), info)


def _normalised_topology(V: np.ndarray, Vn: np.ndarray, F: np.ndarray, known: Topology | None) -> Topology:
    """The topology of the normalised positions: ``known`` (the original
    positions') with ``Vn`` in it when rounding merged no two distinct
    positions (rounding never separates equal ones, so equal counts mean equal
    welds, and :func:`weld_exact` numbers by first occurrence, so equal
    arrays), else built anew."""
    if known is not None and known.describes(V, F):
        first, _ = weld_exact(Vn)
        if len(first) == len(known.weld_first):
            return dataclasses.replace(known, V=Vn, _charts={})
    return topology(Vn, F)


def _mean_normal(chart: ChartMesh) -> np.ndarray:
    n = cross_normals(chart.V, chart.F).sum(axis=0)
    norm = np.linalg.norm(n)
    return n / norm if norm > 0 else np.array([0.0, 0.0, 1.0])
